"""Blender rotation channels <-> the dof angles of an anatomical ball joint, float64 (no bpy).

A ball joint with anatomical dofs (core/joint_actions.py ``ball_joint_dofs``) turns about
Grood & Suntay's joint coordinate system (the one the ISB recommendations use): a1 the
sagittal (flexion) axis, outermost, fixed in the parent; a3 the bone's own long axis,
innermost; a2 the floating axis normal to both (ab/adduction). With R_local the bone's
rotation in its rest frame (the frame Blender applies it in),

    R_local = Rot(a1, q1) . Rot(a2, q2) . Rot(a3, q3)                         (1)

At rest a1 and a3 need not be normal (an arm held out at 45 deg): with M = [m1, m2, m3]
a rotation (m1 = a1, m2 = a2, m3 = m1 x m2 the bone's direction at zero abduction) and
theta the rest abduction, a3 = Rot(m2, theta) m3, and (1) is a Cardan decomposition

    M^T . R_local . M . Ry(theta) = Rx(q1) . Ry(q2 + theta) . Rz(q3)           (2)

(Rx outermost: Blender's Euler order "ZYX"). Each dof may point either way along its axis
(``sign``, so that a dof points like the bone channel it is named after): the angle turns
with it. Eq. (2) read back:

    R_local = M . Rx(q1) . Ry(q2 + theta) . Rz(q3) . Ry(-theta) . M^T          (3)

and its inverse                                                                (4)

The posed axes of (1) are the same physical axes on every rig in the same pose (a1 moves
with the parent, a3 with the bone, a2 is normal to both), whatever the rest pose, roll or
Euler order. Blender's float32 ``mathutils`` is not used: a pose read, written back and
read again gives the same angles to 1e-9. Every function takes stacked inputs.

Blender conventions (its BKE_pchan_to_mat4): a quaternion (w, x, y, z) is normalized before
use; an axis-angle with a zero axis is no rotation; Euler order "XYZ" applies X first,
R = Rz . Ry . Rx.
"""

from dataclasses import dataclass

import numpy as np

AXIS = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class DofFrame:
    """Eq. (2)'s constants of one bone: ``m`` 3x3 rows (a rotation, bone rest frame),
    ``theta`` the rest abduction (radians), ``sign`` (+-1 per dof)."""

    m: tuple
    theta: float = 0.0
    sign: tuple = (1.0, 1.0, 1.0)

    def axes_local(self) -> list:
        """The three dof axes, bone rest frame, as the dofs point."""
        m = np.asarray(self.m, dtype=float)
        c, s = np.cos(self.theta), np.sin(self.theta)
        a3 = c * m[:, 2] + s * np.cross(m[:, 1], m[:, 2])
        return [self.sign[0] * m[:, 0], self.sign[1] * m[:, 1], self.sign[2] * a3]


# Eq. (2): X outermost is Blender's order "ZYX" (it applies Z first).
ANATOMICAL_ORDER = "ZYX"


def _rot(axis: int, angle) -> np.ndarray:
    """(..., 3, 3) rotations about coordinate axis ``axis`` by ``angle`` (...)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., j, i] = s
    out[..., i, j] = -s
    return out


def quaternion_matrices(q) -> np.ndarray:
    """(..., 4) quaternions (w, x, y, z), normalized here as Blender does -> (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(n > 0.0, q / np.where(n > 0.0, n, 1.0), np.array([1.0, 0.0, 0.0, 0.0]))
    w, x, y, z = np.moveaxis(q, -1, 0)
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def axis_angle_matrices(aa) -> np.ndarray:
    """(..., 4) (angle, x, y, z) -> (..., 3, 3); a zero axis is no rotation (Blender)."""
    aa = np.asarray(aa, dtype=float)
    angle, axis = aa[..., 0], aa[..., 1:]
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    unit = np.where(n > 0.0, axis / np.where(n > 0.0, n, 1.0), 0.0)
    half = np.where(n[..., 0] > 0.0, 0.5 * angle, 0.0)
    q = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * unit], axis=-1)
    return quaternion_matrices(q)


def euler_matrices(e, order: str) -> np.ndarray:
    """(..., 3) Euler angles (x, y, z) in Blender order ``order`` -> (..., 3, 3)."""
    e = np.asarray(e, dtype=float)
    out = np.broadcast_to(np.eye(3), e.shape[:-1] + (3, 3)).copy()
    for letter in order:  # applied first = innermost: left-multiply each next one
        k = AXIS[letter]
        out = _rot(k, e[..., k]) @ out
    return out


def channel_matrices(mode: str, channels) -> np.ndarray:
    """A pose bone's rotation channel values (..., 3 or 4) in ``mode`` -> (..., 3, 3)."""
    if mode == "QUATERNION":
        return quaternion_matrices(channels)
    if mode == "AXIS_ANGLE":
        return axis_angle_matrices(channels)
    return euler_matrices(channels, mode)


def _wrap_near(a, ref):
    """a + 2 pi k closest to ref."""
    return a + 2.0 * np.pi * np.round((ref - a) / (2.0 * np.pi))


def matrix_to_euler(r, order: str, ref=None) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) Euler angles (x, y, z) in Blender order ``order``.

    Of the two Euler triples of a rotation (and their 2 pi shifts) the one nearest ``ref``
    (same shape as the result; None: the principal one, middle angle in [-90, 90] deg) is
    returned, as Blender's "compatible Euler". At gimbal lock (middle angle +-90 deg) only
    the sum or difference of the outer two is defined: the outer one keeps ``ref``'s value.
    """
    r = np.asarray(r, dtype=float)
    i, j, k = (AXIS[c] for c in reversed(order))  # outermost first: R = Ri(a) Rj(b) Rk(c)
    p = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    sb = np.clip(p * r[..., i, k], -1.0, 1.0)
    cb = np.hypot(r[..., i, i], r[..., i, j])
    b = np.arctan2(sb, cb)
    a = np.arctan2(-p * r[..., j, k], r[..., k, k])
    c = np.arctan2(-p * r[..., i, j], r[..., i, i])
    locked = cb < 1e-9
    if np.any(locked):
        # R = Ri(a) Rj(+-90 deg) Rk(c) fixes only a combination of a and c: a keeps ref's
        # value (0 without one) and c is what is left, Rk(c) = Rj(b)^T Ri(a)^T R.
        a0 = (
            np.zeros_like(a)
            if ref is None
            else np.broadcast_to(np.asarray(ref, float)[..., i], a.shape)
        )
        t = np.swapaxes(_rot(j, b), -1, -2) @ np.swapaxes(_rot(i, a0), -1, -2) @ r
        u, v = (k + 1) % 3, (k + 2) % 3
        a = np.where(locked, a0, a)
        c = np.where(locked, np.arctan2(t[..., v, u], t[..., u, u]), c)
    out = np.empty(r.shape[:-2] + (3,))
    out[..., i], out[..., j], out[..., k] = a, b, c
    if ref is None:
        return out
    ref = np.asarray(ref, dtype=float)
    # The other triple: (a + pi, pi - b, c + pi).
    alt = np.empty_like(out)
    alt[..., i], alt[..., j], alt[..., k] = a + np.pi, np.pi - b, c + np.pi
    out = _wrap_near(out, ref)
    alt = _wrap_near(alt, ref)
    use_alt = np.sum((alt - ref) ** 2, axis=-1) < np.sum((out - ref) ** 2, axis=-1)
    return np.where(use_alt[..., None], alt, out)


def matrix_to_quaternion(r) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 4) unit quaternions (w, x, y, z), w >= 0."""
    r = np.asarray(r, dtype=float)
    r00, r11, r22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    d21, d02, d10 = (
        r[..., 2, 1] - r[..., 1, 2],
        r[..., 0, 2] - r[..., 2, 0],
        r[..., 1, 0] - r[..., 0, 1],
    )
    s01, s02, s12 = (
        r[..., 0, 1] + r[..., 1, 0],
        r[..., 0, 2] + r[..., 2, 0],
        r[..., 1, 2] + r[..., 2, 1],
    )
    # Shepperd's method: divide by the largest of 4w^2, 4x^2, 4y^2, 4z^2 (never small).
    big = np.stack(
        [1 + r00 + r11 + r22, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22], -1
    )
    s = 2.0 * np.sqrt(np.maximum(big, 1e-300))
    cands = np.stack(
        [
            np.stack([s[..., 0] / 4, d21 / s[..., 0], d02 / s[..., 0], d10 / s[..., 0]], -1),
            np.stack([d21 / s[..., 1], s[..., 1] / 4, s01 / s[..., 1], s02 / s[..., 1]], -1),
            np.stack([d02 / s[..., 2], s01 / s[..., 2], s[..., 2] / 4, s12 / s[..., 2]], -1),
            np.stack([d10 / s[..., 3], s02 / s[..., 3], s12 / s[..., 3], s[..., 3] / 4], -1),
        ],
        -2,
    )
    k = np.argmax(big, axis=-1)
    q = np.take_along_axis(cands, k[..., None, None], -2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


def quaternion_to_axis_angle(q) -> np.ndarray:
    """(..., 4) unit quaternions -> (..., 4) (angle, x, y, z); no rotation: (0, 0, 1, 0)."""
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, q[..., 0])
    axis = np.where(n[..., None] > 1e-300, v / np.where(n > 1e-300, n, 1.0)[..., None], [0, 1, 0])
    return np.concatenate([angle[..., None], axis], axis=-1)


def _frame_parts(frame):
    """(M (..., 3, 3), theta (...), sign (..., 3)) of one frame or of a list of frames."""
    if isinstance(frame, DofFrame):
        return (
            np.asarray(frame.m, float),
            np.asarray(frame.theta, float),
            np.asarray(frame.sign, float),
        )
    m = np.asarray([f.m for f in frame], dtype=float)
    theta = np.asarray([f.theta for f in frame], dtype=float)
    sign = np.asarray([f.sign for f in frame], dtype=float)
    return m, theta, sign


def angles_from_local(frame, r_local, ref=None) -> np.ndarray:
    """Eq. (4): (..., 3, 3) bone-local rotations -> (..., 3) dof angles (q1, q2, q3).

    ``frame``: a DofFrame, or a list of them matching ``r_local``'s leading axis. ``ref``:
    the previous angles (continuity: the nearest equivalent triple), or None.
    """
    m, theta, sign = _frame_parts(frame)
    mt = np.swapaxes(m, -1, -2)
    r = mt @ np.asarray(r_local, dtype=float) @ m @ _rot(1, theta)
    if ref is not None:
        ref = np.asarray(ref, dtype=float) * sign
        ref = ref + np.stack([np.zeros_like(theta), theta, np.zeros_like(theta)], axis=-1)
    e = matrix_to_euler(r, ANATOMICAL_ORDER, ref)
    e[..., 1] -= theta
    return e * sign


def local_from_angles(frame, q) -> np.ndarray:
    """Eq. (3): (..., 3) dof angles -> (..., 3, 3) bone-local rotations."""
    m, theta, sign = _frame_parts(frame)
    c = np.asarray(q, dtype=float) * sign
    c = c + np.stack([np.zeros_like(theta), theta, np.zeros_like(theta)], axis=-1)
    return m @ euler_matrices(c, ANATOMICAL_ORDER) @ _rot(1, -theta) @ np.swapaxes(m, -1, -2)


def _wrapped_cost(x, y):
    """Squared distance between Euler triples (..., 3), each angle taken modulo 2 pi."""
    d = x - y
    d = d - 2.0 * np.pi * np.round(d / (2.0 * np.pi))
    return np.sum(d * d, axis=-1)


def euler_sequence(r, order: str, ref=None) -> np.ndarray:
    """(n, 3, 3) rotations of consecutive frames -> (n, 3) Euler angles in ``order``, each
    frame the triple nearest the one before (the first: nearest ``ref``), as frame-by-frame
    ``matrix_to_euler`` calls would give, with one vectorised decomposition.

    Of each frame's two triples (principal, and (a + pi, pi - b, c + pi)) the one nearer the
    previous frame's choice is kept; nearness modulo 2 pi does not depend on the 2 pi shifts,
    so the choices are a two-state chain (one integer step per frame) and the shifts then a
    cumulative sum. Frames at gimbal lock (only a sum of the outer angles defined) take
    ``matrix_to_euler`` with the previous frame's angles, one by one.
    """
    r = np.asarray(r, dtype=float)
    n = len(r)
    i, j, k = (AXIS[c] for c in reversed(order))
    base = matrix_to_euler(r, order)
    alt = base.copy()
    alt[:, i] += np.pi
    alt[:, j] = np.pi - base[:, j]
    alt[:, k] += np.pi
    cands = np.stack([base, alt], axis=1)  # (n, 2, 3)
    locked = np.hypot(r[:, i, i], r[:, i, j]) < 1e-9
    # alt_better[f, p]: frame f's alt is strictly nearer than its base to frame f-1's
    # candidate p (the rule of matrix_to_euler with that candidate as ref).
    alt_better = np.zeros((n, 2), dtype=bool)
    if n > 1:
        for p in (0, 1):
            alt_better[1:, p] = _wrapped_cost(alt[1:], cands[:-1, p]) < _wrapped_cost(
                base[1:], cands[:-1, p]
            )
    out = np.empty_like(base)
    prev = None if ref is None else np.asarray(ref, dtype=float)
    two_pi = 2.0 * np.pi
    f = 0
    while f < n:
        if prev is None:
            out[f] = base[f]
        elif locked[f]:
            out[f] = matrix_to_euler(r[f], order, prev)
        else:
            # A run of unlocked frames f..e-1 continuing from prev.
            e = f + 1
            while e < n and not locked[e]:
                e += 1
            choice = np.empty(e - f, dtype=np.intp)
            c = int(_wrapped_cost(alt[f], prev) < _wrapped_cost(base[f], prev))
            choice[0] = c
            better = alt_better[f + 1 : e].tolist()
            for m, row in enumerate(better, start=1):
                c = int(row[c])
                choice[m] = c
            chosen = cands[np.arange(f, e), choice]
            steps = np.zeros_like(chosen)
            steps[0] = np.round((prev - chosen[0]) / two_pi)
            steps[1:] = np.round((chosen[:-1] - chosen[1:]) / two_pi)
            out[f:e] = chosen + two_pi * np.cumsum(steps, axis=0)
            prev = out[e - 1]
            f = e
            continue
        prev = out[f]
        f += 1
    return out


def angles_sequence(frame, r_local, ref=None) -> np.ndarray:
    """(n, 3, 3) rotations of consecutive frames -> (n, 3) angles, each frame continuous
    with the one before (the first with ``ref``), eq. (4) with one decomposition."""
    m, theta, sign = _frame_parts(frame)
    r = np.swapaxes(m, -1, -2) @ np.asarray(r_local, dtype=float) @ m @ _rot(1, theta)
    offset = np.array([0.0, float(theta), 0.0])
    if ref is not None:
        ref = np.asarray(ref, dtype=float) * sign + offset
    return (euler_sequence(r, ANATOMICAL_ORDER, ref) - offset) * sign
