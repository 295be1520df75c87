"""Random values in every halfjoint property of a sample scene: a clear error or a valid
result, never a crash, the input file unchanged (docs/RELIABILITY.md, Blender side).

Seeded (reproducible): each case sets one property of a copy of sample_scenes/arm_lift.blend
to a value of a random type (strings, booleans, ints, floats with nan/inf/huge, lists,
dicts, ID pointers) and bakes a few frames. The cases run in a Blender subprocess, so a
crash is a failure that names the case it happened in.
"""

import hashlib
import json
import os
import random
import re
import shutil
import subprocess

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
ARM_LIFT = os.path.join(ROOT, "sample_scenes", "arm_lift.blend")
# Fixed by default (reproducible); HALFJOINT_FUZZ_SEED / HALFJOINT_FUZZ_CASES explore more.
SEED = int(os.environ.get("HALFJOINT_FUZZ_SEED", "11"))
N_CASES = int(os.environ.get("HALFJOINT_FUZZ_CASES", "400"))

# (owner, property): owner "obj:NAME" custom property, "pbone:NAME" custom property,
# "addon_obj:NAME", "addon_pbone:NAME", "scene" (scene.halfjoint).
TARGETS = [
    *(
        ("obj:Dumbbell", p)
        for p in (
            "halfjoint_load_kg",
            "halfjoint_force_n",
            "halfjoint_force_direction",
            "halfjoint_goal_bone",
            "halfjoint_priority",
            "halfjoint_goal_weight",
            "halfjoint_chain_count",
        )
    ),
    *(
        ("obj:CameraFocus", p)
        for p in ("halfjoint_goal_bone", "halfjoint_priority", "halfjoint_goal_weight")
    ),
    ("pbone:DEF-forearm.R", "halfjoint_support"),
    ("pbone:DEF-hand.R", "halfjoint_support"),
    *(
        ("addon_obj:Dumbbell", p)
        for p in (
            "load_kg",
            "force_n",
            "force_direction",
            "goal_bone",
            "goal_priority",
            "goal_weight",
            "goal_chain_count",
        )  # fmt: skip
    ),
    *(
        ("addon_pbone:DEF-forearm.R", p)
        for p in ("enabled", "mass_override", "mass", "com", "support", "strength_actions")
    ),
    *(
        ("scene", p)
        for p in (
            "time_scale",
            "body_mass",
            "percentile",
            "strength_multiplier",
            "w_rest",
            "w_load",
            "f_guard",
            "beta",
            "comfort_k",
            "v_max",
            "com_task",
            "com_priority",
            "guards",
            "comfort",
            "factors",
            "integrator",
            "sex",
        )  # fmt: skip
    ),
]
BONES = ["DEF-spine.003", "DEF-upper_arm.R", "DEF-forearm.R", "DEF-hand.R"]


def _value(rng):
    """A JSON spec of a random value; floats may be "nan"/"inf" (decoded in Blender)."""
    kind = rng.choice(
        [
            "str",
            "bone",
            "bool",
            "int",
            "bigint",
            "float",
            "special",
            "huge",
            "tiny",
            "list",
            "mixed_list",
            "empty_list",
            "dict",
            "id",
            "neg",
        ]  # fmt: skip
    )
    if kind == "str":
        return {"s": rng.choice(["False", "True", "0", "1", "", "nan", "2.5", "é", "x" * 300])}
    if kind == "bone":
        return {"s": rng.choice(BONES)}
    if kind == "bool":
        return {"b": rng.random() < 0.5}
    if kind == "int":
        return {"i": rng.randint(-3, 5)}
    if kind == "bigint":
        return {"i": rng.choice([2**31 - 1, -(2**31), 10**9])}
    if kind == "float":
        return {"f": rng.uniform(-10.0, 10.0)}
    if kind == "special":
        return {"f": rng.choice(["nan", "inf", "-inf"])}
    if kind == "huge":
        return {"f": rng.choice([1e308, -1e308, 3.5e38, 1e20])}
    if kind == "tiny":
        return {"f": rng.choice([5e-324, 1e-300, -0.0, 1e-12])}
    if kind == "neg":
        return {"f": -rng.uniform(0.0, 1e4)}
    if kind == "list":
        return {"l": [rng.uniform(-2, 2) for _ in range(rng.choice([1, 2, 3, 3, 4]))]}
    if kind == "mixed_list":
        return {"l": [1.0, "nan", 2.0]}
    if kind == "empty_list":
        return {"l": []}
    if kind == "dict":
        return {"d": {"a": 1}}
    return {"id": rng.choice(["Floor", "ArmRig", "Camera"])}


def cases(seed=SEED, n=N_CASES):
    rng = random.Random(seed)
    out = [(owner, prop, _value(rng)) for owner, prop in TARGETS]  # each target once
    out += [(*rng.choice(TARGETS), _value(rng)) for _ in range(n - len(out))]
    return out


RUNNER = r"""
import json, math, sys, traceback
import addon_utils, bpy

def raise_(e):
    raise e

addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=raise_)
from halfjoint_fatigue import bake, evaluation
import numpy as np

PATH, CASES = sys.argv[sys.argv.index("--") + 1:]

def decode(spec):
    (k, v), = spec.items()
    if k == "f":
        return float(v)
    if k == "l":
        return [float(x) for x in v] if all(not isinstance(x, str) or x == "nan" for x in v) else v
    if k == "id":
        return bpy.data.objects[v]
    return v

for i, (owner, prop, spec) in enumerate(json.loads(open(CASES).read())):
    print("\nCASE", i, "START", flush=True)
    bpy.ops.wm.open_mainfile(filepath=PATH, load_ui=False)
    evaluation.invalidate_all()
    scene = bpy.context.scene
    obj = scene.objects["ArmRig"]
    value = decode(spec)
    kind, _, name = owner.partition(":")
    try:
        if kind == "obj":
            scene.objects[name][prop] = value
        elif kind == "pbone":
            obj.pose.bones[name][prop] = value
        elif kind == "addon_obj":
            setattr(scene.objects[name].halfjoint, prop, value)
        elif kind == "addon_pbone":
            setattr(obj.pose.bones[name].halfjoint, prop, value)
        else:
            setattr(scene.halfjoint, prop, value)
    except (TypeError, ValueError, OverflowError) as exc:
        print("\nCASE", i, json.dumps({"outcome": "refused_by_blender", "msg": str(exc)[:200]}), flush=True)
        continue
    try:
        job = bake.BakeJob(scene, obj, 100, 103)
        job.run(report=None)
        outs = job.outputs
        finite = all(
            np.all(np.isfinite(np.asarray(o[k], dtype=float)))
            for o in outs for k in ("angles", "torque", "strength", "fatigue", "normalized_torque")
        )
        fat = [float(x) for x in outs[-1]["fatigue"]]
        in_range = all(0.0 <= f <= 1.0 for f in fat)
        print("\nCASE", i, json.dumps({"outcome": "ok", "finite": bool(finite), "fatigue_in_0_1": in_range}), flush=True)
    except ValueError as exc:
        print("\nCASE", i, json.dumps({"outcome": "ValueError", "msg": str(exc)}), flush=True)
    except Exception as exc:
        print("\nCASE", i, json.dumps({"outcome": "other", "msg": f"{type(exc).__name__}: {exc}", "tb": traceback.format_exc()}), flush=True)
print("ALL DONE", flush=True)
"""


def _sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def test_random_property_values_never_crash(tmp_path):
    scene = os.path.join(tmp_path, "arm_lift.blend")
    shutil.copyfile(ARM_LIFT, scene)
    sha = _sha(scene)
    assert sha == _sha(ARM_LIFT)
    all_cases = cases()
    with open(tmp_path / "cases.json", "w") as fh:
        json.dump(all_cases, fh)
    runner = tmp_path / "runner.py"
    runner.write_text(RUNNER)
    env = dict(os.environ, HALFJOINT_PATHS_ONLY="1")
    r = subprocess.run(
        [
            bpy.app.binary_path,
            "--background",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "--python",
            os.path.join(HERE, "run_pytest_in_blender.py"),
            "--python",
            str(runner),
            "--",
            scene,
            str(tmp_path / "cases.json"),
        ],  # fmt: skip
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    started = [ln for ln in r.stdout.splitlines() if ln.endswith(" START")]
    last = int(started[-1].split()[1]) if started else None
    assert "ALL DONE" in r.stdout, (
        f"Blender ended (exit {r.returncode}) during case {last}: {all_cases[last]}\n"
        + r.stdout[-3000:]
        + r.stderr[-3000:]
    )
    results = {}
    # Blender's own C-level messages can land on the same line as a case's (both write to
    # the pipe, unsynchronised): find the case record wherever it is in the line.
    for m in re.finditer(r"CASE (\d+) (\{.*?\})(?=CASE |$)", r.stdout, re.MULTILINE):
        results[int(m.group(1))] = json.loads(m.group(2))
    missing = sorted(set(range(len(all_cases))) - set(results))
    assert not missing, f"no result for cases {missing[:10]}:\n" + r.stdout[-3000:]
    counts = {}
    for i, res in results.items():
        owner, prop, spec = all_cases[i]
        counts[res["outcome"]] = counts.get(res["outcome"], 0) + 1
        assert res["outcome"] != "other", (all_cases[i], res)
        if res["outcome"] == "ok":
            assert res["finite"] and res["fatigue_in_0_1"], (all_cases[i], res)
        elif res["outcome"] == "ValueError":
            name = prop if owner.startswith(("obj", "pbone")) else f"halfjoint.{prop}"
            target = owner.partition(":")[2]
            # The property and its object; or an infeasible goal that names its object
            # (a valid bone whose chain cannot reach in 3D: the solver's level check).
            names_it = name in res["msg"] or (
                prop.endswith("goal_bone") and "goal" in res["msg"] and target in res["msg"]
            )
            assert names_it, (all_cases[i], res)
    # The seeded set exercises all three outcomes (a fuzz test that only ever passes the
    # happy path would be a test that cannot fail).
    assert counts.get("ok", 0) > 10 and counts.get("ValueError", 0) > 10, counts
    print("outcomes:", counts)
    assert _sha(scene) == sha, "the input .blend changed"
