"""halfjoint.options(): the one listing of the Simulation options (names, defaults, ranges,
choices, docs) that the add-on builds its settings from, checked against MODEL.md §6 and
against what Simulation itself accepts; and the dof origins and axes Simulation.step
returns (MODEL.md §1), checked against an independent forward-kinematics pass."""

import math

import numpy as np
import pytest

import halfjoint as hj  # conftest.py finds build/python or says how to build it

DEG = math.pi / 180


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
        [flex, (0.0, 0.0, 1.0)],
        limits=[(0.0, 150 * DEG), (-90 * DEG, 90 * DEG)],
        mass=1.18,
        com=0.4574,
    )
    sk.add_bone("hand", 1, (0, 0, -0.5506), (0, 0, -0.6368), [], mass=0.45, com=0.79)
    return sk


def test_defaults_are_the_spec_table():
    # MODEL.md §6: W_rest / W_load 120 s / 10 s, f_guard 0.6, beta 0.05, k 4, v_max 180 deg/s;
    # §4.3, §4.7 and §5.2 name the default modes.
    o = hj.options()
    assert o["w_rest"]["default"] == 120.0 and o["w_load"]["default"] == 10.0
    assert o["f_guard"]["default"] == 0.6 and o["beta"]["default"] == 0.05
    assert o["comfort_k"]["default"] == 4.0
    assert o["v_max"]["default"] == pytest.approx(math.pi, abs=1e-15)
    assert o["factors"]["default"] == "continuous"
    assert o["integrator"]["default"] == "exact"
    assert o["guard_activation"]["default"] == "inequality"
    assert o["support_split"]["default"] == "resultant"  # §2: t from every vertical force
    assert o["curve"]["default"] == "manenica" and o["model"]["default"] == "paper"
    assert o["guards"]["default"] is True and o["comfort"]["default"] is True
    assert o["bin_width"]["default"] == 0.05  # §4.5: bins of at most 0.05 s


def test_every_option_is_described_and_choices_are_the_accepted_names():
    o = hj.options()
    for name, spec in o.items():
        assert spec["doc"], name
        assert spec["kind"] in ("number", "integer", "flag", "choice"), name
        if spec["kind"] == "choice":
            names = [n for n, _ in spec["choices"]]
            assert spec["default"] in names, name
        if spec["kind"] in ("number", "integer"):
            assert spec["range"] is not None, name
    # The choices are what parsing accepts: each one builds a simulation ...
    for name in (
        "factors",
        "integrator",
        "model",
        "curve",
        "region",
        "guard_activation",
        "support_split",
    ):
        for choice, _ in o[name]["choices"]:
            hj.Simulation(arm(), None, **{name: choice})
    # ... and the error for another name lists exactly them.
    with pytest.raises(ValueError) as err:
        hj.Simulation(arm(), None, factors="linear")
    for choice, _ in o["factors"]["choices"]:
        assert f"'{choice}'" in str(err.value)
    assert "factors" in str(err.value)


def test_ranges_are_what_validation_enforces():
    o = hj.options()
    # f_guard in [0, 1): 0 is accepted, 1 is not, with a message naming the option.
    r = o["f_guard"]["range"]
    assert (r["lower"], r["upper"], r["lower_closed"], r["upper_closed"]) == (0.0, 1.0, True, False)
    hj.Simulation(arm(), None, f_guard=0.0)
    with pytest.raises(ValueError, match="f_guard must be in \\[0, 1\\)"):
        hj.Simulation(arm(), None, f_guard=1.0)
    # comfort_gain in (0, 1]
    hj.Simulation(arm(), None, comfort_gain=1.0)
    with pytest.raises(ValueError, match="comfort_gain"):
        hj.Simulation(arm(), None, comfort_gain=0.0)
    # Every positive-only number rejects 0 and takes a small positive value.
    for name, spec in o.items():
        r = spec["range"]
        if spec["kind"] == "number" and r["lower"] == 0.0 and not r["lower_closed"]:
            with pytest.raises(ValueError, match=name):
                hj.Simulation(arm(), None, **{name: 0.0})
            hj.Simulation(arm(), None, **{name: min(1e-3, r["upper"])})


def test_unknown_option_lists_the_known_ones():
    with pytest.raises(ValueError, match="unknown option 'speed'") as err:
        hj.Simulation(arm(), None, speed=1.0)
    for name in hj.options():
        assert name in str(err.value)


def test_half_joint_fatigue_keys_are_the_per_half_joint_options():
    sim = hj.Simulation(arm(), None)
    per_half_joint = {n for n, s in hj.options().items() if s["per_half_joint"]}
    assert set(sim.half_joint_fatigue(0)) == per_half_joint
    sim.set_half_joint_fatigue(2, region="elbow")
    d = sim.half_joint_fatigue(2)
    assert d["curve"] == "frey_law" and d["region"] == "elbow"
    with pytest.raises(ValueError, match="unknown option 'f_guard'"):
        sim.set_half_joint_fatigue(2, f_guard=0.5)


def test_step_returns_the_dof_frames_and_bones_of_the_solved_pose():
    sim = hj.Simulation(arm(), None)
    sim.set_angles(np.radians([40.0, 70.0, 20.0]))
    sim.set_loads(loads=[("hand", (0, 0, -0.59), (0, 0, -30.0))])
    sim.add_position_task("hand", (0, 0, -0.59), 0, target=(0, 0.2, -0.3))
    out = sim.step(1 / 24, 1.0)
    # An independent pass: a fresh Skeleton at the returned angles.
    sk = arm()
    sk.set_angles(out["angles"])
    np.testing.assert_allclose(out["dof_origins"], sk.dof_origins(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(out["dof_axes"], sk.dof_axes(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(out["bone_heads"], sk.heads(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(out["bone_tails"], sk.tails(), rtol=0, atol=1e-14)
    # Bones keep their lengths at the solved pose (rigid segments).
    lengths = np.linalg.norm(out["bone_tails"] - out["bone_heads"], axis=1)
    np.testing.assert_allclose(lengths, (0.2817, 0.2689, 0.0862), atol=1e-12)
    # First principles: the shoulder dof sits at the root's head and keeps its axis (the
    # root has no parent); the forearm's two dofs share the elbow; axes are unit vectors.
    np.testing.assert_allclose(out["dof_origins"][0], (0, 0, 0), atol=1e-15)
    np.testing.assert_allclose(out["dof_axes"][0], (-1, 0, 0), atol=1e-15)
    np.testing.assert_allclose(out["dof_origins"][1], out["dof_origins"][2], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(out["dof_axes"], axis=1), 1.0, atol=1e-14)
    q = out["angles"][0]  # the elbow: the upper arm's tail rotated about -X by q
    np.testing.assert_allclose(
        out["dof_origins"][1], (0, -0.2817 * math.sin(q), -0.2817 * math.cos(q)), atol=1e-14
    )
