"""The sample scenes' keys and ranges make the physical motions sample_scenes/README.md says.

Each scene is rebuilt by make_scenes.py; bones are posed to a key or to an IK limit and the
posed tips (Blender's own pose evaluation, armature space; the figures face -Y, +X on their
left, +Z up) are compared with the motion named in the README. Costs ~3 s.
"""

import math
import os
import sys

import bpy
import numpy as np
import pytest

SCENES_DIR = os.path.join(os.path.dirname(__file__), "..", "..", "sample_scenes")
if SCENES_DIR not in sys.path:
    sys.path.insert(0, SCENES_DIR)

import make_scenes  # noqa: E402

FORWARD, BACKWARD = np.array([0, -1.0, 0]), np.array([0, 1.0, 0])
LEFT, RIGHT = np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])


def _armature():
    return next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")


def _posed(arm, bone):
    bpy.context.view_layer.update()
    pb = arm.pose.bones[bone]
    return np.array(pb.head), np.array(pb.tail)


def test_arm_lift_keys_flex_shoulder_and_elbow():
    make_scenes.build_arm_lift()
    arm = _armature()
    scene = bpy.context.scene
    scene.frame_set(1)
    sh, elbow0 = _posed(arm, "DEF-upper_arm.R")
    scene.frame_set(60)  # holding: shoulder 40 deg, elbow 50 deg of flexion
    _, elbow = _posed(arm, "DEF-upper_arm.R")
    wrist_head, wrist = _posed(arm, "DEF-forearm.R")
    up = np.array([0, 0, 1.0])
    ua = (elbow - sh) / np.linalg.norm(elbow - sh)
    fa = (wrist - wrist_head) / np.linalg.norm(wrist - wrist_head)
    # The upper arm swung forward 40 deg from hanging, the forearm 90 deg: level, forward.
    assert math.degrees(math.acos(-ua @ up)) == pytest.approx(40.0, abs=1e-3)
    assert ua @ FORWARD > 0.6 and elbow[2] > elbow0[2]
    assert fa @ FORWARD == pytest.approx(1.0, abs=1e-6)


# (bone, axis, direction of the tip at the IK maximum, at the minimum) per the README.
HUMANOID_RANGES = [
    ("DEF-spine.002", "X", FORWARD, BACKWARD),  # flexion 25 / extension 6
    ("DEF-upper_arm.L", "X", FORWARD, BACKWARD),  # flexion 150 / extension 40
    ("DEF-upper_arm.R", "X", FORWARD, BACKWARD),
    ("DEF-upper_arm.L", "Z", LEFT, RIGHT),  # abduction 35 / adduction 10
    ("DEF-upper_arm.R", "Z", LEFT, RIGHT),  # adduction 10 / abduction 35
    ("DEF-forearm.L", "X", FORWARD, None),  # elbow flexion 0..145
    ("DEF-thigh.R", "X", FORWARD, BACKWARD),  # hip flexion 15 / extension 5
    ("DEF-shin.L", "X", BACKWARD, None),  # knee flexion 0..12: the heel goes back
]
HUMANOID_DEGREES = {
    ("DEF-spine.002", "X"): (-6, 25),
    ("DEF-upper_arm.L", "X"): (-40, 150),
    ("DEF-upper_arm.R", "X"): (-40, 150),
    ("DEF-upper_arm.L", "Z"): (-10, 35),  # in the direction of the left: + abducts
    ("DEF-upper_arm.R", "Z"): (-35, 10),  # to the left: + adducts the right arm
    ("DEF-forearm.L", "X"): (0, 145),
    ("DEF-thigh.R", "X"): (-5, 15),
    ("DEF-shin.L", "X"): (0, 12),
}


@pytest.mark.parametrize("bone, axis, at_max, at_min", HUMANOID_RANGES)
def test_humanoid_ranges_are_the_physical_motions(bone, axis, at_max, at_min):
    make_scenes.build_box_lift()
    arm = _armature()
    for p in arm.pose.bones:  # the reach goals' IK would pose the arms itself
        for con in p.constraints:
            con.mute = True
    pb = arm.pose.bones[bone]
    lo, hi = (math.degrees(getattr(pb, f"ik_{m}_{axis.lower()}")) for m in ("min", "max"))
    want_lo, want_hi = HUMANOID_DEGREES[(bone, axis)]
    # The range, read as the motion of the tip: the README's degrees in that direction.
    pb.rotation_mode = "XYZ"
    _, rest = _posed(arm, bone)
    k = "XYZ".index(axis)
    for limit, direction in ((hi, at_max), (lo, at_min)):
        pb.rotation_euler = (0.0, 0.0, 0.0)
        if direction is None:
            assert abs(limit) < 1e-6  # a hinge range starting at straight
            continue
        # The way the tip starts moving when the bone turns towards that limit.
        pb.rotation_euler[k] = math.copysign(math.radians(2.0), limit)
        _, tip = _posed(arm, bone)
        move = tip - rest
        assert move @ direction > 0.9 * np.linalg.norm(move), (bone, axis, limit)
    assert sorted((lo, hi)) == pytest.approx(sorted((want_lo, want_hi)), abs=1e-4)
