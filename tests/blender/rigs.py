"""Armatures built in the tests: a Rigify-like metarig, a Mixamo-like rig, an arm with a load."""

import math

import bpy
from mathutils import Vector


def armature(name="Rig"):
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    return obj


def build(obj, bones):
    """bones: [(name, parent or None, head, tail)] built in edit mode, roll 0."""
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    eb = obj.data.edit_bones
    for name, parent, head, tail in bones:
        b = eb.new(name)
        b.head, b.tail, b.roll = Vector(head), Vector(tail), 0.0
        if parent:
            b.parent = eb[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def _limb_bones(side, sx, names):
    """A humanoid's limbs for side "L" (+x) or "R" (-x); names maps role -> bone name."""
    x = 0.18 * sx
    return [
        (names["shoulder"], names["chest"], (0.02 * sx, 0, 1.45), (x, 0, 1.45)),
        (names["upper_arm"], names["shoulder"], (x, 0, 1.45), (x + 0.28 * sx, 0, 1.45)),
        (names["forearm"], names["upper_arm"], (x + 0.28 * sx, 0, 1.45), (x + 0.55 * sx, 0, 1.45)),
        (names["hand"], names["forearm"], (x + 0.55 * sx, 0, 1.45), (x + 0.64 * sx, 0, 1.45)),
        (names["finger"], names["hand"], (x + 0.64 * sx, 0, 1.45), (x + 0.70 * sx, 0, 1.45)),
        (names["thigh"], names["hips"], (0.1 * sx, 0, 0.95), (0.1 * sx, 0, 0.52)),
        (names["shin"], names["thigh"], (0.1 * sx, 0, 0.52), (0.1 * sx, 0, 0.1)),
        (names["foot"], names["shin"], (0.1 * sx, 0, 0.1), (0.1 * sx, -0.15, 0.02)),
        (names["toe"], names["foot"], (0.1 * sx, -0.15, 0.02), (0.1 * sx, -0.22, 0.02)),
    ]


def rigify_like():
    obj = armature("metarig")
    spine = [("spine", None, (0, 0, 0.95), (0, 0, 1.05))]
    z = [1.05, 1.2, 1.35, 1.45, 1.52, 1.58, 1.8]
    for i in range(1, 7):
        spine.append(
            (
                f"spine.{i:03d}",
                "spine" if i == 1 else f"spine.{i - 1:03d}",
                (0, 0, z[i - 1]),
                (0, 0, z[i]),
            )
        )
    bones = list(spine)
    for side, sx in (("L", 1), ("R", -1)):
        names = {
            "chest": "spine.003",
            "hips": "spine",
            "shoulder": f"shoulder.{side}",
            "upper_arm": f"upper_arm.{side}",
            "forearm": f"forearm.{side}",
            "hand": f"hand.{side}",
            "finger": f"f_index.01.{side}",
            "thigh": f"thigh.{side}",
            "shin": f"shin.{side}",
            "foot": f"foot.{side}",
            "toe": f"toe.{side}",
        }
        bones += _limb_bones(side, sx, names)
        bones.append(
            (f"heel.02.{side}", f"foot.{side}", (0.08 * sx, 0.03, 0.0), (0.12 * sx, 0.03, 0.0))
        )
        bones.append(
            (f"breast.{side}", "spine.003", (0.1 * sx, -0.1, 1.35), (0.1 * sx, -0.18, 1.35))
        )
        bones.append((f"pelvis.{side}", "spine", (0, 0, 0.95), (0.12 * sx, 0, 1.05)))
    bones.append(("prop_socket", "spine.002", (0, -0.2, 1.3), (0, -0.3, 1.3)))
    return build(obj, bones)


def mixamo_like():
    obj = armature("Armature")
    p = "mixamorig:"
    bones = [
        (p + "Hips", None, (0, 0, 0.95), (0, 0, 1.05)),
        (p + "Spine", p + "Hips", (0, 0, 1.05), (0, 0, 1.2)),
        (p + "Spine1", p + "Spine", (0, 0, 1.2), (0, 0, 1.35)),
        (p + "Spine2", p + "Spine1", (0, 0, 1.35), (0, 0, 1.45)),
        (p + "Neck", p + "Spine2", (0, 0, 1.45), (0, 0, 1.58)),
        (p + "Head", p + "Neck", (0, 0, 1.58), (0, 0, 1.8)),
        (p + "HeadTop_End", p + "Head", (0, 0, 1.8), (0, 0, 1.85)),
    ]
    for side, sx in (("Left", 1), ("Right", -1)):
        names = {
            "chest": p + "Spine2",
            "hips": p + "Hips",
            "shoulder": f"{p}{side}Shoulder",
            "upper_arm": f"{p}{side}Arm",
            "forearm": f"{p}{side}ForeArm",
            "hand": f"{p}{side}Hand",
            "finger": f"{p}{side}HandIndex1",
            "thigh": f"{p}{side}UpLeg",
            "shin": f"{p}{side}Leg",
            "foot": f"{p}{side}Foot",
            "toe": f"{p}{side}ToeBase",
        }
        bones += _limb_bones(side, sx, names)
        bones.append(
            (
                f"{p}{side}Toe_End",
                f"{p}{side}ToeBase",
                (0.1 * sx, -0.22, 0.02),
                (0.1 * sx, -0.26, 0.02),
            )
        )
    return build(obj, bones)


def loaded_arm(hold_frames=48, rest_frames=72, load_kg=2.0, time_scale=10.0):
    """Trunk + left arm pointing forward holding ``load_kg`` at the hand, then hanging.

    The figure faces +Y, so its left arm is at -X (left = up x forward). Local X of the arm
    bones is world X (roll 0 along +Y): rotation_euler.x = -pi/2 swings the arm down to
    rest, and +X raises it forward (flexion).
    """
    scene = bpy.context.scene
    obj = armature("Arm")
    build(
        obj,
        [
            ("spine", None, (0, 0, 1.0), (0, 0, 1.4)),
            ("upper_arm.L", "spine", (-0.2, 0, 1.4), (-0.2, 0.3, 1.4)),
            ("forearm.L", "upper_arm.L", (-0.2, 0.3, 1.4), (-0.2, 0.57, 1.4)),
            ("hand.L", "forearm.L", (-0.2, 0.57, 1.4), (-0.2, 0.66, 1.4)),
        ],
    )
    for pb in obj.pose.bones:
        pb.rotation_mode = "XYZ"
    obj.pose.bones["spine"].lock_rotation = (True, True, True)
    weight = bpy.data.objects.new("Weight", None)
    scene.collection.objects.link(weight)
    weight.parent = obj
    weight.parent_type = "BONE"
    weight.parent_bone = "hand.L"
    weight["halfjoint_load_kg"] = load_kg
    # A bone parent sits at the bone's tail; put the weight in the middle of the hand.
    weight.matrix_world = obj.matrix_world @ obj.data.bones["hand.L"].matrix_local
    weight.location = (0, -0.045, 0)
    ua = obj.pose.bones["upper_arm.L"]
    end = hold_frames + rest_frames
    for f, x in (
        (1, 0.0),
        (hold_frames, 0.0),
        (hold_frames + 6, -math.pi / 2),
        (end, -math.pi / 2),
    ):
        ua.rotation_euler = (x, 0.0, 0.0)
        ua.keyframe_insert("rotation_euler", frame=f)
    scene.frame_start, scene.frame_end = 1, end
    scene.frame_set(1)
    scene.halfjoint.armature = obj
    scene.halfjoint.time_scale = time_scale
    return obj
