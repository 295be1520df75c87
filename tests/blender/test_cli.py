"""scripts/halfjoint bake: outputs and error exits, run through subprocess."""

import csv
import json
import os
import subprocess

import bpy
import rigs

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.path.join(ROOT, "scripts", "halfjoint")


def _cli(*args):
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    return subprocess.run(
        ["/usr/bin/python3" if os.path.exists("/usr/bin/python3") else "python3", CLI, *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


def _scene(tmp_path, with_armature=True):
    if with_armature:
        rigs.loaded_arm()
    else:
        bpy.data.objects.new("Empty", None)
        bpy.context.scene.collection.objects.link(bpy.data.objects["Empty"])
    path = os.path.join(tmp_path, "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def test_bake_saves_into_the_new_reports_folder(tmp_path):
    # As the README's main command does: --save names a file in --out, which does not exist
    # yet (the reports are moved into place first, the scene saved after them).
    path = _scene(tmp_path)
    out = os.path.join(tmp_path, "new", "box")
    os.makedirs(os.path.dirname(out))
    saved = os.path.join(out, "baked.blend")
    r = _cli("bake", path, "--out", out, "--frames", "1:5", "--save", saved)
    assert r.returncode == 0, r.stderr + r.stdout
    assert os.path.isfile(saved) and os.path.isfile(os.path.join(out, "summary.json"))


def test_bake_writes_csv_json_png_and_saves(tmp_path):
    path = _scene(tmp_path)
    out = os.path.join(tmp_path, "out")
    saved = os.path.join(tmp_path, "baked.blend")
    r = _cli(
        "bake",
        path,
        "--out",
        out,
        "--frames",
        "1:60",
        "--guards",
        "off",
        "--time-scale",
        "10",
        "--save",
        saved,
    )
    assert r.returncode == 0, r.stderr + r.stdout
    assert "halfjoint bake: 60/60 frames" in r.stdout
    with open(os.path.join(out, "fatigue.csv")) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == [
        "frame",
        "time_s",
        "bone",
        "dof",
        "side",
        "torque_nm",
        "strength_nm",
        "normalized_torque",
        "mht_s",
        "fatigue",
    ]
    n_hj = len({(r["bone"], r["dof"], r["side"]) for r in rows})
    assert len(rows) == 60 * n_hj
    with open(os.path.join(out, "summary.json")) as fh:
        summary = json.load(fh)
    assert summary["settings"]["guards"] is False
    assert summary["settings"]["time_scale"] == 10.0
    assert len(summary["half_joints"]) == n_hj
    assert all("time_to_exhaustion_s" in h for h in summary["half_joints"])
    assert max(h["peak_fatigue"] for h in summary["half_joints"]) > 0.0
    with open(os.path.join(out, "fatigue.png"), "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.isfile(saved)


def test_missing_file_exits_nonzero(tmp_path):
    r = _cli("bake", os.path.join(tmp_path, "nope.blend"), "--out", str(tmp_path))
    assert r.returncode == 2 and "cannot read" in r.stderr


def test_unreadable_file_exits_nonzero(tmp_path):
    path = os.path.join(tmp_path, "junk.blend")
    with open(path, "w") as fh:
        fh.write("not a blend file")
    r = _cli("bake", path, "--out", str(tmp_path))
    assert r.returncode == 2 and "cannot open" in r.stderr


def test_bad_range_exits_nonzero(tmp_path):
    path = _scene(tmp_path)
    for bad in ("9:3", "a:b", "12"):
        r = _cli("bake", path, "--out", str(tmp_path), "--frames", bad)
        assert r.returncode == 2 and "--frames" in r.stderr


def test_no_armature_exits_nonzero(tmp_path):
    path = _scene(tmp_path, with_armature=False)
    r = _cli("bake", path, "--out", os.path.join(tmp_path, "o"))
    assert r.returncode == 2 and "no armature" in r.stderr


def test_render_slot_and_help():
    r = _cli("--help")
    assert r.returncode == 0 and "bake" in r.stdout


def test_addon_registers_without_the_module_and_says_why(tmp_path):
    script = os.path.join(tmp_path, "enable.py")
    with open(script, "w") as fh:
        fh.write(
            "import sys, addon_utils\n"
            f"sys.path.insert(0, {os.path.join(ROOT, 'addon')!r})\n"
            "def r(e):\n    raise e\n"
            "addon_utils.enable('halfjoint_fatigue', default_set=True, handle_error=r)\n"
            "import bpy\n"
            "from halfjoint_fatigue import native\n"
            "assert native.load() is None and hasattr(bpy.types, 'HALFJOINT_PT_fatigue')\n"
            "print('REGISTERED WITHOUT MODULE')\n"
        )
    env = dict(os.environ, HALFJOINT_BUILD=os.path.join(tmp_path, "no-build"))
    env.pop("PYTHONPATH", None)
    r = subprocess.run(
        [bpy.app.binary_path, "--background", "--factory-startup", "--python-exit-code", "1"]
        + ["--python", script],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "REGISTERED WITHOUT MODULE" in r.stdout
    assert "not importable" in r.stdout and "scripts/build.sh" in r.stdout
