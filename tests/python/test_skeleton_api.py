"""The Skeleton part of the conformance interface (MODEL.md section 8): add_bone, set_angles,
muscle_torques with loads, gravity and supports; numbers from closed forms (MODEL.md 2);
every bad input raises ValueError naming the bone or the argument."""

import math

import numpy as np
import pytest

import halfjoint

G = 9.81
NAN = float("nan")
INF = float("inf")


def vertical_arm(l1=0.30, l2=0.27, m1=2.0, m2=1.5, c1=0.55, c2=0.45):
    """Two links along +X at rest in the vertical XZ plane, hinged about -Y so that
    positive angles raise them (Z up)."""
    sk = halfjoint.Skeleton()
    sk.add_bone("upper_arm", -1, (0, 0, 0), (l1, 0, 0), [(0, -1, 0)], mass=m1, com=c1)
    sk.add_bone("forearm", 0, (l1, 0, 0), (l1 + l2, 0, 0), [(0, -1, 0)], mass=m2, com=c2)
    return sk


# ---- the section 8 interface ---------------------------------------------------------


def test_add_bone_returns_indices_and_counts_dofs():
    sk = halfjoint.Skeleton()
    assert sk.add_bone("root", -1, (0, 0, 0), (0, 0, 1), [(1, 0, 0), (0, 1, 0), (0, 0, 1)]) == 0
    assert sk.add_bone("child", 0, (0, 0, 1), (0, 0, 2), [(1, 0, 0)], mass=2.0) == 1
    assert sk.add_bone("fixed", 1, (0, 0, 2), (0, 0, 3), []) == 2
    assert sk.n_bones == 3
    assert sk.n_dofs == 4
    assert sk.n_half_joints == 8
    assert sk.total_mass == pytest.approx(2.0)
    assert list(sk.bone_names) == ["root", "child", "fixed"]
    assert list(sk.parents) == [-1, 0, 1]
    assert list(sk.dof_bones) == [0, 0, 0, 1]
    assert list(sk.dof_axis_index) == [0, 1, 2, 0]


def test_add_bone_keyword_arguments_as_documented():
    sk = halfjoint.Skeleton()
    b = sk.add_bone(
        name="upper",
        parent=-1,
        head=(0, 0, 0),
        tail=(0.3, 0, 0),
        axes=[(0, 0, 1), (0, 1, 0)],
        limits=[(-1.0, 2.0), (-0.5, 0.5)],
        mass=2.5,
        com=0.4,
    )
    assert b == 0
    np.testing.assert_array_equal(sk.limits, [[-1.0, 2.0], [-0.5, 0.5]])
    np.testing.assert_array_equal(sk.masses, [2.5])
    sk.set_angles(np.zeros(2))
    np.testing.assert_allclose(sk.centers_of_mass()[0], [0.12, 0, 0], atol=1e-15)


def test_defaults_are_unlimited_massless_and_mid_bone():
    sk = halfjoint.Skeleton()
    sk.add_bone("b", -1, (0, 0, 0), (0, 0, 2), [(1, 0, 0)])
    assert sk.total_mass == 0.0
    assert sk.limits[0, 0] == -math.inf and sk.limits[0, 1] == math.inf
    sk.set_angles([0.0])
    np.testing.assert_allclose(sk.centers_of_mass()[0], [0, 0, 1])


def test_axes_are_normalized():
    sk = halfjoint.Skeleton()
    sk.add_bone("b", -1, (0, 0, 0), (1, 0, 0), [(0, 0, 5.0)])
    sk.set_angles([math.pi / 2])
    np.testing.assert_allclose(sk.tails()[0], [0, 1, 0], atol=1e-15)


def test_rotation_is_outermost_axis_first_about_the_head():
    # Axes (Z, X): R = Rz(q1) Rx(q2). The bone's +Y rest direction goes to Rz(q1) Rx(q2) Y.
    q1, q2 = 0.4, 0.9
    sk = halfjoint.Skeleton()
    sk.add_bone("ball", -1, (1, 2, 3), (1, 3, 3), [(0, 0, 1), (1, 0, 0)])
    sk.set_angles([q1, q2])
    rx_y = np.array([0.0, math.cos(q2), math.sin(q2)])
    rz = np.array([[math.cos(q1), -math.sin(q1), 0], [math.sin(q1), math.cos(q1), 0], [0, 0, 1]])
    np.testing.assert_allclose(sk.tails()[0], np.array([1, 2, 3]) + rz @ rx_y, atol=1e-15)
    np.testing.assert_allclose(sk.dof_axes()[1], rz @ [1, 0, 0], atol=1e-15)


def test_set_angles_accepts_lists_and_arrays_and_is_read_back():
    sk = vertical_arm()
    sk.set_angles([0.1, 0.2])
    np.testing.assert_array_equal(sk.angles, [0.1, 0.2])
    sk.set_angles(np.array([0.3, -0.4]))
    np.testing.assert_array_equal(sk.angles, [0.3, -0.4])
    assert sk.angles.dtype == np.float64


def test_two_link_arm_with_hand_load_matches_closed_form():
    l1, l2, m1, m2, c1, c2, load = 0.30, 0.27, 2.0, 1.5, 0.55, 0.45, 3.0
    q1, q2 = 0.5, 0.8
    sk = vertical_arm(l1, l2, m1, m2, c1, c2)
    sk.set_angles([q1, q2])
    x_elbow = l1 * math.cos(q1)
    x_hand = x_elbow + l2 * math.cos(q1 + q2)
    z_hand = l1 * math.sin(q1) + l2 * math.sin(q1 + q2)
    x_c2 = x_elbow + c2 * l2 * math.cos(q1 + q2)
    np.testing.assert_allclose(sk.tails()[1], [x_hand, 0, z_hand], atol=1e-15)

    tau_m = sk.muscle_torques(
        loads=[(1, (x_hand, 0, z_hand), (0, 0, -load * G))], gravity=(0.0, 0.0, -G), supports=[]
    )
    assert isinstance(tau_m, np.ndarray) and tau_m.dtype == np.float64 and tau_m.shape == (2,)
    shoulder = G * (m1 * c1 * x_elbow + m2 * x_c2 + load * x_hand)
    elbow = G * (m2 * (x_c2 - x_elbow) + load * (x_hand - x_elbow))
    np.testing.assert_allclose(tau_m, [shoulder, elbow], rtol=0, atol=1e-12)
    # muscle torque is minus the load torque
    np.testing.assert_allclose(
        sk.load_torques(loads=[(1, (x_hand, 0, z_hand), (0, 0, -load * G))]), -tau_m, atol=1e-12
    )


def test_muscle_torques_defaults_are_standard_gravity_no_loads_no_supports():
    sk = vertical_arm()
    sk.set_angles([0.0, 0.0])
    explicit = sk.muscle_torques(loads=[], gravity=(0.0, 0.0, -9.81), supports=[])
    np.testing.assert_array_equal(sk.muscle_torques(), explicit)
    # horizontal arm, weights only: shoulder holds m1 g c1 l1 + m2 g (l1 + c2 l2)
    assert explicit[0] == pytest.approx(G * (2.0 * 0.55 * 0.30 + 1.5 * (0.30 + 0.45 * 0.27)))


def test_gravity_argument_is_used():
    sk = vertical_arm()
    sk.set_angles([0.2, 0.3])
    base = sk.muscle_torques()
    np.testing.assert_allclose(sk.muscle_torques(gravity=(0, 0, -2 * G)), 2 * base, rtol=1e-12)
    np.testing.assert_array_equal(sk.muscle_torques(gravity=(0, 0, 0)), [0.0, 0.0])


def test_bones_by_name_and_by_index_agree():
    sk = vertical_arm()
    sk.set_angles([0.3, 0.6])
    point = tuple(sk.tails()[1])
    by_index = sk.muscle_torques(loads=[(1, point, (0, 0, -20.0))], supports=[])
    by_name = sk.muscle_torques(loads=[("forearm", point, (0, 0, -20.0))])
    np.testing.assert_array_equal(by_index, by_name)
    assert sk.bone_index("forearm") == 1
    assert sk.bone_index("upper_arm") == 0


def test_angles_change_the_result():
    # The skeleton re-evaluates after set_angles (no stale kinematics).
    sk = vertical_arm()
    sk.set_angles([0.0, 0.0])
    flat = sk.muscle_torques()
    sk.set_angles([math.pi / 2, 0.0])
    np.testing.assert_allclose(sk.muscle_torques(), [0.0, 0.0], atol=1e-12)
    sk.set_angles([0.0, 0.0])
    np.testing.assert_array_equal(sk.muscle_torques(), flat)


def standing_leg():
    """Pelvis (root) above the hip at (0, 0, 1), thigh forward to the knee at
    (0, -0.3, 0.6), shin back to the ankle at the origin; 10, 8, 4 kg at mid-bone; dofs
    about +X."""
    sk = halfjoint.Skeleton()
    sk.add_bone("pelvis", -1, (0, 0, 1), (0, 0.2, 1.2), [(1, 0, 0)], mass=10.0)
    sk.add_bone("thigh", 0, (0, 0, 1), (0, -0.3, 0.6), [(1, 0, 0)], mass=8.0)
    sk.add_bone("shin", 1, (0, -0.3, 0.6), (0, 0, 0), [(1, 0, 0)], mass=4.0)
    sk.set_angles([0.0, 0.0, 0.0])
    return sk


def test_one_support_standing_leg_by_hand():
    # Only the weights outside a supported subtree count, with the opposite sign:
    # knee tau_load = g (10 * 0.4 + 8 * 0.15), hip = g * 10 * 0.1, pelvis (root) 0.
    sk = standing_leg()
    tau_m = sk.muscle_torques(supports=[("shin", (0, 0, 0))])
    np.testing.assert_allclose(tau_m, [0.0, -1.0 * G, -5.2 * G], atol=1e-12)


def test_two_supports_share_by_floor_projection():
    sk = halfjoint.Skeleton()
    sk.add_bone("pelvis", -1, (0, 0, 0.9), (0, 0, 1.0), [(1, 0, 0), (0, 1, 0)], mass=10.0)
    sk.add_bone("trunk", 0, (0, 0, 1.0), (0, 0, 1.6), [(0, 1, 0)], mass=40.0)
    sk.add_bone("leg.L", 0, (0.1, 0, 0.9), (0.1, 0, 0), [(1, 0, 0)], mass=10.0)
    sk.add_bone("leg.R", 0, (-0.1, 0, 0.9), (-0.1, 0, 0), [(1, 0, 0)], mass=10.0)
    feet = [("leg.L", (0.1, 0, 0)), ("leg.R", (-0.1, 0, 0))]
    sk.set_angles(np.zeros(sk.n_dofs))
    np.testing.assert_allclose(sk.support_shares(feet), [0.5, 0.5], atol=1e-15)
    tau = sk.muscle_torques(supports=feet)
    np.testing.assert_allclose(tau[:2], 0.0, atol=1e-12)  # the floor balances the pelvis
    # Lean the trunk far over the right foot: t clamps to 1 and the left leg hangs.
    sk.set_angles([0.0, 0.0, -1.4, 0.0, 0.0])
    assert sk.center_of_mass()[0] < -0.1
    np.testing.assert_array_equal(sk.support_shares(feet), [0.0, 1.0])
    np.testing.assert_allclose(
        sk.muscle_torques(supports=feet), sk.muscle_torques(supports=[feet[1]]), atol=1e-12
    )


def test_half_joint_torques_split_signs():
    h = halfjoint.half_joint_torques(np.array([3.5, -2.0, 0.0]))
    np.testing.assert_array_equal(h, [3.5, 0.0, 0.0, 2.0, 0.0, 0.0])


# ---- bad inputs: ValueError naming the bone or argument --------------------------------


def raises_naming(*parts):
    """pytest.raises(ValueError) whose message must contain every part."""

    class _Check:
        def __enter__(self):
            self._ctx = pytest.raises(ValueError)
            self._info = self._ctx.__enter__()
            return self._info

        def __exit__(self, *exc):
            suppressed = self._ctx.__exit__(*exc)
            message = str(self._info.value)
            for part in parts:
                assert part in message, f"message {message!r} does not name {part!r}"
            return suppressed

    return _Check()


@pytest.fixture
def sk():
    s = halfjoint.Skeleton()
    s.add_bone("root", -1, (0, 0, 0), (0, 0, 1), [(1, 0, 0)], mass=1.0)
    return s


@pytest.mark.parametrize(
    "kwargs, parts",
    [
        (dict(parent=1), ["'bad'", "parent index 1"]),
        (dict(parent=-2), ["'bad'", "parent index -2"]),
        (dict(tail=(0, 0, 1)), ["'bad'", "zero-length"]),
        (dict(mass=-1.0), ["'bad'", "mass"]),
        (dict(mass=NAN), ["'bad'", "mass"]),
        (dict(mass=INF), ["'bad'", "mass"]),
        (dict(com=NAN), ["'bad'", "com"]),
        (dict(com=INF), ["'bad'", "com"]),
        (dict(head=(0, NAN, 1)), ["'bad'", "head"]),
        (dict(tail=(INF, 0, 0)), ["'bad'", "tail"]),
        (dict(head=(0, 1)), ["'bad'", "head"]),
        (dict(axes=[(NAN, 0, 0)]), ["'bad'", "axis 0"]),
        (dict(axes=[(1, 0, 0), (0, 0, 0)]), ["'bad'", "axis 1"]),
        (dict(axes=[(1, 0, 0)] * 4), ["'bad'", "at most 3"]),
        (dict(axes=[(1, 0, 0)], limits=[(0, 1), (0, 1)]), ["'bad'", "limits"]),
        (dict(axes=[(1, 0, 0)], limits=[(1, 0)]), ["'bad'", "limits"]),
        (dict(axes=[(1, 0, 0)], limits=[(NAN, 0)]), ["'bad'", "limits"]),
        (dict(axes=[(1, 0, 0)], limits=[(0, 1, 2)]), ["'bad'", "limits[0]"]),
    ],
)
def test_add_bone_rejects_bad_input_naming_the_bone(sk, kwargs, parts):
    args = dict(name="bad", parent=0, head=(0, 0, 1), tail=(0, 0, 2), axes=[])
    args.update(kwargs)
    with raises_naming(*parts):
        sk.add_bone(**args)
    # a rejected bone leaves the skeleton unchanged
    assert sk.n_bones == 1 and sk.n_dofs == 1


def test_add_bone_rejects_duplicate_and_empty_names(sk):
    with raises_naming("'root'", "duplicate"):
        sk.add_bone("root", 0, (0, 0, 1), (0, 0, 2), [])
    with raises_naming("name"):
        sk.add_bone("", 0, (0, 0, 1), (0, 0, 2), [])


@pytest.mark.parametrize("q", [[0.0, 0.0], [], np.zeros((1, 1))])
def test_set_angles_rejects_wrong_length(sk, q):
    with raises_naming("angles"):
        sk.set_angles(q)


@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_set_angles_rejects_non_finite(sk, bad):
    with raises_naming("angles", "[0]"):
        sk.set_angles([bad])


def test_muscle_torques_rejects_unknown_bone_names(sk):
    with raises_naming("loads[0]", "'nope'"):
        sk.muscle_torques(loads=[("nope", (0, 0, 0), (0, 0, -1))])
    with raises_naming("supports[0]", "'nope'"):
        sk.muscle_torques(supports=[("nope", (0, 0, 0))])
    with raises_naming("unknown bone 'nope'"):
        sk.bone_index("nope")


@pytest.mark.parametrize("bone", [1, -1, 99])
def test_muscle_torques_rejects_bad_bone_index(sk, bone):
    with raises_naming("loads[0]", str(bone), "out of range"):
        sk.muscle_torques(loads=[(bone, (0, 0, 0), (0, 0, -1))])
    with raises_naming("supports[0]", str(bone)):
        sk.muscle_torques(supports=[(bone, (0, 0, 0))])


@pytest.mark.parametrize("bad", [NAN, INF])
def test_muscle_torques_rejects_non_finite_vectors(sk, bad):
    with raises_naming("loads[1] force"):
        sk.muscle_torques(loads=[(0, (0, 0, 0), (0, 0, -1)), (0, (0, 0, 0), (0, bad, -1))])
    with raises_naming("loads[0] point"):
        sk.muscle_torques(loads=[(0, (bad, 0, 0), (0, 0, -1))])
    with raises_naming("gravity"):
        sk.muscle_torques(gravity=(0, 0, bad))
    with raises_naming("supports[0] point"):
        sk.muscle_torques(supports=[(0, (0, 0, bad))])


def test_muscle_torques_rejects_malformed_entries(sk):
    with raises_naming("loads[0]", "(bone, point, force)"):
        sk.muscle_torques(loads=[(0, (0, 0, 0))])
    with raises_naming("loads[0] force", "3 numbers"):
        sk.muscle_torques(loads=[(0, (0, 0, 0), (0, -1))])
    with raises_naming("supports[0]", "(bone, point)"):
        sk.muscle_torques(supports=[(0,)])
    with raises_naming("gravity", "3 numbers"):
        sk.muscle_torques(gravity=(0, -9.81))


def test_muscle_torques_rejects_three_supports(sk):
    with raises_naming("at most two supports", "3"):
        sk.muscle_torques(supports=[(0, (0, 0, 0))] * 3)
