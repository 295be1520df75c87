"""The binding of the fatigue arc geometry: shapes, dtypes, optional inputs, errors."""

import numpy as np
import pytest

import halfjoint

ORIGINS = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
AXES = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
REFS = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
RADII = np.array([0.1, 0.1])


def batch(fatigue, **kw):
    return halfjoint.fatigue_arc_batch(ORIGINS, AXES, REFS, RADII, fatigue, **kw)


def test_shapes_and_dtypes_fit_a_gpu_lines_batch():
    out = batch([0.5, 0.25, 1.0, 0.0], guide=False)
    p, c = out["positions"], out["colors"]
    assert p.dtype == np.float32 and c.dtype == np.float32
    assert p.shape[1] == 3 and c.shape[1] == 4 and len(p) == len(c)
    assert p.flags["C_CONTIGUOUS"] and c.flags["C_CONTIGUOUS"]
    # 12 + 6 + 24 segments, two vertices each
    assert len(p) == 2 * (12 + 6 + 24)


def test_absent_flags_and_mask_mean_none_and_all():
    # A missing optional array must not be read as garbage (it once was).
    plain = batch([0.5, 0.0, 0.0, 0.0])
    zeros = batch([0.5, 0.0, 0.0, 0.0], flags=np.zeros(4, np.uint8), mask=[True, True])
    assert len(plain["positions"]) == len(zeros["positions"]) == 2 * 49 * 2 + 2 * 12


def test_mask_flags_and_guide():
    base = len(batch([0.5, 0.0, 0.5, 0.0], guide=False)["positions"])
    masked = batch([0.5, 0.0, 0.5, 0.0], guide=False, mask=np.array([True, False]))
    assert len(masked["positions"]) == base // 2
    flagged = batch([0.5, 0.0, 0.5, 0.0], guide=False, flags=np.array([3, 0, 0, 0], np.uint8))
    assert len(flagged["positions"]) == base + 2 + 4
    magenta = np.all(np.isclose(flagged["colors"][:, :3], [1.0, 0.0, 1.0]), axis=1)
    assert magenta.sum() == 2


def test_alpha_and_guide_alpha():
    c = batch([0.5, 0.0, 0.0, 0.0], alpha=0.5, guide_alpha=0.1)["colors"]
    assert np.allclose(np.unique(c[:, 3]), [0.1, 0.5])


def test_bad_shapes_raise_value_error():
    with pytest.raises(ValueError, match="radii"):
        halfjoint.fatigue_arc_batch(ORIGINS, AXES, REFS, [0.1], [0.0] * 4)
    with pytest.raises(ValueError, match="fatigue"):
        halfjoint.fatigue_arc_batch(ORIGINS, AXES, REFS, RADII, [0.0] * 3)
    with pytest.raises(ValueError, match="axes"):
        halfjoint.fatigue_arc_batch(ORIGINS, AXES[:1], REFS, RADII, [0.0] * 4)
    with pytest.raises(ValueError, match="segments_per_pi"):
        batch([0.0] * 4, segments_per_pi=0)


def test_empty_input_gives_empty_batch():
    e = np.zeros((0, 3))
    out = halfjoint.fatigue_arc_batch(e, e, e, np.zeros(0), np.zeros(0))
    assert out["positions"].shape == (0, 3) and out["colors"].shape == (0, 4)


def test_one_colour_ramp_for_the_arcs_and_everyone_else():
    # halfjoint.fatigue_color is the ramp the batch colours its arcs with (the renderable
    # arcs use it too): an arc of fatigue f has exactly that colour; the ramp runs from
    # green at rest through yellow to red at exhaustion, clamped outside [0, 1].
    for f in (0.1, 0.37, 0.5, 0.8, 1.0):
        c = batch([f, 0.0, 0.0, 0.0], guide=False)["colors"]
        np.testing.assert_allclose(c[:, :3], np.tile(halfjoint.fatigue_color(f), (len(c), 1)))
    r0, g0, b0 = halfjoint.fatigue_color(0.0)
    r1, g1, b1 = halfjoint.fatigue_color(1.0)
    assert g0 > r0 and r1 > g1 and b0 == b1 == 0.0
    assert halfjoint.fatigue_color(-1.0) == halfjoint.fatigue_color(0.0)
    assert halfjoint.fatigue_color(2.0) == halfjoint.fatigue_color(1.0)
