"""scripts/halfjoint: bad options and scenes refused up front, reports complete or absent.

Every bad command line of docs/RELIABILITY.md ("Add-on and CLI"), through the real command (subprocess).
"""

import hashlib
import os
import signal
import subprocess
import time

import bpy
import pytest
import rigs
from test_cli import CLI, ROOT, _cli


def _scene(tmp_path, name="scene.blend", setup=None):
    bpy.ops.wm.read_homefile(use_empty=True)  # one loaded arm per saved scene
    obj = rigs.loaded_arm()
    if setup is not None:
        setup(obj)
    path = os.path.join(tmp_path, name)
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def _one_error_line(r, *words):
    lines = [line for line in r.stderr.splitlines() if line.startswith("halfjoint ")]
    assert len(lines) == 1, r.stderr + r.stdout
    assert "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def _sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def test_two_armatures_without_armature_is_an_error_listing_them(tmp_path):
    def second(obj):
        rigs.build(rigs.armature("Zeta"), [("b", None, (0, 0, 0), (0, 0.1, 0))])
        bpy.context.scene.halfjoint.armature = None

    path = _scene(tmp_path, setup=second)
    r = _cli("bake", path, "--out", os.path.join(tmp_path, "o"), "--frames", "1:3")
    assert r.returncode == 2
    _one_error_line(r, "2 armatures", "'Arm'", "'Zeta'", "--armature")
    assert not os.path.exists(os.path.join(tmp_path, "o"))
    r = _cli(
        "bake", path, "--out", os.path.join(tmp_path, "o"), "--frames", "1:3", "--armature", "Arm"
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize(
    "frames, words",
    [
        ("2000000:2000002", ["frame 2000000", "-1048574..1048574"]),
        ("1:100000000", ["frame 100000000", "1048574"]),
    ],
)
def test_frames_beyond_blenders_limit_are_refused_up_front(tmp_path, frames, words):
    path = _scene(tmp_path)
    t0 = time.monotonic()
    r = _cli("bake", path, "--out", os.path.join(tmp_path, "o"), "--frames", frames)
    assert r.returncode == 2
    _one_error_line(r, "--frames", *words)
    assert "frames (" not in r.stdout  # no progress: refused before Blender started
    assert time.monotonic() - t0 < 60


def test_bake_larger_than_the_size_cap_is_refused_with_the_numbers(tmp_path):
    from halfjoint_fatigue.core import frame_range

    path = _scene(tmp_path)  # loaded arm: upper arm 3 + forearm 3 + hand 3 dofs = 18 hj
    r = _cli("bake", path, "--out", os.path.join(tmp_path, "o"), "--frames=-1048574:1048574")
    assert r.returncode == 2
    n = 2 * 1048574 + 1
    per_frame = 18 + frame_range.FRAME_OVERHEAD
    _one_error_line(
        r,
        f"{n} frames x (18 half-joints + {frame_range.FRAME_OVERHEAD}) = {n * per_frame}",
        f"cap of {frame_range.MAX_CELLS}",
        f"at most {frame_range.MAX_CELLS // per_frame} frames",
    )
    assert "frames (" not in r.stdout


@pytest.mark.parametrize("value", ["inf", "nan", "0", "-1", "1e7"])
def test_bad_time_scale_is_refused(tmp_path, value):
    path = _scene(tmp_path)
    r = _cli("bake", path, "--out", os.path.join(tmp_path, "o"), f"--time-scale={value}")
    assert r.returncode == 2
    _one_error_line(r, "--time-scale")


@pytest.mark.parametrize(
    "option, value",
    [
        ("--arc-thickness", "nan"),
        ("--arc-thickness", "0"),
        ("--arc-thickness", "-0.1"),
        ("--arc-radius-scale", "0"),
        ("--arc-radius-scale", "inf"),
        ("--arc-min-peak", "nan"),
        ("--arc-min-peak", "2"),
        ("--samples", "0"),
        ("--frame", "5000000"),
        ("--frames", "1:2000000"),
    ],
)
def test_render_bad_sizes_are_refused(tmp_path, option, value):
    path = _scene(tmp_path)
    r = _cli("render", path, "--out", os.path.join(tmp_path, "o"), f"{option}={value}")
    assert r.returncode == 2, r.stderr
    _one_error_line(r, option)
    assert not os.path.exists(os.path.join(tmp_path, "o"))


@pytest.mark.parametrize("command", ["bake", "render"])
def test_empty_out_is_refused(tmp_path, command):
    path = _scene(tmp_path)
    r = _cli(command, path, "--out", "")
    assert r.returncode == 2
    _one_error_line(r, "--out", "''")


@pytest.mark.parametrize("where", ["under_a_file", "proc"])
def test_unwritable_out_is_found_before_computing(tmp_path, where):
    path = _scene(tmp_path)
    afile = os.path.join(tmp_path, "afile")
    with open(afile, "w") as fh:
        fh.write("x")
    out = os.path.join(afile, "out") if where == "under_a_file" else "/proc/halfjoint-out"
    r = _cli("bake", path, "--out", out, "--frames", "1:5")
    assert r.returncode == 2
    _one_error_line(r, "--out")
    assert "frames (" not in r.stdout


def test_earlier_reports_are_kept_unless_force(tmp_path):
    path = _scene(tmp_path)
    out = os.path.join(tmp_path, "o")
    assert _cli("bake", path, "--out", out, "--frames", "1:5").returncode == 0
    before = {n: _sha(os.path.join(out, n)) for n in os.listdir(out)}
    assert sorted(before) == ["fatigue.csv", "fatigue.png", "summary.json"]
    r = _cli("bake", path, "--out", out, "--frames", "1:8")
    assert r.returncode == 2
    _one_error_line(r, "already holds fatigue.csv, summary.json, fatigue.png", "--force")
    assert {n: _sha(os.path.join(out, n)) for n in os.listdir(out)} == before
    r = _cli("bake", path, "--out", out, "--frames", "1:8", "--force")
    assert r.returncode == 0, r.stderr
    with open(os.path.join(out, "fatigue.csv")) as fh:
        assert sum(1 for _ in fh) == 1 + 8 * 18  # header + 8 frames x 18 half-joints
    assert sorted(os.listdir(out)) == sorted(before)  # no temporary folder left


def _keyed_negative(obj):
    w = bpy.context.scene.objects["Weight"]
    w["halfjoint_load_kg"] = 2.0
    w.keyframe_insert('["halfjoint_load_kg"]', frame=1)
    w["halfjoint_load_kg"] = -2.0  # linear keys: below zero from frame 16 on
    w.keyframe_insert('["halfjoint_load_kg"]', frame=30)


def _driven_negative(obj):
    w = bpy.context.scene.objects["Weight"]
    fc = w.driver_add('["halfjoint_load_kg"]')
    fc.driver.type = "SCRIPTED"
    fc.driver.expression = "2 - frame / 4"  # a simple expression: below zero from frame 9


@pytest.mark.parametrize("kind", ["keyed", "driven"])
def test_failure_midway_leaves_the_old_reports_untouched(tmp_path, kind):
    good = _scene(tmp_path, "good.blend")
    bad = _scene(
        tmp_path, "bad.blend", setup=_keyed_negative if kind == "keyed" else _driven_negative
    )
    out = os.path.join(tmp_path, "o")
    assert _cli("bake", good, "--out", out, "--frames", "1:40").returncode == 0
    before = {n: _sha(os.path.join(out, n)) for n in os.listdir(out)}
    scene_sha = _sha(bad)
    r = _cli("bake", bad, "--out", out, "--frames", "1:40", "--force")
    assert r.returncode == 2, r.stderr
    line = _one_error_line(r, "'Weight'", "halfjoint_load_kg", "[0, 10000]")
    if kind == "keyed":  # keys are checked over the range before the first frame
        assert "keyed, at frame 16" in line and "frames 1:40" not in r.stdout
    else:  # a driver only at its frame: the bake stops there and writes nothing
        assert "got -0.25" in line and "frames 1:40" in r.stdout, line
    assert {n: _sha(os.path.join(out, n)) for n in os.listdir(out)} == before
    assert _sha(bad) == scene_sha


def test_zero_dof_rig_bake_exits_2_with_one_line(tmp_path):
    def lock(obj):
        for pb in obj.pose.bones:
            pb.lock_rotation = (True, True, True)

    path = _scene(tmp_path, setup=lock)
    r = _cli("bake", path, "--out", os.path.join(tmp_path, "o"), "--frames", "1:5")
    assert r.returncode == 2, r.stderr  # it was 245 (SIGSEGV in the native step)
    _one_error_line(r, "armature 'Arm' has no rotational dofs", "nothing to compute")
    assert not os.path.exists(os.path.join(tmp_path, "o"))


@pytest.mark.parametrize(
    "setup, words",
    [
        (
            lambda obj: obj.pose.bones["hand.L"].__setitem__("halfjoint_support", "False"),
            ["'hand.L'", "halfjoint_support", "'False'"],
        ),
        (
            lambda obj: bpy.context.scene.objects["Weight"].__setitem__("halfjoint_goal_bone", "x"),
            ["'Weight'", "halfjoint_goal_bone", "'x'"],
        ),
    ],
)
def test_bad_scene_inputs_exit_2_before_any_frame(tmp_path, setup, words):
    path = _scene(tmp_path, setup=setup)
    r = _cli("bake", path, "--out", os.path.join(tmp_path, "o"), "--frames", "1:5")
    assert r.returncode == 2
    _one_error_line(r, *words)
    assert "frames (" not in r.stdout


def test_ctrl_c_ends_with_one_line_and_writes_nothing(tmp_path):
    path = _scene(tmp_path)
    out = os.path.join(tmp_path, "o")
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    proc = subprocess.Popen(
        ["/usr/bin/python3", CLI, "bake", path, "--out", out, "--frames", "1:200000"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group: Ctrl-C goes to launcher and Blender
    )
    for line in proc.stdout:
        if "frames (" in line:  # computing
            break
    os.killpg(proc.pid, signal.SIGINT)
    rest, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = [line for line in err.splitlines() if line.startswith("halfjoint ")]
    # Said by the Blender side (the bake cancelled), not by the launcher giving up on it.
    assert len(lines) == 1 and "interrupted: no reports written" in lines[0], err
    assert "internal break" not in rest and "Blender killed" not in rest  # Blender's handler
    assert "Traceback" not in err
    assert not os.path.exists(out)
    assert os.listdir(tmp_path) == ["scene.blend"]  # no temporary folder beside it either
