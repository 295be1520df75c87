"""Reliability on the binding side: no input crashes the process, every native Error is a
ValueError naming the parameter, and saved states are refused when they belong to another
simulation or are damaged (docs/RELIABILITY.md)."""

import struct

import numpy as np
import pytest

import halfjoint as hj  # conftest.py finds build/python or says how to build it

DEG = np.pi / 180
HAND = (0.0, 0.0, -0.59)


def arm(forearm_mass=1.18):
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
        mass=forearm_mass,
        com=0.4574,
    )
    sk.add_bone("hand", 1, (0, 0, -0.5506), (0, 0, -0.6368), [], mass=0.45, com=0.79)
    return sk


def tired_sim(skeleton=None, **options):
    sim = hj.Simulation(skeleton or arm(), None, **options)
    sim.set_angles(np.radians([60.0, 60.0]))
    sim.set_loads(loads=[("hand", HAND, (0, 0, -40.0))])
    for _ in range(20):
        sim.step(1 / 24, 1.0)
    return sim


# ---- 0 dofs (was SIGSEGV in Simulation::ik_iteration) ----------------------------------


def test_zero_dof_skeleton_steps_as_an_empty_frame():
    sk = hj.Skeleton()
    sk.add_bone("a", -1, (0, 0, 0), (1, 0, 0), [], mass=1.0)  # the reproduction
    sim = hj.Simulation(sk)
    assert sim.n_dofs == 0 and sim.n_half_joints == 0
    for i in range(1, 25):
        out = sim.step(1 / 24, 1 / 24)
        assert out["time"] == pytest.approx(i / 24)
    for key in (
        "angles",
        "muscle_torque",
        "torque",
        "strength",
        "fatigue",
        "mdr",
        "overloaded",
        "exhausted",
        "task_errors",
        "active_guards",
    ):
        assert out[key].shape == (0,), key
    assert out["converged"] and out["iterations"] == 0
    assert sim.evaluate()["fatigue"].shape == (0,)
    state = sim.save_state()
    sim.step(1.0, 1.0)
    sim.restore_state(state)
    assert sim.time == pytest.approx(1.0)
    assert sim.save_state() == state


def test_zero_dof_skeleton_with_loads_supports_and_options():
    sk = hj.Skeleton()
    sk.add_bone("body", -1, (0, 0, 1), (0, 0, 0), [], mass=70.0)
    for model in ("paper", "three_compartment"):
        sim = hj.Simulation(sk, None, model=model, guards=True, comfort=True)
        sim.set_loads(loads=[("body", (0, 0, 1), (0, 0, -100))], supports=[("body", (0, 0, 0))])
        assert sim.step(1 / 24, 1 / 24)["torque"].shape == (0,)
    with pytest.raises(ValueError, match="0 dofs"):
        sim.add_position_task("body", (0, 0, 1), 0, target=(0, 0, 1))


def test_skeleton_without_bones_steps():
    sim = hj.Simulation(hj.Skeleton())
    assert sim.step(0.5, 0.5)["angles"].shape == (0,)
    assert sim.time == pytest.approx(0.5)


def test_zero_dof_overlay_batch_is_empty():
    empty3 = np.zeros((0, 3))
    out = hj.fatigue_arc_batch(empty3, empty3, empty3, np.zeros(0), np.zeros(0))
    assert out["positions"].shape == (0, 3) and out["colors"].shape == (0, 4)


# ---- size and range caps (were std::bad_alloc or NaN) ------------------------------------


def test_huge_fatigue_bank_names_n_and_the_limit():
    with pytest.raises(ValueError, match=r"n \(half-joints\) = 1000000000 exceeds the limit"):
        hj.FatigueBank(10**9)


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("w_rest", 1e12, "w_rest"),
        ("w_load", 1e12, "w_load"),
        ("bin_width", 1e-12, "bin_width"),
    ],
)
def test_windows_and_bins_name_the_parameter(key, value, words):
    with pytest.raises(ValueError, match=words):
        hj.FatigueBank(4, **{key: value})
    with pytest.raises(ValueError, match=words):
        hj.Simulation(arm(), None, **{key: value})


def test_huge_mass_is_refused_naming_the_bone():
    sk = hj.Skeleton()
    with pytest.raises(ValueError, match=r"bone 'heavy': mass .*1e\+308"):
        sk.add_bone("heavy", -1, (0, 0, 0), (0, 0, 1), [(1, 0, 0)], mass=1e308)
    sk.add_bone("ok", -1, (0, 0, 0), (0, 0, 1), [(1, 0, 0)], mass=1.0)
    with pytest.raises(ValueError, match="bone 'ok'"):
        sk.set_mass("ok", 1e300)


def test_huge_lengths_gravity_and_forces_are_refused():
    sk = hj.Skeleton()
    with pytest.raises(ValueError, match=r"tail\[2\]"):
        sk.add_bone("far", -1, (0, 0, 0), (0, 0, 1e300), [(1, 0, 0)], mass=1.0)
    sim = hj.Simulation(arm())
    with pytest.raises(ValueError, match="gravity"):
        sim.set_loads(gravity=(0, 0, -1e308))
    with pytest.raises(ValueError, match="force"):
        sim.set_loads(loads=[("hand", HAND, (0, 0, -1e300))])
    with pytest.raises(ValueError, match="dt_sim"):
        sim.step(1 / 24, 1e9)
    # Nothing was changed by the refusals: a normal frame is finite.
    out = sim.step(1 / 24, 1 / 24)
    assert np.isfinite(out["torque"]).all()


# ---- saved states: fingerprint, checksum, range checks -----------------------------------


def test_state_round_trip_is_bit_identical():
    a = tired_sim()
    state = a.save_state()
    b = hj.Simulation(arm())
    b.restore_state(state)
    assert b.save_state() == state
    # Loads and tasks are per-frame inputs, not state: the caller sets them again.
    b.set_loads(loads=[("hand", HAND, (0, 0, -40.0))])
    for _ in range(10):
        ra, rb = a.step(1 / 24, 1.0), b.step(1 / 24, 1.0)
        assert ra["fatigue"].tobytes() == rb["fatigue"].tobytes()
        assert ra["angles"].tobytes() == rb["angles"].tobytes()


def test_flipped_byte_and_fatigue_seven_are_refused():
    sim = tired_sim()
    state = sim.save_state()
    before = sim.fatigue.copy()
    for at in (8, 60, len(state) // 2, len(state) - 1):
        bad = bytearray(state)
        bad[at] ^= 0x04
        with pytest.raises(ValueError, match="corrupted"):
            sim.restore_state(bytes(bad))
    # The case: fatigue[0] overwritten with 7.0 (offset: magic 8, fingerprint 32,
    # angle count 8 + 2 angles, time 8, frame 8, fatigue count 8).
    bad = bytearray(state)
    bad[88:96] = struct.pack("<d", 7.0)
    with pytest.raises(ValueError, match="corrupted"):
        sim.restore_state(bytes(bad))
    with pytest.raises(ValueError, match="truncated"):
        sim.restore_state(state[:-5])
    assert np.array_equal(sim.fatigue, before)
    assert sim.save_state() == state


def test_state_of_another_skeleton_with_the_same_dof_count_is_refused():
    state = tired_sim().save_state()
    other = hj.Simulation(arm(forearm_mass=2.0))
    assert other.n_dofs == 2
    with pytest.raises(ValueError, match="different skeleton"):
        other.restore_state(state)


def test_paper_state_into_three_compartment_simulation_is_refused():
    state = tired_sim().save_state()
    tc = hj.Simulation(arm(), None, model="three_compartment")
    with pytest.raises(ValueError, match="different fatigue model"):
        tc.restore_state(state)
    opts = hj.Simulation(arm(), None, f_guard=0.3)
    with pytest.raises(ValueError, match="different options"):
        opts.restore_state(state)


def test_state_saved_before_a_half_joint_model_change_is_refused():
    sim = tired_sim()
    state = sim.save_state()
    sim.set_half_joint_fatigue(0, region="elbow")
    with pytest.raises(ValueError, match="different fatigue model"):
        sim.restore_state(state)
