"""Python surface of the two-foot split (MODEL.md 2), the inverse dynamics and the smoothing
differentiator (docs/DYNAMICS.md): numbers from the moment balance and closed forms, shapes,
and errors that name the argument."""

import importlib.util
import math
import pathlib

import numpy as np
import pytest

import halfjoint

G = 9.81
REPO = pathlib.Path(__file__).resolve().parents[2]


def stance():
    """Feet wider than the hips, all in the plane y = 0 (as test_support_split.cpp): a
    75 kg figure, soles at x = +-0.23; bones pelvis, trunk, thigh/shank/foot .L/.R with
    dofs (X, Y)."""
    X, Y, Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)
    sk = halfjoint.Skeleton()
    sk.add_bone("pelvis", -1, (0, 0, 0.9), (0, 0, 1.0), [X, Y, Z], mass=10.0)
    sk.add_bone("trunk", 0, (0, 0, 1.0), (0, 0, 1.6), [X, Y], mass=36.0, com=0.45)
    for m, side in ((1.0, ".L"), (-1.0, ".R")):
        thigh = sk.add_bone(
            "thigh" + side, 0, (m * 0.1, 0, 0.9), (m * 0.15, 0, 0.5), [X, Y], mass=10.0, com=0.43
        )
        shank = sk.add_bone(
            "shank" + side,
            thigh,
            (m * 0.15, 0, 0.5),
            (m * 0.2, 0, 0.1),
            [X, Y],
            mass=3.5,
            com=0.44,
        )
        sk.add_bone("foot" + side, shank, (m * 0.2, 0, 0.1), (m * 0.26, 0, 0.0), [X, Y], mass=1.0)
    sk.set_angles(np.zeros(sk.n_dofs))
    return sk


FEET = [("foot.L", (0.23, 0, 0)), ("foot.R", (-0.23, 0, 0))]


def test_load_to_one_side_splits_by_the_moment_balance():
    sk = stance()
    loads = [("trunk", (0.3, 0, 1.3), (0, 0, -20 * G))]
    split = sk.support_split(FEET, loads=loads)
    t = (0.23 - 20 * 0.3 / 95) / 0.46  # by hand: resultant at x = 6/95 m
    assert split["t"] == pytest.approx(t, abs=1e-12)
    assert split["shares"] == pytest.approx([1 - t, t], abs=1e-12)
    assert not split["tipping"]
    old = sk.support_split(FEET, loads=loads, split="segment_mass")
    assert old["t"] == pytest.approx(0.5, abs=1e-12)
    tau = sk.muscle_torques(loads=loads, supports=FEET)
    tau_old = sk.muscle_torques(loads=loads, supports=FEET, split="segment_mass")
    hip_l, hip_r = 6, 12  # frontal (Y) dofs of thigh.L, thigh.R: pelvis 0-2, trunk 3-4
    assert abs(tau[hip_l]) > abs(tau[hip_r]) + 1.0
    assert not np.allclose(tau, tau_old)
    assert set(halfjoint.SUPPORT_SPLITS) == {"resultant", "segment_mass"}


def test_tipping_is_reported_with_the_unclamped_t():
    sk = stance()
    split = sk.support_split(FEET, loads=[("trunk", (0.9, 0, 1.3), (0, 0, -60 * G))])
    assert split["tipping"]
    assert split["t"] == 0.0
    assert split["t_unclamped"] == pytest.approx((0.23 - 60 * 0.9 / 135) / 0.46, abs=1e-12)
    one = sk.support_split(FEET[:1])
    assert math.isnan(one["t"]) and not one["tipping"]


def test_simulation_frames_carry_the_split_and_the_option():
    sk = stance()
    rest_loads = [("trunk", (0.9, 0, 1.3), (0, 0, -60 * G))]
    sim = halfjoint.Simulation(sk)
    sim.set_loads(loads=rest_loads, supports=FEET)
    out = sim.evaluate()
    assert out["tipping"] is True
    assert out["support_t"] == 0.0
    assert out["support_t_unclamped"] < 0
    old = halfjoint.Simulation(sk, support_split="segment_mass")
    old.set_loads(loads=rest_loads, supports=FEET)
    assert old.evaluate()["support_t"] == pytest.approx(0.5, abs=1e-12)
    with pytest.raises(ValueError, match="support_split.*'sideways'"):
        halfjoint.Simulation(sk, support_split="sideways")
    with pytest.raises(ValueError, match="support_split"):
        sk.muscle_torques(supports=FEET, split="nope")


# ---- inverse dynamics -----------------------------------------------------------------


def vertical_arm(l1=0.30, l2=0.27, m1=2.0, m2=1.5, c1=0.55, c2=0.45):
    sk = halfjoint.Skeleton()
    sk.add_bone("upper_arm", -1, (0, 0, 0), (l1, 0, 0), [(0, -1, 0)], mass=m1, com=c1)
    sk.add_bone("forearm", 0, (l1, 0, 0), (l1 + l2, 0, 0), [(0, -1, 0)], mass=m2, com=c2)
    return sk


def test_inverse_dynamics_two_link_arm_closed_form_one_frame_and_batch():
    l1, l2, m1, m2, f1, f2 = 0.30, 0.27, 2.0, 1.5, 0.55, 0.45
    sk = vertical_arm()
    c1, c2, i1, i2 = f1 * l1, f2 * l2, m1 * l1**2 / 12, m2 * l2**2 / 12
    rng = np.random.default_rng(5)
    q, qd, qdd = rng.uniform(-3, 3, (3, 7, 2))
    expected = []
    for a, b, c in zip(q, qd, qdd, strict=True):
        cos2, sin2 = math.cos(a[1]), math.sin(a[1])
        m12 = i2 + m2 * (c2**2 + l1 * c2 * cos2)
        g2 = m2 * c2 * G * math.cos(a[0] + a[1])
        g1 = (m1 * c1 + m2 * l1) * G * math.cos(a[0]) + g2
        t1 = (
            (i1 + i2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2)) * c[0]
            + m12 * c[1]
            - m2 * l1 * c2 * sin2 * (2 * b[0] * b[1] + b[1] ** 2)
            + g1
        )
        t2 = m12 * c[0] + (i2 + m2 * c2**2) * c[1] + m2 * l1 * c2 * sin2 * b[0] ** 2 + g2
        expected.append((t1, t2))
    batch = halfjoint.inverse_dynamics(sk, q, qd, qdd)
    assert batch["muscle_torque"].shape == (7, 2)
    np.testing.assert_allclose(batch["muscle_torque"], expected, atol=1e-10)
    one = halfjoint.inverse_dynamics(sk, q[3], qd[3], qdd[3])
    np.testing.assert_allclose(one["muscle_torque"], expected[3], atol=1e-10)
    assert math.isnan(one["support_t"])


def test_still_pose_equals_the_statics_and_the_floor_carries_the_weight():
    sk = stance()
    loads = [("trunk", (0.3, 0, 1.3), (0, 0, -20 * G))]
    zero = np.zeros(sk.n_dofs)
    dyn = halfjoint.inverse_dynamics(sk, zero, zero, zero, loads=loads, supports=FEET)
    np.testing.assert_allclose(
        dyn["muscle_torque"], sk.muscle_torques(loads=loads, supports=FEET), atol=1e-12
    )
    np.testing.assert_allclose(dyn["ground_force"], (0, 0, 95 * G), atol=1e-9)
    # Rising: the root accelerates up at 2 m/s^2 -> the floor pushes 75 kg * (g + 2) plus
    # the load, which is a force (20 kg * g), not a mass that accelerates with the body.
    up = halfjoint.inverse_dynamics(
        sk, zero, zero, zero, loads=loads, supports=FEET, root_acceleration=(0, 0, 2.0)
    )
    np.testing.assert_allclose(up["ground_force"], (0, 0, 75 * (G + 2) + 20 * G), atol=1e-9)


def test_rest_points_and_supports_per_frame():
    sk = stance()
    n = sk.n_dofs
    q = np.zeros((3, n))
    supports = [FEET, FEET[:1], []]
    out = halfjoint.inverse_dynamics(sk, q, q, q, supports_per_frame=supports, rest_points=True)
    assert out["muscle_torque"].shape == (3, n)
    assert out["support_shares"].tolist() == [pytest.approx([0.5, 0.5]), [1.0, 0.0], [0.0, 0.0]]
    assert out["tipping"].dtype == bool
    with pytest.raises(ValueError, match="supports_per_frame: expected 3"):
        halfjoint.inverse_dynamics(sk, q, q, q, supports_per_frame=supports[:2])


def test_inverse_dynamics_errors_name_the_argument():
    sk = vertical_arm()
    ok = np.zeros(2)
    with pytest.raises(ValueError, match="qd: expected 2"):
        halfjoint.inverse_dynamics(sk, ok, np.zeros(3), ok)
    with pytest.raises(ValueError, match="qdd: frame 0 value 1"):
        halfjoint.inverse_dynamics(sk, ok, ok, np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="same shape"):
        halfjoint.inverse_dynamics(sk, np.zeros((4, 2)), np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="root_acceleration"):
        halfjoint.inverse_dynamics(sk, ok, ok, ok, root_acceleration=(0, 1))
    with pytest.raises(ValueError, match="unknown bone 'hand'"):
        halfjoint.inverse_dynamics(sk, ok, ok, ok, loads=[("hand", (0, 0, 0), (0, 0, -1))])


def test_set_inertia_is_used_and_checked():
    sk = vertical_arm()
    q, qd, qdd = np.zeros(2), np.zeros(2), np.array([0.0, 10.0])
    rod = halfjoint.inverse_dynamics(sk, q, qd, qdd)["muscle_torque"][1]
    np.testing.assert_allclose(sk.rest_inertia("forearm")[1, 1], 1.5 * 0.27**2 / 12)
    sk.set_inertia("forearm", np.diag([0.001, 0.02, 0.02]))
    heavier = halfjoint.inverse_dynamics(sk, q, qd, qdd)["muscle_torque"][1]
    # tau_2 = (I_2 + m_2 c_2^2) qdd_2 + gravity: only I_2 changed.
    assert heavier - rod == pytest.approx((0.02 - 1.5 * 0.27**2 / 12) * 10.0, abs=1e-12)
    with pytest.raises(ValueError, match="bone 'forearm'.*not physical"):
        sk.set_inertia("forearm", np.diag([1.0, 0.1, 0.1]))
    sk.set_inertia("forearm", None)
    assert halfjoint.inverse_dynamics(sk, q, qd, qdd)["muscle_torque"][1] == rod


# ---- the smoothing differentiator ------------------------------------------------------


def test_smooth_derivatives_exact_on_a_cubic_and_shaped_as_the_input():
    dt = 1 / 120
    t = np.arange(40) * dt
    x = 1 - 2 * t + 3 * t**2 - 4 * t**3
    out = halfjoint.smooth_derivatives(x, dt, window=7, order=3)
    np.testing.assert_allclose(out["value"], x, atol=1e-10)
    np.testing.assert_allclose(out["velocity"], -2 + 6 * t - 12 * t**2, atol=1e-7)
    np.testing.assert_allclose(out["acceleration"], 6 - 24 * t, atol=1e-4)
    two = halfjoint.smooth_derivatives(np.stack([x, 2 * x], axis=1), dt)
    assert two["acceleration"].shape == (40, 2)
    np.testing.assert_allclose(two["acceleration"][:, 1], 2 * two["acceleration"][:, 0])
    with pytest.raises(ValueError, match="window must be odd"):
        halfjoint.smooth_derivatives(x, dt, window=8)
    with pytest.raises(ValueError, match="frame 3"):
        bad = x.copy()
        bad[3] = np.inf
        halfjoint.smooth_derivatives(bad, dt)


def test_pendulum_clip_through_the_differentiator_matches_the_closed_form():
    # A rod pendulum swinging q = A sin(w t), sampled at 120 Hz like a clip.
    m, length, amp, w, dt = 1.2, 0.5, 0.6, 2 * math.pi * 1.5, 1 / 120
    sk = vertical_arm(l1=length, l2=0.1, m1=m, m2=0.0, c1=0.5)
    t = np.arange(240) * dt
    q = np.stack([amp * np.sin(w * t), np.zeros_like(t)], axis=1)
    d = halfjoint.smooth_derivatives(q, dt, window=9, order=4)
    tau = halfjoint.inverse_dynamics(sk, d["value"], d["velocity"], d["acceleration"])
    qdd = -amp * w * w * np.sin(w * t)
    expected = m * length**2 / 3 * qdd + m * G * length / 2 * np.cos(q[:, 0])
    error = np.abs(tau["muscle_torque"][:, 0] - expected)
    peak = np.max(np.abs(expected))
    # Centred fits (4 samples in from the ends) are within 1e-4 of the peak torque; the
    # off-centre fits at the ends extrapolate and are within 1 %.
    assert np.max(error[4:-4]) < 1e-4 * peak
    assert np.max(error) < 1e-2 * peak


# ---- the report lists the tipping frames ----------------------------------------------


def _reports():
    path = REPO / "addon" / "halfjoint_fatigue" / "core" / "reports.py"
    spec = importlib.util.spec_from_file_location("halfjoint_reports_under_test", path)
    module = importlib.util.module_from_spec(spec)
    import sys

    sys.modules[spec.name] = module  # dataclasses look the module up
    spec.loader.exec_module(module)
    return module


def test_summary_lists_tipping_frames_from_the_simulation():
    reports = _reports()
    sk = stance()
    sim = halfjoint.Simulation(sk, comfort=False, guards=False)  # the pose holds
    outs = []
    for mass in (5.0, 60.0, 10.0):
        sim.set_loads(loads=[("trunk", (0.9, 0, 1.3), (0, 0, -mass * G))], supports=FEET)
        outs.append(sim.step(1 / 24, 1 / 24))
    rec = reports.BakeRecord(
        frames=[1, 2, 3],
        time_s=np.array([o["time"] for o in outs]),
        half_joints=[("b", str(d), s) for d in range(sk.n_dofs) for s in "+-"],
        arrays={
            key: np.array([o[key] for o in outs], dtype=float)
            for key in ("fatigue", "normalized_torque", "tipping", "support_t_unclamped")
        },
    )
    tipping = reports.summary(rec)["tipping_frames"]
    assert [x["frame"] for x in tipping] == [2]
    assert tipping[0]["t_unclamped"] == pytest.approx((0.23 - 60 * 0.9 / 135) / 0.46)


FATIGUE_KEYS = (
    "torque", "st0", "strength", "normalized_torque", "mht", "fatigue_factor",
    "recovery_factor", "mean_normalized_torque", "window", "mdr", "fatigue",
    "overloaded", "exhausted",
)  # fmt: skip


def _held_load_sim(sk, passive_h):
    strength = halfjoint.StrengthModel(sk)
    strength.assign(passive_h, "passive")
    sim = halfjoint.Simulation(sk, strength, comfort=False, guards=False, max_iterations=0)
    # A heavy load far forward: the muscles work hard enough to fatigue within the clip.
    sim.set_loads(loads=[("trunk", (0.0, -0.4, 1.5), (0, 0, -30 * G))], supports=FEET)
    return sim


def test_fatigue_from_torques_is_the_simulations_fatigue_path_bit_for_bit():
    """Fed the simulation's own static torques, the batch path gives Simulation.step's
    numbers exactly; a passive half-joint reports its torque and gets no fatigue."""
    sk = stance()
    rng = np.random.default_rng(7)
    frames, dt = 240, 1 / 120
    q = 0.2 * np.sin(np.linspace(0, 3, frames))[:, None] * rng.uniform(-1, 1, sk.n_dofs)
    passive_h = 2 * 3 + 1  # trunk X, - side: the one the forward load drives
    stepped = _held_load_sim(sk, passive_h)
    outs = []
    for k in range(frames):
        stepped.set_angles(q[k])
        outs.append(stepped.step(dt, dt))
    tau = np.array([o["muscle_torque"] for o in outs])
    batch = halfjoint.fatigue_from_torques(_held_load_sim(sk, passive_h), q, tau, dt)
    for key in FATIGUE_KEYS:
        want = np.array([o[key] for o in outs])
        assert batch[key].shape == want.shape, key
        assert np.array_equal(batch[key], want), key
    assert batch["passive"][passive_h] and batch["passive"].sum() == 1
    assert batch["torque"][:, passive_h].max() > 50.0  # the load is felt there ...
    assert np.all(batch["fatigue"][:, passive_h] == 0.0)  # ... but nothing tires
    assert batch["fatigue"][-1].max() > 0.0


def test_fatigue_from_torques_takes_external_torques_and_leaves_the_simulation():
    sk = stance()
    sim = halfjoint.Simulation(sk, comfort=False, guards=False, max_iterations=0)
    q = np.zeros((10, sk.n_dofs))
    tau = np.zeros((10, sk.n_dofs))
    tau[:, 0] = 40.0  # pelvis X, + direction only
    out = halfjoint.fatigue_from_torques(sim, q, tau, 0.5)
    assert np.all(out["torque"][:, 0] == 40.0) and np.all(out["torque"][:, 1] == 0.0)
    assert out["fatigue"][-1, 0] > out["fatigue"][0, 0] > 0.0
    assert np.all(out["fatigue"][:, 1] == 0.0)
    assert np.all(sim.fatigue == 0.0) and sim.time == 0.0


def test_fatigue_from_torques_errors_name_the_argument():
    sk = stance()
    sim = halfjoint.Simulation(sk, comfort=False, guards=False)
    q = np.zeros((4, sk.n_dofs))
    with pytest.raises(ValueError, match="muscle_torque"):
        halfjoint.fatigue_from_torques(sim, q, np.zeros((4, sk.n_dofs + 1)), 0.01)
    with pytest.raises(ValueError, match="same shape"):
        halfjoint.fatigue_from_torques(sim, q, np.zeros((5, sk.n_dofs)), 0.01)
    with pytest.raises(ValueError, match="dt"):
        halfjoint.fatigue_from_torques(sim, q, q, 0.0)
    bad = q.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="frame 2"):
        halfjoint.fatigue_from_torques(sim, q, bad, 0.01)


def test_static_muscle_torques_over_frames_are_the_simulations_bit_for_bit():
    sk = stance()
    rng = np.random.default_rng(3)
    frames = 50
    q = rng.uniform(-0.3, 0.3, (frames, sk.n_dofs))
    sim = halfjoint.Simulation(
        sk, comfort=False, guards=False, max_iterations=0, support_split="segment_mass"
    )
    supports = [FEET if k % 3 else FEET[:1] for k in range(frames)]  # two, then one foot
    want, t = [], []
    for k in range(frames):
        sim.set_loads(supports=supports[k])
        sim.set_angles(q[k])
        o = sim.step(0.01, 0.01)
        want.append(o["muscle_torque"])
        t.append(o["support_t_unclamped"])
    got = halfjoint.static_muscle_torques(sk, q, supports, split="segment_mass")
    assert np.array_equal(got["muscle_torque"], np.array(want))
    assert np.array_equal(got["support_t_unclamped"], np.array(t), equal_nan=True)
    assert np.isnan(got["support_t"][0]) and not np.isnan(got["support_t"][1])
    with pytest.raises(ValueError, match="supports_per_frame: expected 50 lists, got 49"):
        halfjoint.static_muscle_torques(sk, q, supports[:-1])
    with pytest.raises(ValueError, match=r"supports_per_frame\[2\]"):
        halfjoint.static_muscle_torques(
            sk, q, supports[:2] + [[("nobone", (0, 0, 0))]] + supports[3:]
        )
