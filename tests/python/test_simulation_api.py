"""halfjoint.Simulation: the Python API of the per-frame loop (MODEL.md 5) and its errors."""

import math

import numpy as np
import pytest

import halfjoint as hj  # conftest.py finds build/python or says how to build it

DEG = math.pi / 180
HAND = (0.0, 0.0, -0.59)
KEYS_2N = (
    "torque",
    "st0",
    "strength",
    "normalized_torque",
    "mht",
    "fatigue_factor",
    "recovery_factor",
    "mean_normalized_torque",
    "mdr",
    "fatigue",
)


def arm():
    sk = hj.Skeleton()
    flex = (-1.0, 0.0, 0.0)
    sk.add_bone(
        "upper_arm",
        -1,
        (0, 0, 0),
        (0, 0, -0.2817),
        [flex],
        limits=[(-60 * DEG, 180 * DEG)],
        mass=1.98,
        com=0.5772,
    )
    sk.add_bone(
        "forearm",
        0,
        (0, 0, -0.2817),
        (0, 0, -0.5506),
        [flex],
        limits=[(0.0, 150 * DEG)],
        mass=1.18,
        com=0.4574,
    )
    sk.add_bone("hand", 1, (0, 0, -0.5506), (0, 0, -0.6368), [], mass=0.45, com=0.79)
    return sk


def make_sim(**options):
    sim = hj.Simulation(arm(), None, **options)
    sim.set_angles(np.radians([60.0, 60.0]))
    sim.set_loads(loads=[("hand", HAND, (0, 0, -30.0))])
    tid = sim.add_position_task("hand", HAND, 0, target=(0, 0, -0.25), axes=(False, False, True))
    return sim, tid


def test_step_returns_every_output():
    sim, tid = make_sim()
    out = sim.step(1 / 24, 1.0)
    for k in KEYS_2N:
        assert out[k].shape == (4,), k
    assert out["angles"].shape == (2,) and out["muscle_torque"].shape == (2,)
    assert out["overloaded"].dtype == bool and out["exhausted"].shape == (4,)
    assert out["task_errors"].shape == (1,)
    assert isinstance(out["iterations"], int) and 1 <= out["iterations"] <= 10
    assert out["time"] == pytest.approx(1.0)
    assert sim.time == pytest.approx(1.0)
    assert np.array_equal(sim.angles, out["angles"])
    assert out["active_guards"].ndim == 1


def test_reach_converges_and_speed_is_limited():
    sim, tid = make_sim(v_max=math.pi)
    q = sim.angles
    for _ in range(60):
        out = sim.step(1 / 24, 1e-3)
        assert np.abs(out["angles"] - q).max() <= math.pi / 24 + 1e-12
        q = out["angles"]
    assert out["task_errors"][tid] < 1e-3


def test_goals_and_targets():
    sim, tid = make_sim()
    for _ in range(40):
        sim.step(1 / 24, 1e-3)
    for _ in range(60):
        out = sim.step(1 / 24, 1e-3, goals={tid: (0, 0, -0.35)})
    assert out["task_errors"][tid] < 1e-3
    sim.set_task_enabled(tid, False)
    assert sim.step(1 / 24, 1e-3)["task_errors"][tid] == 0.0


def test_orientation_and_com_tasks():
    ball = hj.Skeleton()
    ball.add_bone("b", -1, (0, 0, 0), (0, 0, 1), [(1, 0, 0), (0, 1, 0), (0, 0, 1)], mass=1.0)
    sim = hj.Simulation(ball, None)
    sim.set_angles([0.3, -0.2, 0.1])
    oid = sim.add_orientation_task("b", 0)  # hold the current orientation
    assert sim.step(1 / 24, 1e-3)["task_errors"][oid] < 1e-9
    sim.set_target(oid, np.eye(3))  # back to rest
    for _ in range(40):
        out = sim.step(1 / 24, 1e-3)
    assert out["task_errors"][oid] < 1e-3
    assert np.abs(out["angles"]).max() < 1e-3
    sim2 = hj.Simulation(arm(), None)
    sim2.set_loads(supports=[("upper_arm", (0, 0, 0))])
    cid = sim2.add_com_task(0, target=(0.0, -0.1))
    for _ in range(60):
        out = sim2.step(1 / 24, 1e-3)
    assert out["task_errors"][cid] < 1e-3


def test_save_restore_reproduces_bit_for_bit():
    sim, tid = make_sim()
    sim.set_fatigue([0.7, 0.0, 0.2, 0.0])
    for _ in range(10):
        sim.step(1 / 24, 1.0)
    state = sim.save_state()
    ref = [sim.step(1 / 24, 1.0) for _ in range(20)]
    sim.restore_state(state)
    for r in ref:
        out = sim.step(1 / 24, 1.0)
        assert out["angles"].tobytes() == r["angles"].tobytes()
        assert out["fatigue"].tobytes() == r["fatigue"].tobytes()
    with pytest.raises(ValueError):
        sim.restore_state(b"nonsense")


def test_evaluate_changes_nothing():
    sim, tid = make_sim()
    sim.set_fatigue([0.5, 0.0, 0.1, 0.0])
    sim.step(1 / 24, 1.0)
    state = sim.save_state()
    out = sim.evaluate()
    assert sim.save_state() == state
    assert out["fatigue"].tolist() == pytest.approx([0.5, 0.0, 0.1, 0.0], abs=0.02)
    assert out["iterations"] == 0


def test_guards_relieve_the_tired_half_joint():
    sim, tid = make_sim(comfort=False)
    for _ in range(60):
        sim.step(1 / 24, 1e-3)
    tau0 = sim.evaluate()["torque"][0]
    sim.set_fatigue([0.9, 0.0, 0.0, 0.0])
    for _ in range(24):
        out = sim.step(1 / 24, 1e-3)
        assert out["task_errors"][tid] < 2e-3
    assert out["torque"][0] < 0.9 * tau0
    assert 0 in out["active_guards"].tolist() or out["torque"][0] < 0.9 * tau0


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda s: s.add_position_task("nope", HAND, 0), "unknown bone"),
        (lambda s: s.add_position_task("hand", HAND, 1, target=(0, float("nan"), 0)), "finite"),
        (
            lambda s: s.add_position_task("hand", HAND, 1, axes=(False, False, False)),
            "no rows|no axes",
        ),
        (lambda s: s.add_position_task("hand", HAND, 2), "more than"),
        (lambda s: s.step(0.0, 1.0), "dt_anim"),
        (lambda s: s.step(1.0, -1.0), "dt_sim"),
        (lambda s: s.set_angles([0.0]), "angles"),
        (lambda s: s.set_fatigue([0.0, 0.0]), "fatigue"),
        (lambda s: s.set_target(99, (0, 0, 0)), "task id"),
        (lambda s: s.set_loads(loads=[("nope", (0, 0, 0), (0, 0, -1))]), "unknown bone"),
        (lambda s: s.set_loads(supports=[(0, (0, 0, 0))] * 3), "two supports"),
        (lambda s: s.add_orientation_task("hand", 1, target=np.ones((3, 3))), "rotation"),
    ],
)
def test_bad_input_raises_value_error(call, match):
    sim, tid = make_sim()
    with pytest.raises(ValueError, match=match):
        call(sim)


def test_bad_options():
    with pytest.raises(ValueError, match="f_guard"):
        hj.Simulation(arm(), None, f_guard=1.5)
    with pytest.raises(ValueError, match="unknown option"):
        hj.Simulation(arm(), None, bogus=1)
    with pytest.raises(ValueError, match="integrator"):
        hj.Simulation(arm(), None, integrator="rk4")


def test_strength_model_is_used():
    sk = arm()
    st = hj.StrengthModel(sk)
    for h, action in enumerate(
        ("shoulder_flexion", "shoulder_extension", "elbow_flexion", "elbow_extension")
    ):
        st.assign(h, action)
    sim = hj.Simulation(sk, st)
    sim.set_angles(np.radians([90.0, 0.0]))
    out = sim.evaluate()
    assert out["st0"][0] == pytest.approx(84.0, rel=0.02)  # Chaffin, arm horizontal, straight


def test_per_half_joint_fatigue_parameters():
    base, _ = make_sim()
    alt, _ = make_sim()
    # Elbow half-joints (dof 1): the 3CC-r elbow flexor fit of Rakshit et al. 2021.
    for h in (2, 3):
        alt.set_half_joint_fatigue(
            h, model="three_compartment", three_compartment=dict(F=0.01302, R=0.00188, r=8.99)
        )
    assert alt.half_joint_fatigue(2)["model"] == "three_compartment"
    assert alt.half_joint_fatigue(3)["three_compartment"]["F"] == 0.01302
    assert alt.half_joint_fatigue(0)["model"] == "paper"
    alt.set_half_joint_fatigue(0, region="shoulder")  # standard tables by region
    p0 = alt.half_joint_fatigue(0)
    assert p0["curve"] == "frey_law" and p0["region"] == "shoulder"
    assert p0["three_compartment"]["F"] == 0.01820
    for _ in range(60):
        fb = base.step(1 / 24, 1.0)["fatigue"]
        fa = alt.step(1 / 24, 1.0)["fatigue"]
    assert abs(fa[2] - fb[2]) + abs(fa[3] - fb[3]) > 1e-3
    saved = alt.save_state()
    first = [alt.step(1 / 24, 1.0)["fatigue"].copy() for _ in range(5)]
    alt.restore_state(saved)
    for f in first:
        assert np.array_equal(alt.step(1 / 24, 1.0)["fatigue"], f)
    with pytest.raises(Exception, match="half-joint"):
        alt.set_half_joint_fatigue(4, model="paper")
    with pytest.raises(Exception, match="unknown option"):
        alt.set_half_joint_fatigue(0, colour="red")
    with pytest.raises(Exception, match="region"):
        alt.set_half_joint_fatigue(0, region="tail")
    with pytest.raises(Exception, match="half_joint_fatigue"):
        alt.set_half_joint_fatigue(2, three_compartment=dict(F=-1.0))


def test_position_task_chain_length_moves_only_the_chain():
    # Blender's IK chain_count: a chain of 1 on the forearm may move only the elbow.
    sk = hj.Skeleton()
    sk.add_bone("upper", -1, (0, 0, 0), (0.3, 0, 0), [(0, -1, 0)])
    sk.add_bone("fore", 0, (0.3, 0, 0), (0.6, 0, 0), [(0, -1, 0)])
    sim = hj.Simulation(sk, comfort=False)
    sim.add_position_task(
        "fore", (0.6, 0, 0), 0, target=(0.5, 0, 0.2), axes=(False, False, True), chain_length=1
    )
    for _ in range(48):
        out = sim.step(1 / 24, 1 / 24)
    assert out["angles"][0] == 0.0
    assert abs(out["angles"][1]) > 0.1
    with pytest.raises(ValueError, match="chain_length"):
        sim.add_position_task("fore", (0.6, 0, 0), 1, axes=(True, False, False), chain_length=-1)
