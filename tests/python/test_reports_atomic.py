"""core/reports.py's writer: reports complete or absent, earlier ones kept unless forced."""

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "addon"))

from halfjoint_fatigue.core import reports  # noqa: E402  (addon/ on sys.path above)


def _writer(text):
    def write(path):
        with open(path, "w") as fh:
            fh.write(text)

    return write


def _failing(path):
    with open(path, "w") as fh:
        fh.write("half")
    raise RuntimeError("disk full (simulated)")


def _interrupted(path):
    with open(path, "w") as fh:
        fh.write("half")
    raise KeyboardInterrupt


def _listing(folder):
    return sorted(os.listdir(folder))


def test_new_folder_appears_whole(tmp_path):
    out = tmp_path / "a" / "out"
    paths = reports.write_reports(str(out), {"x.csv": _writer("1"), "y.json": _writer("2")})
    assert _listing(out) == ["x.csv", "y.json"]
    assert paths["x.csv"] == str(out / "x.csv") and (out / "y.json").read_text() == "2"
    assert _listing(tmp_path / "a") == ["out"]  # no temporary folder left


def test_failure_midway_leaves_no_folder(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        reports.write_reports(str(out), {"x.csv": _writer("1"), "y.json": _failing})
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("bad", [_failing, _interrupted])
def test_failure_midway_leaves_the_old_reports_untouched(tmp_path, bad):
    out = tmp_path / "out"
    reports.write_reports(str(out), {"x.csv": _writer("old"), "y.png": _writer("old")})
    with pytest.raises((RuntimeError, KeyboardInterrupt)):
        reports.write_reports(str(out), {"x.csv": _writer("new"), "y.png": bad}, force=True)
    assert _listing(out) == ["x.csv", "y.png"]
    assert (out / "x.csv").read_text() == "old" and (out / "y.png").read_text() == "old"


def test_earlier_reports_are_refused_unless_forced(tmp_path):
    out = tmp_path / "out"
    reports.write_reports(str(out), {"x.csv": _writer("old")})
    (out / "notes.txt").write_text("the user's")
    with pytest.raises(reports.ReportError, match=r"already holds x.csv: pass --force"):
        reports.write_reports(str(out), {"x.csv": _writer("new")})
    assert (out / "x.csv").read_text() == "old"
    reports.write_reports(str(out), {"x.csv": _writer("new")}, force=True)
    assert (out / "x.csv").read_text() == "new"
    assert (out / "notes.txt").read_text() == "the user's"  # other files are left alone
    assert _listing(out) == ["notes.txt", "x.csv"]


def test_unwritable_places_are_found_before_any_work(tmp_path):
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    for bad, why in (
        (str(afile), "not a folder"),
        (str(afile / "out"), "not a folder"),
        ("/proc/halfjoint-out", "cannot write in /proc"),
        ("", "empty"),
    ):
        with pytest.raises(reports.ReportError, match=why):
            reports.check_out_dir(bad)


def test_write_all_keys_and_refusal(tmp_path):
    import numpy as np

    rec = reports.BakeRecord(
        frames=[1, 2],
        time_s=np.array([0.5, 1.0]),
        half_joints=[("b", "X", "+"), ("b", "X", "-")],
        arrays={
            k: np.array([[0.1, 0.0], [0.2, 0.0]])
            for k in ("torque", "strength", "normalized_torque", "mht", "fatigue")
        },
    )
    out = str(tmp_path / "r")
    paths = reports.write_all(rec, out, force=False)
    assert set(paths) == {"csv", "json", "png"}
    assert all(os.path.getsize(p) > 0 for p in paths.values())
    with pytest.raises(reports.ReportError, match="fatigue.csv, summary.json, fatigue.png"):
        reports.write_all(rec, out, force=False)
