"""The two-foot split (MODEL.md 2) takes "vertical" as the gravity direction in armature
space, not the armature's z: the same physical stance built in a Y-up armature (gravity
along -y, as the add-on passes it for a Y-up import) or in an armature tilted any way
gives the foot shares and joint torques of the Z-up one, and t is the hand-computed
moment balance about the feet."""

import math

import numpy as np
import pytest

import halfjoint

G = 9.81


def rotation(axis, degrees):
    """Rodrigues' rotation matrix about a unit axis."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    a = math.radians(degrees)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K


# Z-up armature space -> Y-up armature space (the armature's +y is up): x stays, z -> y,
# y -> -z, a turn of -90 deg about x; gravity (0, 0, -g) becomes (0, -g, 0).
Y_UP = rotation((1, 0, 0), -90.0)
TILTED = rotation((0.3, -0.5, 0.8), 37.0)


def stance(R):
    """The stance of test_dynamics_api.py (75 kg, feet wider than the hips, soles at
    x = +-0.23 in the plane y = 0 of the Z-up figure), every point and dof axis turned by
    R; bones pelvis, trunk, thigh/shank/foot .L/.R."""

    def r(p):
        return tuple(R @ np.asarray(p, dtype=float))

    X, Y, Z = r((1, 0, 0)), r((0, 1, 0)), r((0, 0, 1))
    sk = halfjoint.Skeleton()
    sk.add_bone("pelvis", -1, r((0, 0, 0.9)), r((0, 0, 1.0)), [X, Y, Z], mass=10.0)
    sk.add_bone("trunk", 0, r((0, 0, 1.0)), r((0, 0, 1.6)), [X, Y], mass=36.0, com=0.45)
    for m, side in ((1.0, ".L"), (-1.0, ".R")):
        thigh = sk.add_bone(
            "thigh" + side,
            0,
            r((m * 0.1, 0, 0.9)),
            r((m * 0.15, 0, 0.5)),
            [X, Y],
            mass=10.0,
            com=0.43,
        )
        shank = sk.add_bone(
            "shank" + side,
            thigh,
            r((m * 0.15, 0, 0.5)),
            r((m * 0.2, 0, 0.1)),
            [X, Y],
            mass=3.5,
            com=0.44,
        )
        sk.add_bone(
            "foot" + side, shank, r((m * 0.2, 0, 0.1)), r((m * 0.26, 0, 0.0)), [X, Y], mass=1.0
        )
    sk.set_angles(np.zeros(sk.n_dofs))
    feet = [("foot.L", r((0.23, 0, 0))), ("foot.R", r((-0.23, 0, 0)))]
    # 20 kg held 0.3 m to the left (+x) at 1.3 m, and the gravity, turned with the figure
    loads = [("trunk", r((0.3, 0, 1.3)), r((0, 0, -20 * G)))]
    return sk, feet, loads, r((0, 0, -G))


# By hand (MODEL.md 2): the vertical forces are the 75 kg of segments, centred on the
# midline x = 0 (the figure is symmetric), and the 20 kg at x = 0.3; their resultant meets
# the floor at x = 20 * 0.3 / 95 m, and t is its place on the segment from the left foot
# (x = 0.23) to the right (x = -0.23).
T_BY_HAND = (0.23 - 20 * 0.3 / 95) / 0.46


@pytest.mark.parametrize("R", [np.eye(3), Y_UP, TILTED], ids=["z_up", "y_up", "tilted"])
def test_side_load_split_is_the_moment_balance_about_the_gravity_vertical(R):
    sk, feet, loads, gravity = stance(R)
    split = sk.support_split(feet, loads=loads, gravity=gravity)
    assert not split["degenerate"]
    assert split["t"] == pytest.approx(T_BY_HAND, abs=1e-12)
    assert split["shares"] == pytest.approx([1 - T_BY_HAND, T_BY_HAND], abs=1e-12)
    # the segment-only rule: the symmetric figure's centre of mass splits evenly
    old = sk.support_split(feet, loads=loads, gravity=gravity, split="segment_mass")
    assert old["t"] == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize("R", [Y_UP, TILTED], ids=["y_up", "tilted"])
def test_turned_armature_gives_the_z_up_hip_knee_ankle_torques(R):
    """Every dof axis turns with the figure, so each scalar torque a_d . M is unchanged."""
    sk0, feet0, loads0, g0 = stance(np.eye(3))
    sk, feet, loads, gravity = stance(R)
    want = sk0.muscle_torques(loads=loads0, gravity=g0, supports=feet0)
    got = sk.muscle_torques(loads=loads, gravity=gravity, supports=feet)
    assert np.max(np.abs(want)) > 10.0  # the side load does load the legs
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
