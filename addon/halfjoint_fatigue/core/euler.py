"""Blender Euler orders to MODEL.md section 8's outermost-first axis lists.

Blender's Euler order "XYZ" applies X first: R = Rz . Ry . Rx, so Z is the outermost
rotation. The model's bone rotation is Rot(a1, q1) . Rot(a2, q2) . ..., a1 outermost, so the
axis list is the order string reversed.
"""

AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
# Quaternion and axis-angle bones become three dofs in this order, written back converted.
QUATERNION_ORDER = "XYZ"


def outermost_first(order: str) -> list:
    """Axis letters, outermost first, for a Blender Euler order ("XYZ" -> ["Z", "Y", "X"])."""
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"not an Euler order: {order!r}")
    return list(reversed(order))


def unlocked_axes(order: str, locked: tuple) -> list:
    """Outermost-first axis letters whose ``lock_rotation`` flag (x, y, z) is off."""
    return [a for a in outermost_first(order) if not locked[AXIS_INDEX[a]]]
