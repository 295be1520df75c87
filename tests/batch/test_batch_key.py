"""The resume key: what makes two runs the same shot, and what does not (no Blender)."""

import shutil

import halfjoint_fatigue
from conftest import SCENES, halfjoint
from halfjoint_cli import batch_key


def _key(args, path):
    ns = batch_key.parse_command(["bake", str(path), *args])
    return batch_key.shot_key(ns, batch_key.file_sha256(str(path)))


def test_the_key_follows_content_settings_and_version(tmp_path, monkeypatch):
    scene = tmp_path / "a.blend"
    shutil.copy(f"{SCENES}/arm_lift.blend", scene)
    base = _key(["--time-scale", "2"], scene)
    # the same shot, however it is written, wherever the file is
    assert _key(["--time-scale", "2.0"], scene) == base
    assert _key(["--time-scale", "2", "--frames", " 1 : 360 "], scene) != base  # a range given
    assert _key(["--frames", "1:360", "--time-scale", "2"], scene) == _key(
        ["--time-scale", "2", "--frames", " 1 : 360 "], scene
    )
    moved = tmp_path / "b.blend"
    shutil.copy(scene, moved)
    assert _key(["--time-scale", "2"], moved) == base
    # another setting, another content, another version: another shot
    assert _key(["--time-scale", "3"], scene) != base
    assert _key(["--time-scale", "2", "--guards", "off"], scene) != base
    with open(moved, "ab") as fh:
        fh.write(b"\0")
    assert _key(["--time-scale", "2"], moved) != base
    monkeypatch.setattr(halfjoint_fatigue, "__version__", "9.9.9", raising=False)
    assert batch_key.module_version() == "9.9.9"
    assert _key(["--time-scale", "2"], scene) != base


def test_module_version_is_the_addons_today():
    v = getattr(halfjoint_fatigue, "__version__", None)
    expected = v or ".".join(map(str, halfjoint_fatigue.bl_info["version"]))
    assert batch_key.module_version() == expected


def test_batch_shot_refuses_bad_commands(tmp_path):
    out = str(tmp_path / "o")
    scene = f"{SCENES}/arm_lift.blend"
    for args, msg in (
        (["--", "render", scene], "give the shot's command after --"),
        (["--", "bake", scene, "--out", "x"], "--out and --force belong before --"),
        (["--name", "../x", "--", "bake", scene], "--name '../x' must be letters"),
        (["--", "bake", str(tmp_path / "no.blend")], "no such readable file"),
    ):
        r = halfjoint("batch-shot", "--out", out, *args, timeout=120)
        assert r.returncode == 2 and msg in r.stderr, (args, r.stderr)
    assert not (tmp_path / "o" / "shots").exists() or not any((tmp_path / "o" / "shots").iterdir())
