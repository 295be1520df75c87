"""A pose bone's rotation channel by its rotation mode: the one table of it (no bpy).

Blender keeps a bone's rotation in one of three channels, chosen by ``rotation_mode``:
quaternions and axis-angle have four components, every Euler order three.
"""

EULER = ("rotation_euler", 3)
CHANNELS = {
    "QUATERNION": ("rotation_quaternion", 4),
    "AXIS_ANGLE": ("rotation_axis_angle", 4),
}


def channel(rotation_mode: str) -> tuple:
    """(attribute name, number of components) of the channel ``rotation_mode`` uses."""
    return CHANNELS.get(rotation_mode, EULER)


def attribute(rotation_mode: str) -> str:
    return channel(rotation_mode)[0]
