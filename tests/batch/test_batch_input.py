"""Bad batch input is reported, row by row, before anything runs (no Blender started)."""

import json
import os
import socket
import time

import pytest
from conftest import BVH, SCENES, halfjoint, write_manifest


def _refused(tmp_path, *inputs, extra=()):
    out = tmp_path / "out"
    r = halfjoint("batch", *inputs, "--out", str(out), *extra, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "nothing was run" in r.stderr or "error" in r.stderr
    assert not out.exists() or not any(out.iterdir()), "a refused batch wrote something"
    return r.stderr


def test_manifest_rows_are_reported_with_their_numbers(tmp_path):
    text = (
        "input,task,frames,time_scale,step\n"
        f"{SCENES}/arm_lift.blend,bake,1:20,4,\n"  # row 2: good
        "nothere.blend,bake,1:20,,\n"  # row 3: missing file (relative to the manifest)
        f"{SCENES}/box_lift.blend,bake,9:3,,\n"  # row 4: end before start
        f"{BVH}/01_01.bvh,analyze,1:50,3,\n"  # row 5: time_scale is not an analyze setting
        f"{SCENES}/box_lift.blend,,1:x,abc,\n"  # row 6: bad range and a bad value
        f"{SCENES}/arm_lift.blend,,,,\n"  # row 7: the same shot name as row 2
    )
    err = _refused(tmp_path, write_manifest(tmp_path, text))
    lines = [ln.strip() for ln in err.splitlines()]
    assert (
        f"shots.csv row 3: input 'nothere.blend': no such readable file ({tmp_path}/nothere.blend)"
        in lines
    )
    assert "shots.csv row 4: frames 9:3: the end comes before the start" in lines
    assert any(
        ln.startswith("shots.csv row 5: unknown setting 'time_scale' for analyze") for ln in lines
    )
    assert "shots.csv row 6: frames must be A:B with integers, got '1:x'" in lines
    assert "shots.csv row 6: argument --time-scale: invalid float value: 'abc'" in lines
    assert any(
        ln.startswith("shots.csv row 7: shot name 'arm_lift' is also shots.csv row 2's")
        for ln in lines
    )
    assert not any("row 2:" in ln for ln in lines)
    assert "6 problem(s)" in err  # fmt: skip


def test_an_unknown_column_is_named(tmp_path):
    text = f"input,frames,colour\n{SCENES}/arm_lift.blend,1:5,red\n"
    err = _refused(tmp_path, write_manifest(tmp_path, text))
    assert "shots.csv row 1: unknown column(s) ['colour']" in err


def test_json_manifest_shots_are_numbered(tmp_path):
    path = tmp_path / "shots.json"
    path.write_text(json.dumps({"shots": [
        {"input": f"{SCENES}/arm_lift.blend", "frames": [1, 10]},
        {"input": f"{SCENES}/box_lift.blend", "settings": {"guards": "maybe"}},
        {"input": f"{BVH}/01_01.bvh", "settings": {"sex": "female", "wings": 2}},
        {"input": f"{SCENES}/box_lift.blend", "frames": "5:1", "name": "box2"},
    ]}))  # fmt: skip
    err = _refused(tmp_path, str(path))
    assert "shots.json shot 2: argument --guards: invalid choice: 'maybe'" in err
    assert "shots.json shot 3: unknown setting 'wings' for analyze" in err
    assert "shots.json shot 4: frames 5:1: the end comes before the start" in err
    assert "shot 1:" not in err


def test_a_missing_input_argument_is_named(tmp_path):
    err = _refused(tmp_path, f"{SCENES}/arm_lift.blend", str(tmp_path / "gone.bvh"))
    assert f"argument 2: input '{tmp_path}/gone.bvh': no such readable file" in err


def _closed_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed again when the with block ends


def test_an_unreachable_scheduler_is_a_clear_error_within_seconds(tmp_path):
    pytest.importorskip("distributed", reason="Dask distributed is not installed "
                        "(python3-distributed): the dask engine cannot be tried")  # fmt: skip
    addr = f"tcp://127.0.0.1:{_closed_port()}"
    t0 = time.monotonic()
    err = _refused(tmp_path, f"{SCENES}/arm_lift.blend", extra=("--engine", "dask",
                   "--scheduler", addr))  # fmt: skip
    took = time.monotonic() - t0
    assert f"cannot reach the Dask scheduler at {addr} within 5 s" in err
    # 5 s of connection attempts plus starting Python and importing dask on a loaded machine
    assert took < 30, took
    assert not os.path.exists(tmp_path / "out" / "shots")


def test_dask_engine_needs_a_scheduler(tmp_path):
    err = _refused(tmp_path, f"{SCENES}/arm_lift.blend", extra=("--engine", "dask"))
    assert "--engine dask needs --scheduler" in err
