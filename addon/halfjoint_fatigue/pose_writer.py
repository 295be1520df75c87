"""Model angles back to pose-bone channels, each bone in its own rotation mode.

Returns channel values (for the bake's keyframes). Live evaluation writes none: the solved
pose is drawn by the overlay, the channels stay the user's input.
Quaternion signs are kept continuous frame to frame so that interpolation between keys never
takes the long way round.
"""

import numpy as np
from mathutils import Euler, Quaternion

from .core import euler, rotation_channels


def channel_of(bone) -> tuple:
    """(data path attribute, array length) of a model bone's rotation channel."""
    return rotation_channels.channel(bone.rotation_mode)


class PoseConverter:
    """Converts angle vectors of one rig to per-bone channel values, frame after frame."""

    def __init__(self, rig, base_values=None):
        self.rig = rig
        self.slices = []
        d = 0
        for b in rig.bones:
            n = len(b.axis_labels)
            self.slices.append((d, d + n))
            d += n
        # Locked axes keep the value the bone had (base_values: per bone XYZ or None).
        self.base = base_values or [None] * len(rig.bones)
        self._last_quat = [None] * len(rig.bones)

    def bone_values(self, i, q) -> list:
        b = self.rig.bones[i]
        lo, hi = self.slices[i]
        xyz = list(self.base[i] or (0.0, 0.0, 0.0))
        for a, v in zip(b.axis_labels, q[lo:hi], strict=True):
            xyz[euler.AXIS_INDEX[a]] = float(v)
        if b.rotation_mode not in rotation_channels.CHANNELS:
            return xyz
        quat = Euler(xyz, euler.QUATERNION_ORDER).to_quaternion()
        last = self._last_quat[i]
        if last is not None and last.dot(quat) < 0.0:
            quat.negate()
        self._last_quat[i] = quat.copy()
        if b.rotation_mode == "QUATERNION":
            return list(quat)
        axis, angle = quat.to_axis_angle()
        return [angle, axis.x, axis.y, axis.z]

    def frames_values(self, angles: np.ndarray) -> dict:
        """{bone index: (n_frames, n_channels) array} for bones with dofs."""
        out = {}
        angles = np.asarray(angles, dtype=float).reshape(len(angles), -1)
        for i, b in enumerate(self.rig.bones):
            if not b.axis_labels:
                continue
            if (
                b.rotation_mode in rotation_channels.CHANNELS
            ):  # quaternion sign continuity: frame by frame
                out[i] = np.array([self.bone_values(i, q) for q in angles], dtype=float)
                continue
            lo, _ = self.slices[i]
            xyz = np.tile(
                np.asarray(self.base[i] or (0.0, 0.0, 0.0), dtype=float), (len(angles), 1)
            )
            for k, a in enumerate(b.axis_labels):
                xyz[:, euler.AXIS_INDEX[a]] = angles[:, lo + k]
            out[i] = xyz
        return out


def base_values(obj, rig) -> list:
    """Per bone XYZ Euler of the current pose (locked axes keep these)."""
    out = []
    for b in rig.bones:
        pb = obj.pose.bones[b.name]
        if b.rotation_mode == "QUATERNION":
            out.append(tuple(pb.rotation_quaternion.to_euler(euler.QUATERNION_ORDER)))
        elif b.rotation_mode == "AXIS_ANGLE":
            w = pb.rotation_axis_angle
            out.append(tuple(Quaternion(w[1:], w[0]).to_euler(euler.QUATERNION_ORDER)))
        else:
            out.append(tuple(pb.rotation_euler))
    return out


def write_channels(obj, values: dict) -> None:
    """Sets single channels, ``{"bone|attribute|index": value}`` (rig_mapping's keys)."""
    for key, v in values.items():
        bone, attr, k = key.split("|")
        pb = obj.pose.bones.get(bone)
        if pb is not None:
            getattr(pb, attr)[int(k)] = v
