"""Blender channels <-> anatomical ball-joint angles (core/anatomical_rotation.py), bpy-free.

The references are independent of the code under test: rotation matrices built by
Rodrigues' formula about the dof axes (eq. 1 of the module), the quaternion product, and
the definition of Blender's Euler orders (order "XYZ" applies X first).
"""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "addon"))

from halfjoint_fatigue.core import anatomical_rotation as ar  # noqa: E402
from halfjoint_fatigue.core import joint_actions  # noqa: E402
from halfjoint_fatigue.core.body_map import BodyFrame  # noqa: E402

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
MODES = ["QUATERNION", "AXIS_ANGLE", *ORDERS]


def _rodrigues(axis, angle):
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _frame(rng, flipped):
    """A random joint coordinate system: a rotation M, a rest abduction, dof signs."""
    m, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(m) < 0:
        m[:, 0] *= -1.0
    sign = tuple(rng.choice([-1.0, 1.0], 3)) if flipped else (1.0, 1.0, 1.0)
    return ar.DofFrame(m=tuple(map(tuple, m)), theta=rng.uniform(-1.5, 1.5), sign=sign)


def _to_channels(mode, r, rng):
    """A rotation as a Blender channel value of ``mode`` (any of its equivalent values)."""
    q = ar.matrix_to_quaternion(r)
    if mode == "QUATERNION":
        return q * rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 2.0)  # Blender normalizes
    if mode == "AXIS_ANGLE":
        return ar.quaternion_to_axis_angle(q) * np.array([1.0, *([rng.uniform(0.5, 2)] * 3)])
    return ar.matrix_to_euler(r, mode)


def test_euler_matrices_follow_blenders_order():
    e = np.array([0.3, -0.7, 1.1])
    rx, ry, rz = (_rodrigues(np.eye(3)[k], e[k]) for k in range(3))
    assert np.allclose(ar.euler_matrices(e, "XYZ"), rz @ ry @ rx, atol=1e-15)
    assert np.allclose(ar.euler_matrices(e, "ZXY"), ry @ rx @ rz, atol=1e-15)


def test_quaternion_matrix_rotates_as_the_quaternion_product():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        v = rng.normal(size=3)
        w, x, y, z = q

        def mul(a, b):
            return np.array(
                [
                    a[0] * b[0] - a[1:] @ b[1:],
                    *(a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:])),
                ]
            )

        rotated = mul(mul(q, np.array([0.0, *v])), np.array([w, -x, -y, -z]))[1:]
        assert np.allclose(ar.quaternion_matrices(q) @ v, rotated, atol=1e-14)


@pytest.mark.parametrize("flipped", [False, True])
def test_angles_are_the_rotations_about_the_dof_axes(flipped):
    """Eq. (1) against Rodrigues: R = Rot(a1, q1) Rot(a2, q2) Rot(a3, q3) about the dof
    axes as they point, a1 normal to a2, a2 normal to a3, a3 at the rest abduction."""
    rng = np.random.default_rng(6 if flipped else 5)
    for _ in range(200):
        f = _frame(rng, flipped)
        a1, a2, a3 = f.axes_local()
        m = np.asarray(f.m)
        assert abs(a1 @ a2) < 1e-12 and abs(a2 @ a3) < 1e-12
        rest_long = np.cos(f.theta) * m[:, 2] + np.sin(f.theta) * m[:, 0]  # Rot(m2, theta) m3
        assert f.sign[2] * a3 @ rest_long > 1 - 1e-12
        q = rng.uniform(-np.pi, np.pi, 3)
        q[1] = rng.uniform(-1.4, 1.4) - f.sign[1] * f.theta  # away from gimbal lock
        want = _rodrigues(a1, q[0]) @ _rodrigues(a2, q[1]) @ _rodrigues(a3, q[2])
        assert np.allclose(ar.local_from_angles(f, q), want, atol=1e-13)
        assert np.allclose(ar.angles_from_local(f, want, q), q, atol=1e-12)
        # without a previous frame: an equivalent triple, the same rotation
        assert np.allclose(ar.local_from_angles(f, ar.angles_from_local(f, want)), want, atol=1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_read_write_read_round_trip_is_exact(mode):
    """Channels -> angles -> the bone's own channels -> angles: the same angles (1e-9) and
    the same rotation, for random rotations, frames (proper and not) and every mode."""
    rng = np.random.default_rng(abs(hash(mode)) % 2**32)
    for k in range(100):
        m = _frame(rng, k % 2 == 0)
        r = _rodrigues(rng.normal(size=3), rng.uniform(0.0, np.pi))
        ch = _to_channels(mode, r, rng)
        q = ar.angles_from_local(m, ar.channel_matrices(mode, ch))
        r2 = ar.local_from_angles(m, q)
        assert np.allclose(r2, r, atol=1e-12)
        back = {
            "QUATERNION": lambda r2=r2: ar.matrix_to_quaternion(r2),
            "AXIS_ANGLE": lambda r2=r2: ar.quaternion_to_axis_angle(ar.matrix_to_quaternion(r2)),
        }.get(mode, lambda r2=r2, ch=ch: ar.matrix_to_euler(r2, mode, ch))()
        q2 = ar.angles_from_local(m, ar.channel_matrices(mode, back), q)
        assert np.max(np.abs(q2 - q)) < 1e-9, (mode, k, q, q2)
        if mode in ORDERS:  # Euler written back continuous with the value it replaces
            assert np.max(np.abs(back - ch)) < 1e-9


def test_continuity_with_the_previous_frame():
    """A slow turn through 180 deg and through gimbal lock: the angles never jump."""
    m = ar.DofFrame(m=tuple(map(tuple, np.eye(3))), theta=0.3)
    t = np.linspace(0.0, 1.0, 400)
    q_true = np.stack([4.0 * t, np.pi / 2 * np.sin(np.pi * t) - 0.3, -3.0 * t], axis=1)
    rot = ar.local_from_angles(m, q_true)
    q = ar.angles_sequence(m, rot, q_true[0])
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.1
    assert np.allclose(ar.local_from_angles(m, q), rot, atol=1e-9)


def _body(forward=(0.0, -1.0, 0.0)):
    up = np.array([0.0, 0.0, 1.0])
    fwd = np.asarray(forward, dtype=float)
    return BodyFrame(up=up, forward=fwd, left=np.cross(up, fwd))


@pytest.mark.parametrize("forward", [(0, -1, 0), (1, 0, 0), (0, 1, 0)])
def test_ball_joint_dofs_do_not_depend_on_roll_or_facing(forward):
    """The same thigh with random bone rolls: the same three anatomical axes (up to the sign
    that follows the nearest channel) and the same action on each physical direction."""
    body = _body(forward)
    rng = np.random.default_rng(11)
    down = -body.up
    seen = None
    for _ in range(20):
        y = down
        x = np.cross(y, rng.normal(size=3))
        x /= np.linalg.norm(x)
        z = np.cross(x, y)
        dofs = joint_actions.ball_joint_dofs("thigh", body, "L", down, [x, y, z])
        by_action = {}
        for axis, (plus, minus) in zip(dofs["axes"], dofs["actions"], strict=True):
            by_action[plus] = np.asarray(axis)
            by_action[minus] = -np.asarray(axis)
        # Flexion raises the knee forward: a positive turn about the flexion axis takes the
        # thigh's direction (down) towards the front.
        flex = by_action["hip_flexion"]
        assert np.cross(flex, down) @ body.forward > 0.99
        abd = by_action["hip_abduction"]  # the left knee moves out to the left
        assert np.cross(abd, down) @ body.left > 0.99
        if seen is not None:
            for a, v in by_action.items():
                assert np.allclose(v, seen[a], atol=1e-12), a
        seen = by_action


def _muscle_actions(body, rest_dir, bone_axes, r_arm, moment):
    """{action: torque} of an upper arm's anatomical dofs holding ``moment`` (the muscle
    moment, armature space) in the pose turned by ``r_arm`` (armature space) from rest."""
    dofs = joint_actions.ball_joint_dofs("upper_arm", body, "L", rest_dir, bone_axes)
    b = np.column_stack(bone_axes)
    q = ar.angles_from_local(dofs["frame"], b.T @ r_arm @ b)
    assert np.allclose(b @ ar.local_from_angles(dofs["frame"], q) @ b.T, r_arm, atol=1e-12)
    turn, out = np.eye(3), {}
    for axis, qk, (plus, minus) in zip(dofs["axes"], q, dofs["actions"], strict=True):
        tau = float((turn @ np.asarray(axis)) @ moment)
        out[plus if tau > 0 else minus] = out.get(plus if tau > 0 else minus, 0.0) + abs(tau)
        turn = turn @ _rodrigues(axis, qk)
    return out


def _rolled(rng, long_axis):
    y = _unit(long_axis)
    x = _unit(np.cross(y, rng.normal(size=3)))
    return [x, y, np.cross(x, y)]


def _unit(v):
    return np.asarray(v, dtype=float) / np.linalg.norm(v)


def test_arm_held_forward_loads_the_shoulder_flexors_from_a_t_pose_and_from_arms_down():
    """The arm straight out in front holding its weight: the muscle moment is about the
    body's right (-left) axis, i.e. flexion, whether the rig's rest is a T-pose or arms
    down, whatever the bone roll; and the arm out sideways loads the abductors."""
    body = _body()
    left, fwd, up = body.left, body.forward, body.up
    rng = np.random.default_rng(21)
    forward_from = {"T": _rodrigues(up, -np.pi / 2), "down": _rodrigues(left, -np.pi / 2)}
    sideways_from = {"T": np.eye(3), "down": _rodrigues(fwd, np.pi / 2)}
    rest = {"T": left, "down": -up}
    weight_moment_forward = np.cross(fwd, -up)  # arm along F, its weight down
    weight_moment_side = np.cross(left, -up)
    for arms in ("T", "down"):
        for _ in range(5):
            axes = _rolled(rng, rest[arms])
            # a twist about the long axis at the end changes no muscle group's load
            twist = _rodrigues(rest[arms], rng.uniform(-1, 1))
            got = _muscle_actions(
                body, rest[arms], axes, forward_from[arms] @ twist, -weight_moment_forward
            )
            assert got.get("shoulder_flexion", 0.0) == pytest.approx(1.0, abs=1e-9), (arms, got)
            assert sum(got.values()) == pytest.approx(1.0, abs=1e-9), (arms, got)
            got = _muscle_actions(
                body, rest[arms], axes, sideways_from[arms] @ twist, -weight_moment_side
            )
            assert got.get("shoulder_abduction", 0.0) == pytest.approx(1.0, abs=1e-9), (arms, got)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_sequence_is_frame_by_frame_compatible_euler(order):
    """The vectorised sequence equals matrix_to_euler frame by frame with the previous
    value as reference, through a turn of several revolutions and through gimbal lock."""
    t = np.linspace(0.0, 1.0, 300)
    e = np.stack([5.0 * t, np.pi / 2 * np.sin(3 * np.pi * t), -7.0 * t], axis=1)
    r = ar.euler_matrices(e, order)
    got = ar.euler_sequence(r, order, e[0])
    prev, want = e[0], []
    for f in range(len(r)):
        prev = ar.matrix_to_euler(r[f], order, prev)
        want.append(prev)
    assert np.allclose(got, want, atol=1e-12)
    assert np.allclose(ar.euler_matrices(got, order), r, atol=1e-12)
    assert np.max(np.abs(np.diff(got, axis=0))) < 0.3


@pytest.mark.parametrize("order", ORDERS)
def test_euler_sequence_equals_frame_by_frame_on_rough_motion(order):
    """Jerky motion (steps up to 1.5 rad a frame), frames exactly at gimbal lock and runs
    of them, with and without a reference: the same angles as matrix_to_euler frame by
    frame with the previous frame's angles as reference."""
    rng = np.random.default_rng(11)
    i, j, k = (ar.AXIS[c] for c in reversed(order))
    e = np.cumsum(rng.uniform(-1.5, 1.5, size=(240, 3)), axis=0)
    e[[17, 18, 19, 90, 200], j] = np.pi / 2  # middle angle at the lock
    e[[120, 121], j] = -np.pi / 2
    r = ar.euler_matrices(e, order)
    for ref in (None, e[0] + 2.0 * np.pi):
        got = ar.euler_sequence(r, order, ref)
        prev, want = ref, []
        for f in range(len(r)):
            prev = ar.matrix_to_euler(r[f], order, prev)
            want.append(prev)
        assert np.allclose(got, want, rtol=0.0, atol=1e-12), order
