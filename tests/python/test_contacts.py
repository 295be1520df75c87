"""Foot contacts from trajectories (core/contacts.py, no Blender).

Synthetic gaits whose contacts are known by construction: a foot planted on a floor at a
known height, lifted, carried forward and put down again; a jump with both feet off.
"""

import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "addon"))

from halfjoint_fatigue.core import contacts  # noqa: E402

DT = 1.0 / 120.0
FLOOR = 0.37  # m: not zero, so the floor must really be estimated


def _foot(n, planted, ball_offset=0.02, heel_offset=0.08, x0=0.0, lift=0.15, advance=0.6):
    """Heel and ball trajectories: still on the floor where ``planted``, else a swing arc
    (up to ``lift`` m, moving forward ``advance`` m per swing)."""
    heel = np.zeros((n, 3))
    ball = np.zeros((n, 3))
    x = x0
    swing_start = None
    for i in range(n):
        if planted[i]:
            z = 0.0
            swing_start = None
        else:
            if swing_start is None:
                swing_start = i
                length = np.argmax(planted[i:]) if planted[i:].any() else n - i
            s = (i - swing_start + 1) / (length + 1)
            z = lift * np.sin(np.pi * s)
            x += advance / (length + 1)
        heel[i] = (x, 0.1, FLOOR + heel_offset + z)
        ball[i] = (x + 0.15, 0.1, FLOOR + ball_offset + z)
    return heel, ball


def _walk(n=1200):
    t = np.arange(n) * DT
    phase = (t / 1.2) % 1.0  # 1.2 s gait cycle
    left = phase < 0.6  # each foot down 60 % of the cycle: two double-support phases
    right = ((phase + 0.5) % 1.0) < 0.6
    lh, lb = _foot(n, left)
    rh, rb = _foot(n, right, x0=0.3)
    traj = {("L", "heel"): lh, ("L", "ball"): lb, ("R", "heel"): rh, ("R", "ball"): rb}
    return traj, left, right


def test_walk_contacts_match_the_planted_frames():
    traj, left, right = _walk()
    c = contacts.detect(traj, DT)
    assert c.floor_z == pytest.approx(FLOOR + 0.02, abs=1e-6)
    for side, truth in (("L", left), ("R", right)):
        got = c.foot(side)
        # Hysteresis and the speed smoothing shift edges by a few frames, not more.
        assert np.mean(got == truth) > 0.95, side
        assert got[truth].mean() > 0.95  # planted frames are found
    phases = c.phases()
    both = left & right
    double = np.array([p == contacts.DOUBLE for p in phases])
    # Double support lasts 0.12 s here: a few frames lost at each edge is the resolution.
    assert double[both].mean() > 0.75
    assert both[double].mean() > 0.95  # and what is called double support is
    assert contacts.FLIGHT not in phases  # walking never leaves the floor with both feet


def test_jump_gives_flight_frames():
    n = 600
    t = np.arange(n) * DT
    down = (t < 2.0) | (t > 2.5)  # both feet down, then 0.5 s in the air
    lh, lb = _foot(n, down, lift=0.4, advance=0.0)
    rh, rb = _foot(n, down, x0=0.3, lift=0.4, advance=0.0)
    c = contacts.detect(
        {("L", "heel"): lh, ("L", "ball"): lb, ("R", "heel"): rh, ("R", "ball"): rb}, DT
    )
    phases = np.array(c.phases())
    air = (t > 2.08) & (t < 2.42)
    assert (phases[air] == contacts.FLIGHT).all()
    assert (phases[t < 1.9] == contacts.DOUBLE).all()
    spans = contacts.intervals(list(phases), list(range(n)))
    assert [s["support"] for s in spans] == ["double", "flight", "double"]


def test_hysteresis_keeps_a_noisy_planted_foot_down():
    # A planted point whose height jitters across the "on" threshold stays on: only the
    # "off" thresholds end a contact.
    rng = np.random.default_rng(3)
    n = 400
    z = 0.035 + 0.008 * rng.standard_normal(n)  # around height_on = 0.04 m
    near_on, near_off = z < 0.04, z < 0.07
    still = np.ones(n, dtype=bool)
    on = contacts.hysteresis(near_on, near_off, still, still)
    first = int(np.argmax(on))
    assert on[first:].all()
    # Without hysteresis the same signal flickers.
    assert np.count_nonzero(np.diff(near_on.astype(int))) > 20


def test_a_fast_foot_near_the_floor_is_no_contact():
    # A foot skimming the floor at walking speed (a shuffle) is not a support.
    n = 240
    x = np.linspace(0, 2.0, n)  # 2 m in 2 s: 1 m/s
    heel = np.c_[x, np.zeros(n), np.full(n, 0.08)]
    ball = np.c_[x + 0.15, np.zeros(n), np.full(n, 0.02)]
    still = np.c_[np.zeros(n), np.full(n, 0.3), np.full(n, 0.08)]
    still_b = still + (0.15, 0, -0.06)
    c = contacts.detect(
        {("L", "heel"): heel, ("L", "ball"): ball, ("R", "heel"): still, ("R", "ball"): still_b}, DT
    )
    assert not c.foot("L").any()
    assert c.foot("R").all()


def test_short_touch_is_dropped():
    on = np.zeros(100, dtype=bool)
    on[10:13] = True  # 3 samples
    on[40:80] = True
    out = contacts.drop_short_runs(on, 6)
    assert not out[10:13].any() and out[40:80].all()


def test_support_point_by_contact_kind():
    head, tail = (0, 0, 0.1), (0, -0.15, 0.02)
    assert contacts.support_point(head, tail, True, False) == pytest.approx(head)
    assert contacts.support_point(head, tail, False, True) == pytest.approx(tail)
    assert contacts.support_point(head, tail, True, True) == pytest.approx((0, -0.075, 0.06))


def test_bad_inputs_are_named():
    traj, _, _ = _walk(50)
    bad = dict(traj)
    bad[("L", "ball")] = bad[("L", "ball")].copy()
    bad[("L", "ball")][5, 2] = np.nan
    with pytest.raises(ValueError, match=r"\('L', 'ball'\).*not finite"):
        contacts.detect(bad, DT)
    del bad[("R", "heel")]
    with pytest.raises(ValueError, match="no trajectory"):
        contacts.detect(bad, DT)
    with pytest.raises(ValueError, match="frame time"):
        contacts.detect(traj, 0.0)
    with pytest.raises(ValueError, match="height_off"):
        contacts.detect(traj, DT, contacts.ContactSettings(height_on=0.1, height_off=0.05))


def test_analysis_csv_is_the_bakes_byte_for_byte(tmp_path):
    # analysis_report.write_fatigue_csv is a faster writer of reports.write_csv's file.
    from halfjoint_fatigue.core import reports

    rng = np.random.default_rng(1)
    n, h = 7, 6
    arrays = {
        k: rng.standard_normal((n, h)) * 10
        for k in ("torque", "strength", "normalized_torque", "mht", "fatigue")
    }
    arrays["torque"][0, 0] = -0.0
    arrays["fatigue"][1, 2] = np.nan
    rec = reports.BakeRecord(
        frames=list(range(3, 3 + n)),
        time_s=np.arange(n) / 120.0,
        half_joints=[
            ("Bone, with comma", "X", "+"),
            ("Bone, with comma", "X", "-"),
            ('Q"uote', "Y", "+"),
            ('Q"uote', "Y", "-"),
            ("50% plain", "Z", "+"),
            ("50% plain", "Z", "-"),
        ],  # fmt: skip
        arrays=arrays,
    )
    from halfjoint_fatigue import analysis_report as mod  # no bpy at import

    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    reports.write_csv(rec, str(a))
    mod.write_fatigue_csv(rec, str(b))
    assert a.read_bytes() == b.read_bytes()


def test_free_fall_is_flight_and_a_hang_is_unsupported():
    n = 240
    t = np.arange(n) * DT
    phases = ["double"] * 20 + ["flight"] * 60 + ["double"] * 20 + ["flight"] * 140
    z = np.full(n, 1.0)
    tf = t[20:80] - t[20]
    z[20:80] = 1.0 + 1.4 * tf - 0.5 * 9.81 * tf**2  # thrown up at 1.4 m/s: a 0.5 s jump
    z[100:] = 1.3 + 0.01 * np.sin(t[100:] * 3)  # held up 1.17 s, barely moving: a hang
    out, runs = contacts.classify_flight(phases, z, DT)
    assert out[20:80] == ["flight"] * 60
    assert runs[0]["g_fit"] == pytest.approx(9.81, rel=1e-6)
    assert out[100:] == ["unsupported"] * 140 and runs[1]["kind"] == "unsupported"
    # A fall lasting longer than any jump (1.5 s at g) is not taken for a jump either.
    long = ["flight"] * 180
    tl = np.arange(180) * DT
    out, runs = contacts.classify_flight(long, 10 - 0.5 * 9.81 * tl**2, DT)
    assert set(out) == {"unsupported"} and runs[0]["g_fit"] == pytest.approx(9.81, rel=1e-6)
