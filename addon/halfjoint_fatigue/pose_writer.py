"""Model angles back to pose-bone channels, each bone in its own rotation mode.

Returns channel values (for the bake's keyframes). Live evaluation writes none: the solved
pose is drawn by the overlay, the channels stay the user's input.
Quaternion signs are kept continuous frame to frame so that interpolation between keys never
takes the long way round; Euler values continuous with the previous frame's (the nearest
equivalent triple, as Blender's "compatible Euler"), starting from the bone's current value.
Anatomical ball joints (``dof_frame``) go through core/anatomical_rotation.py eq. (1), in
float64: a pose written and read back gives the same angles to 1e-9 (before Blender's
float32 channels).
"""

import numpy as np
from mathutils import Euler, Quaternion

from .core import anatomical_rotation, euler, rotation_channels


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
        self._last_euler = [None] * len(rig.bones)

    def _anatomical(self, i, rot) -> np.ndarray:
        """(n, 3, 3) bone-local rotations of consecutive frames -> (n, channels) values in
        the bone's mode, continuous with the last values written (or the bone's own)."""
        mode = self.rig.bones[i].rotation_mode
        if mode in rotation_channels.CHANNELS:
            quat = anatomical_rotation.matrix_to_quaternion(rot)
            last = self._last_quat[i]
            prev = np.vstack([[list(last)] if last is not None else quat[:1], quat[:-1]])
            flips = np.cumprod(np.where(np.sum(prev * quat, axis=1) < 0.0, -1.0, 1.0))
            quat = quat * flips[:, None]
            self._last_quat[i] = Quaternion(quat[-1])
            if mode == "QUATERNION":
                return quat
            return anatomical_rotation.quaternion_to_axis_angle(quat)
        ref = self._last_euler[i]
        if ref is None and self.base[i] is not None:
            ref = np.asarray(self.base[i], dtype=float)
        out = anatomical_rotation.euler_sequence(rot, mode, ref)
        self._last_euler[i] = out[-1].copy()
        return out

    def bone_values(self, i, q) -> list:
        b = self.rig.bones[i]
        lo, hi = self.slices[i]
        if b.dof_frame is not None:
            rot = anatomical_rotation.local_from_angles(b.dof_frame, q[lo:hi])
            return [float(v) for v in self._anatomical(i, rot[None])[0]]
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
            if b.dof_frame is not None:
                lo, hi = self.slices[i]
                rot = anatomical_rotation.local_from_angles(b.dof_frame, angles[:, lo:hi])
                out[i] = self._anatomical(i, rot)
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
