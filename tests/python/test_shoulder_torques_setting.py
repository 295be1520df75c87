"""The scene option shoulder_torques (docs/MODEL.md 1.1) as simulation_builder applies it:
an upper arm's torque frame reaches the native skeleton only with "swing", and an unknown
value is refused naming it, before any skeleton is built."""

import os
import sys
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "addon"))

from halfjoint_fatigue import simulation_builder  # noqa: E402

import halfjoint as hj  # noqa: E402


def _rig():
    """A trunk and a hanging left arm whose shoulder turns about X, Y, -Z (the joint
    coordinate system of a hanging arm) and carries the frame of those axes."""
    frame = ((0.0, 0.0, -1.0), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0)))
    bone = dict(limits=[], com_point=None)
    return SimpleNamespace(
        bones=[
            SimpleNamespace(name="trunk", parent=-1, head=(0, 0, 1.0), tail=(0, 0, 1.4),
                            axes=[], mass=30.0, com=0.5, torque_frame=None, **bone),
            SimpleNamespace(name="upper_arm.L", parent=0, head=(0.2, 0, 1.4),
                            tail=(0.2, 0, 1.1), axes=[(1, 0, 0), (0, 1, 0), (0, 0, -1)],
                            mass=2.0, com=0.5, torque_frame=frame, **bone),
        ]
    )  # fmt: skip


def _arm_out_torques(rule):
    sk = simulation_builder.build_skeleton(hj, _rig(), SimpleNamespace(shoulder_torques=rule))
    # Abducted 88 deg, flexion and axial angles turning against each other: 2 deg off the
    # first axis, where the dof axes stop spanning the moment.
    q = np.radians([40.0, 88.0, -40.0])
    sk.set_angles(q)
    tau = sk.muscle_torques()
    return np.asarray(tau), np.asarray(sk.torque_axes())


def test_swing_carries_the_whole_moment_and_dof_axes_do_not():
    tau_swing, axes = _arm_out_torques("swing")
    tau_dofs, _ = _arm_out_torques("dof_axes")
    # First principles: 2 kg, its centre 0.15 m out on a near-horizontal arm.
    moment = 9.81 * 2.0 * 0.15
    assert np.linalg.norm(tau_swing) == pytest.approx(moment, rel=0.01)
    assert abs(tau_swing[1]) > 0.99 * moment  # abduction, the forward axis carried
    assert np.allclose(axes @ axes.T, np.eye(3), atol=1e-12)
    assert np.linalg.norm(tau_dofs) < 0.8 * moment


def test_an_unknown_rule_is_refused_naming_it():
    with pytest.raises(ValueError, match="shoulder_torques: unknown value 'gimbal'"):
        simulation_builder.build_skeleton(hj, _rig(), SimpleNamespace(shoulder_torques="gimbal"))
