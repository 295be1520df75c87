"""The paper's arm case study (scripts/arm_case_study.py) shows the expected shape: with the
fatigue guards on, the most fatigued half-joint peaks lower and later, the posture differs,
and the reach task holds while it is feasible."""

import os
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts"))

import arm_case_study as arm  # noqa: E402  (scripts/, on sys.path above)

# Coarser than the documented run (5 s frames), same shape; a few hundred frames in total.
COARSE = dict(minutes=15.0, dt_sim=10.0, beta=0.1)  # beta per frame, scaled with the frame


@pytest.fixture(scope="module")
def runs():
    return arm.run(False, **COARSE), arm.run(True, **COARSE)


def test_guards_lower_and_delay_the_peak(runs):
    off, on = runs
    s_off, s_on = arm.summary(off), arm.summary(on)
    assert s_off["peak"] > 0.95  # without guards the shoulder flexors exhaust
    assert s_on["peak"] < s_off["peak"] - 0.05
    assert s_on["time"] > s_off["time"]


def test_posture_differs(runs):
    off, on = runs
    assert np.abs(off["angles"][-1] - on["angles"][-1]).max() > np.radians(20)


def test_reach_holds_while_feasible(runs):
    off, on = runs
    for r in runs:
        ok = arm.feasible(r)
        assert ok.mean() > 0.9
        assert r["reach_error"][ok].max() < 1e-3


def test_script_writes_csv_and_png(tmp_path):
    import matplotlib  # noqa: F401  (scripts/setup.sh installs it; the PNG needs it)

    arm.main(["--out", str(tmp_path), "--minutes", "2", "--dt", "10"])
    for name in ("arm_guards_off.csv", "arm_guards_on.csv", "arm_case_study.png"):
        assert (tmp_path / name).stat().st_size > 0
    header = (tmp_path / "arm_guards_on.csv").read_text().splitlines()[0].split(",")
    assert "fatigue_shoulder_flexion" in header and "reach_error_m" in header
