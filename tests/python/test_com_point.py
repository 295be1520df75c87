"""A bone's rest centre-of-mass point through the bindings (add_bone(com_point=...),
set_com_point): the posed centre of mass is the rest point carried by the bone, the shoulder
torque is the closed form of MODEL.md 2 with the weight off the bone's line, and a bad point
raises ValueError naming the bone before anything changes."""

import math

import numpy as np
import pytest

import halfjoint

G = 9.81


def _arm(com_point=None):
    """Upper arm along +X from the origin, hinged about -Y (positive raises it, Z up);
    a 0.5 kg hand-like mass 0.06 m beyond the tail and 0.02 m below the line."""
    sk = halfjoint.Skeleton()
    sk.add_bone(
        "upper_arm", -1, (0, 0, 0), (0.3, 0, 0), [(0, -1, 0)], mass=0.5, com_point=com_point
    )
    return sk


def test_the_posed_centre_of_mass_is_the_rest_point_carried_by_the_bone():
    p = (0.36, 0.0, -0.02)
    sk = _arm(p)
    q = math.radians(30.0)
    sk.set_angles([q])
    # Rotation about -Y by q: (x, z) -> (x cos q - z sin q, x sin q + z cos q).
    x, z = p[0], p[2]
    expect = (x * math.cos(q) - z * math.sin(q), 0.0, x * math.sin(q) + z * math.cos(q))
    np.testing.assert_allclose(sk.centers_of_mass()[0], expect, atol=1e-12)
    # Holding the weight: tau = m g times the horizontal lever, which here is x cos q - z sin q.
    tau = sk.muscle_torques(gravity=(0, 0, -G))
    assert tau[0] == pytest.approx(0.5 * G * expect[0], rel=1e-12)


def test_set_com_point_replaces_and_clears_the_fraction():
    sk = _arm()
    np.testing.assert_allclose(sk.centers_of_mass()[0], (0.15, 0, 0), atol=1e-12)
    sk.set_com_point("upper_arm", (0.1, 0.0, 0.05))
    np.testing.assert_allclose(sk.centers_of_mass()[0], (0.1, 0, 0.05), atol=1e-12)
    sk.set_com_point(0, None)
    np.testing.assert_allclose(sk.centers_of_mass()[0], (0.15, 0, 0), atol=1e-12)


@pytest.mark.parametrize("bad", [(float("nan"), 0, 0), (0, float("inf"), 0), (1e300, 0, 0)])
def test_a_bad_point_is_an_error_naming_the_bone(bad):
    sk = halfjoint.Skeleton()
    with pytest.raises(ValueError, match="bone 'hand.L': com_point"):
        sk.add_bone("hand.L", -1, (0, 0, 0), (0.1, 0, 0), [], mass=0.4, com_point=bad)
    assert sk.n_bones == 0
    sk.add_bone("hand.L", -1, (0, 0, 0), (0.1, 0, 0), [], mass=0.4, com_point=(0.08, 0, 0))
    with pytest.raises(ValueError, match="bone 'hand.L': com_point"):
        sk.set_com_point("hand.L", bad)
    np.testing.assert_allclose(sk.centers_of_mass()[0], (0.08, 0, 0), atol=1e-12)
    with pytest.raises(ValueError, match="com_point"):
        sk.set_com_point("hand.L", (1.0, 2.0))
