"""A zoo of humanoid armatures built by code, with the ground truth kept by the builder.

One canonical body (a 1.75 m, 75 kg man, metres, standing, feet flat: the sole from heel to
toe tip horizontal, knees bent 5.5 and elbows 8.5 degrees like real rigs so that their hinge
is defined by the rest geometry) is rigged in the naming and structure conventions users meet:
Rigify metarig, Rigify DEF bones with twist bones, Mixamo, CMU-converted BVH, joint-named BVH,
the Unreal mannequin, MakeHuman/MPFB and bare ``Bone.001`` names. Two arm rest poses:

* ``"T"``: arms horizontal along the body's left axis, palms down (the elbow bends forward);
* ``"down"``: arms hanging, palms facing the thighs (the elbow bends forward and up).

Each rig can be built facing -Y (Blender's front), +Y or +X, with Y-up data turned upright by
the object, in centimetres with object scale 0.01, with random bone rolls, and with mixed
rotation modes. The builder returns a ``Truth``: which bone carries which body segment and
side, the joint centres, the hinge axes, the figure's axes in the world. Nothing of it comes
from the add-on: the tests compare the add-on's answers with it.

Physical posing (``pose``) rotates segments about axes of the figure (left, forward, up) and
writes the equivalent local rotation into each pose bone in its own rotation mode: the pose
bone's rest frame in armature space is ``parent.matrix @ (parent.bone.matrix_local^-1 @
bone.matrix_local)`` (shared/BLENDER.md), so the basis of a bone whose segment turned by the
rigid motion T relative to its parent's segment is ``matrix_local^-1 @ T @ matrix_local``.

Segment masses and centres of mass for the expected torques are de Leva (1996), from
shared/data/anthropometry.md, placed on the canonical landmarks (not on the rig's bones).
"""

import builtins
import math
import random
from dataclasses import dataclass, field

import bpy
import numpy as np
from mathutils import Matrix, Vector

G = 9.81
BODY_MASS = 75.0
SIDES = ("L", "R")

# --------------------------------------------------------------------------- the body
# de Leva (1996), male column: mass % of body mass, CoM % of length from the first end.
# (segment, first landmark, second landmark, CoM % from the first, mass %)
DE_LEVA = (
    ("head", "vertex", "c7", 50.02, 6.94),
    ("trunk", "c7", "mid_hip", 51.38, 43.46),
    ("upper_arm", "shoulder", "elbow", 57.72, 2.71),
    ("forearm", "elbow", "wrist", 45.74, 1.62),
    ("hand", "wrist", "knuckle", 79.00, 0.61),
    ("thigh", "hip", "knee", 40.95, 14.16),
    ("shank", "knee", "ankle", 44.59, 4.33),
    ("foot", "heel", "toetip", 44.15, 1.37),
)
MASS_SHARE = {seg: pct / 100.0 for seg, _, _, _, pct in DE_LEVA}
# Rig segments whose mass de Leva counts in another segment.
MASS_GROUP = {
    "neck": "head",
    "head": "head",
    "trunk": "trunk",
    "clavicle": "trunk",
    "upper_arm": "upper_arm",
    "forearm": "forearm",
    "hand": "hand",
    "fingers": "hand",
    "thigh": "thigh",
    "shank": "shank",
    "foot": "foot",
    "toes": "foot",
}
# Segment tree of the posing (child: parent) and the joint centre each segment turns about.
SEGMENT_PARENT = {"trunk": None, "neck": "trunk", "head": "neck"}
SEGMENT_CENTRE = {"trunk": "pelvis", "neck": "c7", "head": "skull"}
for _s in SIDES:
    SEGMENT_PARENT.update(
        {
            f"clavicle.{_s}": "trunk",
            f"upper_arm.{_s}": f"clavicle.{_s}",
            f"forearm.{_s}": f"upper_arm.{_s}",
            f"hand.{_s}": f"forearm.{_s}",
            f"fingers.{_s}": f"hand.{_s}",
            f"thigh.{_s}": "trunk",
            f"shank.{_s}": f"thigh.{_s}",
            f"foot.{_s}": f"shank.{_s}",
            f"toes.{_s}": f"foot.{_s}",
        }
    )
    SEGMENT_CENTRE.update(
        {
            f"clavicle.{_s}": f"sc.{_s}",
            f"upper_arm.{_s}": f"shoulder.{_s}",
            f"forearm.{_s}": f"elbow.{_s}",
            f"hand.{_s}": f"wrist.{_s}",
            f"fingers.{_s}": f"knuckle.{_s}",
            f"thigh.{_s}": f"hip.{_s}",
            f"shank.{_s}": f"knee.{_s}",
            f"foot.{_s}": f"ankle.{_s}",
            f"toes.{_s}": f"ball.{_s}",
        }
    )
# The joint a segment's first bone turns: readout key (joint, side) -> distal segment.
JOINT_SEGMENT = {
    "hip": "thigh",
    "knee": "shank",
    "ankle": "foot",
    "shoulder": "upper_arm",
    "elbow": "forearm",
    "wrist": "hand",
}


def landmarks(arms="T") -> dict:
    """Joint centres and other body points (metres), figure facing -Y, left = +X, Z up."""
    p = {
        "floor": (0.0, 0.0, 0.0),
        "pelvis": (0.0, 0.0, 0.98),  # root of the spine chain (between the iliac crests)
        "mid_hip": (0.0, 0.0, 0.92),  # de Leva's trunk end: between the hip joint centres
        "lumbar": (0.0, 0.0, 1.08),
        "t12": (0.0, 0.0, 1.20),
        "chest": (0.0, 0.0, 1.32),
        "c7": (0.0, 0.0, 1.48),
        "neck_mid": (0.0, 0.0, 1.53),
        "skull": (0.0, 0.0, 1.58),
        "vertex": (0.0, 0.0, 1.75),
    }
    for s, x in (("L", 1.0), ("R", -1.0)):
        p.update(
            {
                f"iliac.{s}": (0.11 * x, -0.03, 1.05),
                f"hip.{s}": (0.09 * x, 0.0, 0.92),
                f"knee.{s}": (0.09 * x, -0.02, 0.50),  # knee ahead of hip-ankle: 5.5 deg bent
                f"ankle.{s}": (0.09 * x, 0.0, 0.08),
                f"heel.{s}": (0.09 * x, 0.05, 0.02),  # heel -> toe tip: the sole line
                f"ball.{s}": (0.09 * x, -0.13, 0.02),
                f"toetip.{s}": (0.09 * x, -0.20, 0.02),
                f"sc.{s}": (0.02 * x, -0.02, 1.45),
                f"shoulder.{s}": (0.18 * x, 0.0, 1.45),
                f"breast.{s}": (0.10 * x, -0.10, 1.35),
            }
        )
        if arms == "T":  # palms down, elbow behind the shoulder-wrist line: bends forward
            p.update(
                {
                    f"elbow.{s}": (0.46 * x, 0.02, 1.45),
                    f"wrist.{s}": (0.72 * x, 0.0, 1.45),
                    f"knuckle.{s}": (0.81 * x, 0.0, 1.45),
                    f"fingertip.{s}": (0.89 * x, 0.0, 1.45),
                    f"thumb0.{s}": (0.73 * x, -0.02, 1.44),
                    f"thumb1.{s}": (0.77 * x, -0.06, 1.44),
                }
            )
        elif arms == "down":  # palms to the thighs, elbow behind: bends forward and up
            p.update(
                {
                    f"elbow.{s}": (0.19 * x, 0.02, 1.17),
                    f"wrist.{s}": (0.20 * x, 0.0, 0.91),
                    f"knuckle.{s}": (0.20 * x, 0.0, 0.82),
                    f"fingertip.{s}": (0.20 * x, 0.0, 0.74),
                    f"thumb0.{s}": (0.19 * x, -0.02, 0.90),
                    f"thumb1.{s}": (0.18 * x, -0.06, 0.86),
                }
            )
        else:
            raise ValueError(f"arms must be 'T' or 'down', got {arms!r}")
    return {k: np.array(v, dtype=float) for k, v in p.items()}


# --------------------------------------------------------------------------- conventions
@dataclass
class BoneSpec:
    name: str
    parent: str | None
    head: object  # landmark key, (key, key, fraction) between two, or (key, offset vector)
    tail: object
    segment: str | None  # "thigh.L", "trunk", ..., None for a helper (not the body)
    deform: bool = True


def _point(lm, spec) -> np.ndarray:
    if isinstance(spec, str):
        return lm[spec]
    if len(spec) == 3 and isinstance(spec[2], float):
        a, b, f = spec
        return lm[a] + f * (lm[b] - lm[a])
    key, offset = spec
    return lm[key] + np.asarray(offset, dtype=float)


def _limbs(n, s, finger_bones=3, toe_bones=1):
    """Arm and leg bones of side ``s`` from a name table ``n`` (role -> name), one chain."""
    out = [
        BoneSpec(n["clavicle"], n["chest"], f"sc.{s}", f"shoulder.{s}", f"clavicle.{s}"),
        BoneSpec(n["upper_arm"], n["clavicle"], f"shoulder.{s}", f"elbow.{s}", f"upper_arm.{s}"),
        BoneSpec(n["forearm"], n["upper_arm"], f"elbow.{s}", f"wrist.{s}", f"forearm.{s}"),
        BoneSpec(n["hand"], n["forearm"], f"wrist.{s}", f"knuckle.{s}", f"hand.{s}"),
        BoneSpec(n["thigh"], n["hips"], f"hip.{s}", f"knee.{s}", f"thigh.{s}"),
        BoneSpec(n["shin"], n["thigh"], f"knee.{s}", f"ankle.{s}", f"shank.{s}"),
        BoneSpec(n["foot"], n["shin"], f"ankle.{s}", f"ball.{s}", f"foot.{s}"),
    ]
    parent = n["hand"]
    for i in range(finger_bones):
        a = (f"knuckle.{s}", f"fingertip.{s}", i / finger_bones)
        b = (f"knuckle.{s}", f"fingertip.{s}", (i + 1) / finger_bones)
        out.append(BoneSpec(n["finger"](i), parent, a, b, f"fingers.{s}"))
        parent = n["finger"](i)
    out.append(BoneSpec(n["thumb"], n["hand"], f"thumb0.{s}", f"thumb1.{s}", f"fingers.{s}"))
    parent = n["foot"]
    for i in range(toe_bones):
        a = (f"ball.{s}", f"toetip.{s}", i / toe_bones)
        b = (f"ball.{s}", f"toetip.{s}", (i + 1) / toe_bones)
        out.append(BoneSpec(n["toe"](i), parent, a, b, f"toes.{s}"))
        parent = n["toe"](i)
    return out


def _spine(names, points, segments, first_parent=None):
    out = []
    parent = first_parent
    for name, (a, b), seg in zip(
        names, zip(points, points[1:], strict=False), segments, strict=True
    ):
        out.append(BoneSpec(name, parent, a, b, seg))
        parent = name
    return out


def rigify_metarig():
    bones = _spine(
        ["spine"] + [f"spine.{i:03d}" for i in range(1, 7)],
        ["pelvis", "lumbar", "t12", "chest", "c7", "neck_mid", "skull", "vertex"],
        ["trunk"] * 4 + ["neck", "neck", "head"],
    )
    for s in SIDES:
        n = {
            "chest": "spine.003",
            "hips": "spine",
            "clavicle": f"shoulder.{s}",
            "upper_arm": f"upper_arm.{s}",
            "forearm": f"forearm.{s}",
            "hand": f"hand.{s}",
            "finger": lambda i, s=s: f"f_index.{i + 1:02d}.{s}",
            "thumb": f"thumb.01.{s}",
            "thigh": f"thigh.{s}",
            "shin": f"shin.{s}",
            "foot": f"foot.{s}",
            "toe": lambda i, s=s: f"toe.{s}",
        }
        bones += _limbs(n, s)
        x = 1.0 if s == "L" else -1.0
        bones += [
            BoneSpec(f"pelvis.{s}", "spine", "pelvis", f"iliac.{s}", "trunk"),
            BoneSpec(
                f"breast.{s}", "spine.003", f"breast.{s}", (f"breast.{s}", (0, -0.08, 0)), "trunk"
            ),
            BoneSpec(
                f"heel.02.{s}",
                f"foot.{s}",
                (f"heel.{s}", (-0.02 * x, 0, 0.01)),
                (f"heel.{s}", (0.02 * x, 0, 0.01)),
                f"foot.{s}",
            ),
        ]
    return bones


def rigify_def():
    """A generated rig's deforming chain (DEF-, twist bones .001) under a non-deforming root,
    with ORG/MCH bones beside it that are not the body."""
    bones = [BoneSpec("root", None, "floor", ("floor", (0, 0.4, 0)), None, deform=False)]
    bones += _spine(
        ["DEF-spine"] + [f"DEF-spine.{i:03d}" for i in range(1, 7)],
        ["pelvis", "lumbar", "t12", "chest", "c7", "neck_mid", "skull", "vertex"],
        ["trunk"] * 4 + ["neck", "neck", "head"],
        first_parent="root",
    )
    bones.append(
        BoneSpec("MCH-torso.parent", "root", "pelvis", ("pelvis", (0, 0.2, 0)), None, False)
    )
    for s in SIDES:

        def two(name, parent, a, b, seg, s=s):
            mid = (a, b, 0.5)
            return [
                BoneSpec(f"DEF-{name}.{s}", parent, a, mid, seg),
                BoneSpec(f"DEF-{name}.{s}.001", f"DEF-{name}.{s}", mid, b, seg),
            ]

        bones.append(BoneSpec(f"DEF-pelvis.{s}", "DEF-spine", "pelvis", f"iliac.{s}", "trunk"))
        bones += two("thigh", "DEF-spine", f"hip.{s}", f"knee.{s}", f"thigh.{s}")
        bones += two("shin", f"DEF-thigh.{s}.001", f"knee.{s}", f"ankle.{s}", f"shank.{s}")
        bones.append(
            BoneSpec(f"DEF-foot.{s}", f"DEF-shin.{s}.001", f"ankle.{s}", f"ball.{s}", f"foot.{s}")
        )
        bones.append(
            BoneSpec(f"DEF-toe.{s}", f"DEF-foot.{s}", f"ball.{s}", f"toetip.{s}", f"toes.{s}")
        )
        bones.append(
            BoneSpec(
                f"DEF-shoulder.{s}", "DEF-spine.003", f"sc.{s}", f"shoulder.{s}", f"clavicle.{s}"
            )
        )
        bones += two(
            "upper_arm", f"DEF-shoulder.{s}", f"shoulder.{s}", f"elbow.{s}", f"upper_arm.{s}"
        )
        bones += two(
            "forearm", f"DEF-upper_arm.{s}.001", f"elbow.{s}", f"wrist.{s}", f"forearm.{s}"
        )
        bones.append(
            BoneSpec(
                f"DEF-hand.{s}", f"DEF-forearm.{s}.001", f"wrist.{s}", f"knuckle.{s}", f"hand.{s}"
            )
        )
        parent = f"DEF-hand.{s}"
        for i in range(3):
            a = (f"knuckle.{s}", f"fingertip.{s}", i / 3)
            b = (f"knuckle.{s}", f"fingertip.{s}", (i + 1) / 3)
            bones.append(BoneSpec(f"DEF-f_index.{i + 1:02d}.{s}", parent, a, b, f"fingers.{s}"))
            parent = f"DEF-f_index.{i + 1:02d}.{s}"
        bones.append(
            BoneSpec(
                f"DEF-thumb.01.{s}", f"DEF-hand.{s}", f"thumb0.{s}", f"thumb1.{s}", f"fingers.{s}"
            )
        )
        # Not the body: originals and mechanism bones lying on the limbs, not deforming.
        bones += [
            BoneSpec(f"ORG-thigh.{s}", "root", f"hip.{s}", f"knee.{s}", None, False),
            BoneSpec(f"ORG-upper_arm.{s}", "root", f"shoulder.{s}", f"elbow.{s}", None, False),
            BoneSpec(f"MCH-foot_ik.{s}", "root", f"ankle.{s}", f"ball.{s}", None, False),
        ]
    return bones


def mixamo():
    p = "mixamorig:"
    bones = _spine(
        [p + n for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")],
        ["pelvis", "lumbar", "t12", "chest", "c7", "skull", "vertex"],
        ["trunk"] * 4 + ["neck", "head"],
    )
    bones.append(
        BoneSpec(p + "HeadTop_End", p + "Head", "vertex", ("vertex", (0, 0, 0.05)), "head")
    )
    for s, side in (("L", "Left"), ("R", "Right")):
        n = {
            "chest": p + "Spine2",
            "hips": p + "Hips",
            "clavicle": f"{p}{side}Shoulder",
            "upper_arm": f"{p}{side}Arm",
            "forearm": f"{p}{side}ForeArm",
            "hand": f"{p}{side}Hand",
            "finger": lambda i, side=side: f"{p}{side}HandIndex{i + 1}",
            "thumb": f"{p}{side}HandThumb1",
            "thigh": f"{p}{side}UpLeg",
            "shin": f"{p}{side}Leg",
            "foot": f"{p}{side}Foot",
            "toe": lambda i, side=side: f"{p}{side}ToeBase",
        }
        bones += _limbs(n, s)
        bones.append(
            BoneSpec(
                f"{p}{side}Toe_End",
                f"{p}{side}ToeBase",
                f"toetip.{s}",
                (f"toetip.{s}", (0, -0.04, 0)),
                f"toes.{s}",
            )
        )
    return bones


def cmu_bvh():
    """CMU clips converted to BVH (as 01_01.bvh): LHipJoint from the pelvis to the hip joint,
    LowerBack, Spine, Spine1, Neck, Neck1; LeftShoulder is the clavicle."""
    bones = [BoneSpec("Hips", None, "pelvis", "lumbar", "trunk")]
    bones += _spine(
        ["LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"],
        ["lumbar", "t12", "chest", "c7", "neck_mid", "skull", "vertex"],
        ["trunk"] * 3 + ["neck", "neck", "head"],
        first_parent="Hips",
    )
    for s, side in (("L", "Left"), ("R", "Right")):
        bones.append(BoneSpec(f"{s}HipJoint", "Hips", "pelvis", f"hip.{s}", "trunk"))
        n = {
            "chest": "Spine1",
            "hips": f"{s}HipJoint",
            "clavicle": f"{side}Shoulder",
            "upper_arm": f"{side}Arm",
            "forearm": f"{side}ForeArm",
            "hand": f"{side}Hand",
            "finger": lambda i, side=side, s=s: (f"{side}FingerBase", f"{s}Fingers")[i],
            "thumb": f"{s}Thumb",
            "thigh": f"{side}UpLeg",
            "shin": f"{side}Leg",
            "foot": f"{side}Foot",
            "toe": lambda i, side=side: f"{side}ToeBase",
        }
        bones += _limbs(n, s, finger_bones=2)
    return bones


def joint_named_bvh():
    """Bones named after the joint at their head (Boxing_Toes.bvh): LeftShoulder is the
    upper arm, LeftElbow the forearm, LeftHip the thigh, LeftKnee the shank."""
    bones = _spine(
        ["Hips", "Ab", "Chest", "Neck", "Head"],
        ["pelvis", "lumbar", "chest", "c7", "skull", "vertex"],
        ["trunk"] * 3 + ["neck", "head"],
    )
    for s, side in (("L", "Left"), ("R", "Right")):
        n = {
            "chest": "Chest",
            "hips": "Hips",
            "clavicle": f"{side}Collar",
            "upper_arm": f"{side}Shoulder",
            "forearm": f"{side}Elbow",
            "hand": f"{side}Wrist",
            "finger": lambda i, side=side: f"{side}Fingers",
            "thumb": f"{side}Thumb",
            "thigh": f"{side}Hip",
            "shin": f"{side}Knee",
            "foot": f"{side}Ankle",
            "toe": lambda i, side=side: f"{side}Toes",
        }
        bones += _limbs(n, s, finger_bones=1)
    return bones


def unreal():
    """Unreal mannequin: root on the floor, twist bones as side children, IK helper bones
    under the root that lie on the feet and hands but are not the body."""
    bones = [BoneSpec("root", None, "floor", ("floor", (0, 0, 0.1)), None)]
    bones += _spine(
        ["pelvis", "spine_01", "spine_02", "spine_03", "neck_01", "head"],
        ["pelvis", "lumbar", "t12", "chest", "c7", "skull", "vertex"],
        ["trunk"] * 4 + ["neck", "head"],
        first_parent="root",
    )
    bones += [
        BoneSpec("ik_foot_root", "root", "floor", ("floor", (0, 0.1, 0)), None),
        BoneSpec("ik_hand_root", "root", "floor", ("floor", (0, 0.1, 0.05)), None),
        BoneSpec("ik_hand_gun", "ik_hand_root", "wrist.R", "knuckle.R", None),
    ]
    for s in SIDES:
        s_ = s.lower()
        n = {
            "chest": "spine_03",
            "hips": "pelvis",
            "clavicle": f"clavicle_{s_}",
            "upper_arm": f"upperarm_{s_}",
            "forearm": f"lowerarm_{s_}",
            "hand": f"hand_{s_}",
            "finger": lambda i, s_=s_: f"index_{i + 1:02d}_{s_}",
            "thumb": f"thumb_01_{s_}",
            "thigh": f"thigh_{s_}",
            "shin": f"calf_{s_}",
            "foot": f"foot_{s_}",
            "toe": lambda i, s_=s_: f"ball_{s_}",
        }
        bones += _limbs(n, s)
        for name, parent, a, b, seg in (
            ("upperarm_twist_01", "upperarm", f"shoulder.{s}", f"elbow.{s}", "upper_arm"),
            ("lowerarm_twist_01", "lowerarm", f"elbow.{s}", f"wrist.{s}", "forearm"),
            ("thigh_twist_01", "thigh", f"hip.{s}", f"knee.{s}", "thigh"),
            ("calf_twist_01", "calf", f"knee.{s}", f"ankle.{s}", "shank"),
        ):
            bones.append(
                BoneSpec(f"{name}_{s_}", f"{parent}_{s_}", (a, b, 0.5), (a, b, 0.75), f"{seg}.{s}")
            )
        bones += [
            BoneSpec(f"ik_foot_{s_}", "ik_foot_root", f"ankle.{s}", f"ball.{s}", None),
            BoneSpec(f"ik_hand_{s_}", "ik_hand_gun", f"wrist.{s}", f"knuckle.{s}", None),
        ]
    return bones


def mpfb():
    """MakeHuman / MPFB default rig: root is the pelvis, spine05 (low) .. spine01, neck01..03,
    clavicle + shoulder01, two bones per long segment, wrist + metacarpal, toe1-1/toe1-2."""
    bones = _spine(
        [
            "root",
            "spine05",
            "spine04",
            "spine03",
            "spine02",
            "spine01",
            "neck01",
            "neck02",
            "neck03",
            "head",
        ],
        [
            "pelvis",
            "lumbar",
            ("lumbar", "t12", 0.5),
            "t12",
            "chest",
            ("chest", "c7", 0.5),
            "c7",
            "neck_mid",
            ("neck_mid", "skull", 0.5),
            "skull",
            "vertex",
        ],
        ["trunk"] * 6 + ["neck"] * 3 + ["head"],
    )
    for s in SIDES:

        def two(n1, n2, parent, a, b, seg, s=s):
            mid = (a, b, 0.5)
            return [
                BoneSpec(f"{n1}.{s}", parent, a, mid, seg),
                BoneSpec(f"{n2}.{s}", f"{n1}.{s}", mid, b, seg),
            ]

        sh = (f"sc.{s}", f"shoulder.{s}", 0.8)
        bones += [
            BoneSpec(f"clavicle.{s}", "spine01", f"sc.{s}", sh, f"clavicle.{s}"),
            BoneSpec(f"shoulder01.{s}", f"clavicle.{s}", sh, f"shoulder.{s}", f"clavicle.{s}"),
        ]
        bones += two(
            "upperarm01",
            "upperarm02",
            f"shoulder01.{s}",
            f"shoulder.{s}",
            f"elbow.{s}",
            f"upper_arm.{s}",
        )
        bones += two(
            "lowerarm01",
            "lowerarm02",
            f"upperarm02.{s}",
            f"elbow.{s}",
            f"wrist.{s}",
            f"forearm.{s}",
        )
        w1 = (f"wrist.{s}", f"knuckle.{s}", 0.3)
        bones += [
            BoneSpec(f"wrist.{s}", f"lowerarm02.{s}", f"wrist.{s}", w1, f"hand.{s}"),
            BoneSpec(f"metacarpal2.{s}", f"wrist.{s}", w1, f"knuckle.{s}", f"hand.{s}"),
        ]
        parent = f"metacarpal2.{s}"
        for i in range(3):
            a = (f"knuckle.{s}", f"fingertip.{s}", i / 3)
            b = (f"knuckle.{s}", f"fingertip.{s}", (i + 1) / 3)
            bones.append(BoneSpec(f"finger2-{i + 1}.{s}", parent, a, b, f"fingers.{s}"))
            parent = f"finger2-{i + 1}.{s}"
        bones.append(
            BoneSpec(f"finger1-1.{s}", f"wrist.{s}", f"thumb0.{s}", f"thumb1.{s}", f"fingers.{s}")
        )
        bones.append(BoneSpec(f"pelvis.{s}", "root", "pelvis", f"hip.{s}", "trunk"))
        bones += two(
            "upperleg01", "upperleg02", f"pelvis.{s}", f"hip.{s}", f"knee.{s}", f"thigh.{s}"
        )
        bones += two(
            "lowerleg01", "lowerleg02", f"upperleg02.{s}", f"knee.{s}", f"ankle.{s}", f"shank.{s}"
        )
        bones.append(
            BoneSpec(f"foot.{s}", f"lowerleg02.{s}", f"ankle.{s}", f"ball.{s}", f"foot.{s}")
        )
        bones += two("toe1-1", "toe1-2", f"foot.{s}", f"ball.{s}", f"toetip.{s}", f"toes.{s}")
    return bones


def structure_only():
    """The Mixamo structure with every bone named Bone, Bone.001, ... (names tell nothing)."""
    src = mixamo()
    rename = {b.name: ("Bone" if i == 0 else f"Bone.{i:03d}") for i, b in enumerate(src)}
    return [
        BoneSpec(rename[b.name], rename.get(b.parent), b.head, b.tail, b.segment, b.deform)
        for b in src
    ]


CONVENTIONS = {
    "rigify": rigify_metarig,
    "rigify_def": rigify_def,
    "mixamo": mixamo,
    "cmu": cmu_bvh,
    "joint_named": joint_named_bvh,
    "unreal": unreal,
    "mpfb": mpfb,
    "structure": structure_only,
}

# --------------------------------------------------------------------------- variants
# name: (turn of the rest geometry about Z in degrees, Y-up data, centimetres, random rolls,
# mixed rotation modes)
VARIANTS = {
    "base": (0.0, False, False, False, False),
    "face+Y": (180.0, False, False, False, False),
    "face+X": (90.0, False, False, False, False),
    "yup": (0.0, True, False, False, False),
    "cm": (0.0, False, True, False, False),
    "rolls": (0.0, False, False, True, False),
    "modes": (0.0, False, False, False, True),
    "mix": (90.0, False, False, True, True),  # the case: facing +X, any roll and mode
}
MODES = ("XYZ", "ZXY", "QUATERNION")


@dataclass
class Truth:
    """What the builder knows: nothing here is read from the add-on."""

    bones: dict  # bone name -> segment ("thigh.L", "trunk", ...) or None (not the body)
    centres: dict  # segment -> joint centre it turns about (armature space, data units)
    hinges: dict  # segment -> unit flexion axis at rest (armature space), where defined
    left: np.ndarray  # the figure's axes in the world (unit)
    forward: np.ndarray
    up: np.ndarray
    points: dict = field(default_factory=dict)  # landmarks in armature space (data units)
    world_points: dict = field(default_factory=dict)  # landmarks in the world (metres)
    unit: float = 1.0  # metres per data unit of the armature (object scale)
    data_to_world: np.ndarray = field(default_factory=lambda: np.eye(3))  # rotation

    def first_bone(self, segment, obj) -> str | None:
        """The bone that turns about the segment's joint: its parent carries another
        segment (a twist bone or a second piece of the segment is not it)."""
        found = []
        for name, seg in self.bones.items():
            if seg != segment:
                continue
            parent = obj.data.bones[name].parent
            if parent is None or self.bones.get(parent.name) != segment:
                found.append(name)
        if not found:
            return None
        c = self.centres.get(segment)
        if c is None or len(found) == 1:
            return found[0]
        return min(found, key=lambda n: np.linalg.norm(np.array(obj.data.bones[n].head_local) - c))

    def body(self, v) -> np.ndarray:
        """A world vector in the figure's axes (left, forward, up)."""
        v = np.asarray(v, dtype=float)
        return np.array([v @ self.left, v @ self.forward, v @ self.up])

    def axis_world(self, name) -> np.ndarray:
        return {"left": self.left, "forward": self.forward, "up": self.up}[name]


def _rot_z(deg):
    return np.array(Matrix.Rotation(math.radians(deg), 3, "Z"))


def build(convention="mixamo", arms="T", variant="base", name=None, drop=(), extra=()):
    """Builds one zoo rig; returns (armature object, Truth).

    ``drop``: segments left out (their bones and all bones under them); ``extra``: more
    BoneSpecs (an extra limb).
    """
    turn, yup, cm, rolls, modes = VARIANTS[variant]
    specs = CONVENTIONS[convention]()
    dropped = set()
    kept = []
    for b in specs:
        if b.segment in drop or b.parent in dropped:
            dropped.add(b.name)
            continue
        kept.append(b)
    specs = kept + list(extra)
    lm = landmarks(arms)
    # data = unit_scale * Ryup * Rz(turn) * canonical ; world = object rotation * data * scale
    rz = _rot_z(turn)
    ryup = np.array(Matrix.Rotation(-math.pi / 2, 3, "X")) if yup else np.eye(3)
    scale = 100.0 if cm else 1.0
    to_data = scale * (ryup @ rz)
    obj_rot = np.array(Matrix.Rotation(math.pi / 2, 3, "X")) if yup else np.eye(3)
    arm = bpy.data.armatures.new(name or f"{convention}_{arms}_{variant}")
    obj = bpy.data.objects.new(arm.name, arm)
    bpy.context.scene.collection.objects.link(obj)
    if yup:
        obj.rotation_euler = (math.pi / 2, 0.0, 0.0)
    if cm:
        obj.scale = (0.01, 0.01, 0.01)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    eb = arm.edit_bones
    rng = random.Random(f"{convention}/{arms}/{variant}")
    for b in specs:
        e = eb.new(b.name)
        h, t = to_data @ _point(lm, b.head), to_data @ _point(lm, b.tail)
        e.head, e.tail = Vector(h), Vector(t)
        e.roll = rng.uniform(-math.pi, math.pi) if rolls else 0.0
        e.use_deform = b.deform
        if b.parent:
            e.parent = eb[b.parent]
            e.use_connect = (e.parent.tail - e.head).length < 1e-6 * scale
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = rng.choice(MODES) if modes else "QUATERNION"
    bpy.context.view_layer.update()
    world_rot = obj_rot @ ryup @ rz  # canonical -> world directions
    pts = {k: to_data @ v for k, v in lm.items()}
    centres = {seg: pts[key] for seg, key in SEGMENT_CENTRE.items()}
    hinges = {}
    for s in SIDES:  # unit flexion axes at rest (rotating the distal bone by + flexes)
        for seg, a, j, c in (
            (f"forearm.{s}", "shoulder", "elbow", "wrist"),
            (f"shank.{s}", "hip", "knee", "ankle"),
        ):
            prox = pts[f"{j}.{s}"] - pts[f"{a}.{s}"]
            dist = pts[f"{c}.{s}"] - pts[f"{j}.{s}"]
            n = np.cross(prox, dist)
            hinges[seg] = n / np.linalg.norm(n)
    truth = Truth(
        bones={b.name: b.segment for b in specs},
        centres=centres,
        hinges=hinges,
        left=world_rot @ np.array([1.0, 0.0, 0.0]),
        forward=world_rot @ np.array([0.0, -1.0, 0.0]),
        up=world_rot @ np.array([0.0, 0.0, 1.0]),
        points=pts,
        world_points={k: world_rot @ v for k, v in lm.items()},
        unit=1.0 / scale,
        data_to_world=obj_rot,
    )
    return obj, truth


# --------------------------------------------------------------------------- posing
def _rotation_about(axis, deg, centre) -> np.ndarray:
    m = np.eye(4)
    r = np.array(Matrix.Rotation(math.radians(deg), 3, Vector(axis)))
    m[:3, :3] = r
    m[:3, 3] = centre - r @ centre
    return m


def _frame(long, hinge) -> np.ndarray:
    a = long / np.linalg.norm(long)
    b = hinge - a * (a @ hinge)
    b = b / np.linalg.norm(b)
    return np.column_stack([a, b, np.cross(a, b)])


def segment_motions(truth: Truth, ops) -> dict:
    """Rigid motion (4x4, armature space) of every segment for a list of operations.

    ops: ("rotate", segment, axis name or world vector, degrees) turns the segment and all
    below it about its joint centre (where it is now) about a fixed axis of the figure;
    ("aim", segment, long axis name, hinge axis name) turns it so that its long axis (joint
    centre -> the next joint) and its hinge (the flexion axis of the joint below it) point
    along axes of the figure; ("flex", segment, degrees) flexes the segment's own hinge.
    """
    to_data = np.linalg.inv(truth.data_to_world)
    motion = {seg: np.eye(4) for seg in SEGMENT_PARENT}

    def below(seg):
        out = [seg]
        for child, parent in SEGMENT_PARENT.items():
            if parent == seg:
                out += below(child)
        return out

    def apply(seg, m):
        for s in below(seg):
            motion[s] = m @ motion[s]

    def centre_now(seg):
        c = np.append(truth.centres[seg], 1.0)
        parent = SEGMENT_PARENT[seg]
        return (motion[parent] @ c)[:3] if parent else (motion[seg] @ c)[:3]

    def axis(a):
        v = truth.axis_world(a) if isinstance(a, str) else np.asarray(a, dtype=float)
        v = to_data @ v
        return v / np.linalg.norm(v)

    for op in ops:
        kind, seg = op[0], op[1]
        if kind == "rotate":
            apply(seg, _rotation_about(axis(op[2]), op[3], centre_now(seg)))
        elif kind == "flex":
            h = motion[seg][:3, :3] @ truth.hinges[seg]
            apply(seg, _rotation_about(h, op[2], centre_now(seg)))
        elif kind == "aim":
            side = seg.split(".")[1]
            nxt = {"upper_arm": "elbow", "thigh": "knee"}[seg.split(".")[0]]
            child = {"upper_arm": "forearm", "thigh": "shank"}[seg.split(".")[0]]
            r_now = motion[seg][:3, :3]
            long_now = r_now @ (truth.points[f"{nxt}.{side}"] - truth.centres[seg])
            hinge_now = r_now @ truth.hinges[f"{child}.{side}"]
            r = _frame(axis(op[2]), axis(op[3])) @ _frame(long_now, hinge_now).T
            c = centre_now(seg)
            m = np.eye(4)
            m[:3, :3] = r
            m[:3, 3] = c - r @ c
            apply(seg, m)
        else:
            raise ValueError(f"unknown pose operation {op!r}")
    return motion


def rest(obj) -> None:
    for pb in obj.pose.bones:
        pb.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
        pb.rotation_euler = (0.0, 0.0, 0.0)
        pb.rotation_axis_angle = (0.0, 0.0, 1.0, 0.0)
        pb.location = (0.0, 0.0, 0.0)
        pb.scale = (1.0, 1.0, 1.0)


def _segment_of_bone(truth, bone):
    """The segment a bone moves with: its own, else the nearest ancestor's."""
    b = bone
    while b is not None:
        seg = truth.bones.get(b.name)
        if seg is not None:
            return seg
        b = b.parent
    return None


def pose(obj, truth: Truth, ops) -> dict:
    """Writes the physical pose ``ops`` (see segment_motions) into the pose bones, each in
    its own rotation mode. Returns the segment motions (for the expected values)."""
    motion = segment_motions(truth, ops)
    rest(obj)
    for bone in obj.data.bones:
        seg = _segment_of_bone(truth, bone)
        t_self = motion[seg] if seg else np.eye(4)
        pseg = _segment_of_bone(truth, bone.parent) if bone.parent else None
        t_parent = motion[pseg] if pseg else np.eye(4)
        ml = np.array(bone.matrix_local)
        basis = np.linalg.inv(ml) @ np.linalg.inv(t_parent) @ t_self @ ml
        tol = 1e-5 * max(1.0, 1.0 / truth.unit)
        if np.linalg.norm(basis[:3, 3]) > tol:
            raise AssertionError(
                f"{bone.name}: the pose moves its head ({basis[:3, 3]}): it does not turn "
                f"about its joint centre"
            )
        q = Matrix(basis[:3, :3].tolist()).to_quaternion()
        pb = obj.pose.bones[bone.name]
        if pb.rotation_mode == "QUATERNION":
            pb.rotation_quaternion = q
        elif pb.rotation_mode == "AXIS_ANGLE":
            ax, ang = q.to_axis_angle()
            pb.rotation_axis_angle = (ang, *ax)
        else:
            pb.rotation_euler = q.to_euler(pb.rotation_mode)
    bpy.context.view_layer.update()
    # Check against Blender's own evaluation: every bone's head and tail where the segment
    # motion carries them (catches a wrong basis in any rotation mode).
    tol = 1e-4 / truth.unit
    for bone in obj.data.bones:
        seg = _segment_of_bone(truth, bone)
        if seg is None:
            continue
        pb = obj.pose.bones[bone.name]
        for got, rest_p in ((pb.head, bone.head_local), (pb.tail, bone.tail_local)):
            want = posed_point(truth, motion, seg, rest_p)
            if np.linalg.norm(np.array(got) - want) > tol:
                raise AssertionError(f"{bone.name}: posed at {tuple(got)}, wanted {want}")
    return motion


def posed_point(truth, motion, segment, p) -> np.ndarray:
    """A rest point (armature data space) carried by ``segment`` after the pose."""
    return (motion[segment] @ np.append(np.asarray(p, dtype=float), 1.0))[:3]


# --------------------------------------------------------------------------- loads, supports
def add_load(obj, truth, bone, point_data, kg, name="Load"):
    """An empty holding ``kg`` (``halfjoint_load_kg``) parented to ``bone`` at the rest point
    ``point_data`` (armature data space). Create it with the rig at rest."""
    ob = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(ob)
    ob.parent = obj
    ob.parent_type = "BONE"
    ob.parent_bone = bone
    ob.matrix_parent_inverse = Matrix.Identity(4)
    b = obj.data.bones[bone]
    tail = Matrix.Translation((0.0, b.length, 0.0))
    ob.matrix_basis = (
        tail.inverted() @ b.matrix_local.inverted() @ Matrix.Translation(Vector(point_data))
    )
    ob["halfjoint_load_kg"] = float(kg)
    return ob


def set_supports(obj, truth, sides=SIDES) -> list:
    names = []
    for pb in obj.pose.bones:
        if "halfjoint_support" in pb.keys():
            del pb["halfjoint_support"]
    for s in sides:
        name = truth.first_bone(f"foot.{s}", obj)
        obj.pose.bones[name]["halfjoint_support"] = 1
        names.append(name)
    return names


# --------------------------------------------------------------------------- expectations
def de_leva_points(truth, motion, loads=()) -> list:
    """(mass kg, world point m) of every de Leva segment of the canonical body after the
    pose, plus the loads [(segment, rest point data, kg)]."""
    pts = truth.points
    carried_by = {"head": "head", "trunk": "trunk"}
    out = []
    for seg, a, b, com, _pct in DE_LEVA:
        sides = [None] if seg in ("head", "trunk") else list(SIDES)
        for s in sides:
            key = seg if s is None else f"{seg}.{s}"
            ka, kb = (a, b) if s is None else (f"{a}.{s}", f"{b}.{s}")
            p = pts[ka] + com / 100.0 * (pts[kb] - pts[ka])
            mover = carried_by.get(seg, key)
            if mover not in motion:
                continue
            pw = truth.data_to_world @ posed_point(truth, motion, mover, p) * truth.unit
            out.append((MASS_SHARE[seg] * BODY_MASS, pw, key))
    for seg, p, kg in loads:
        pw = truth.data_to_world @ posed_point(truth, motion, seg, p) * truth.unit
        out.append((kg, pw, f"load@{seg}"))
    return out


def segment_subtree(seg) -> set:
    out = {seg}
    for child, parent in SEGMENT_PARENT.items():
        if parent == seg:
            out |= segment_subtree(child)
    return out


def expected_free_moment(truth, motion, segment, loads=()) -> np.ndarray:
    """Muscle moment (world, N m) at the joint of ``segment`` when nothing below it is
    supported: M = sum over the subtree of m g (c - o) x up (MODEL.md section 2,
    tau_m = -tau_load)."""
    below = segment_subtree(segment)
    o = truth.data_to_world @ posed_point(truth, motion, segment, truth.centres[segment])
    o = o * truth.unit
    up = np.array([0.0, 0.0, 1.0])
    m = np.zeros(3)
    for mass, p, key in de_leva_points(truth, motion, loads):
        owner = key[5:] if key.startswith("load@") else key
        if owner in below:
            m += mass * G * np.cross(p - o, up)
    return m


def expected_ankles_sagittal(truth, motion, loads=()) -> float:
    """Sum over both ankles of the plantarflexion moment (N m) needed to hold everything
    above the feet: sum of m g times the forward distance of its CoM from the ankles."""
    o = truth.data_to_world @ posed_point(truth, motion, "foot.L", truth.centres["foot.L"])
    o = o * truth.unit
    total = 0.0
    for mass, p, key in de_leva_points(truth, motion, loads):
        if key.startswith("foot."):
            continue
        total += mass * G * float((p - o) @ truth.forward)
    return total


# --------------------------------------------------------------------------- real rigs
def import_bvh(path, global_scale=0.01, **kw):
    """Blender's BVH importer; on 3.4 it opens with mode 'rU', refused by Python 3.11.

    Boxing_Toes.bvh is in centimetres (0.01). The CMU conversions (01_01.bvh) use the CMU
    unit, (1/0.45) inch = 0.056444 m: their figure is 25 units tall."""
    import addon_utils

    if not hasattr(bpy.types, "IMPORT_ANIM_OT_bvh"):
        addon_utils.enable("io_anim_bvh", default_set=True)
    real_open = builtins.open

    def open_no_u(file, mode="r", *a, **k):
        return real_open(file, mode.replace("U", ""), *a, **k)

    builtins.open = open_no_u
    try:
        bpy.ops.import_anim.bvh(filepath=path, global_scale=global_scale, **kw)
    finally:
        builtins.open = real_open
    return bpy.context.view_layer.objects.active


def truth_by_names(obj, names: dict, left, forward, up) -> Truth:
    """Ground truth for a rig we did not build: segment of each named bone (names: bone ->
    segment); unnamed bones take the segment of the nearest named ancestor when that is a
    hand, fingers, foot, toes or head (faces, fingers), else none."""
    bones = {}
    for b in obj.data.bones:
        if b.name in names:
            bones[b.name] = names[b.name]
            continue
        p, seg = b.parent, None
        while p is not None:
            if p.name in names:
                s = names[p.name]
                if s and s.split(".")[0] in ("hand", "fingers", "foot", "toes", "head"):
                    seg = s if s.split(".")[0] not in ("hand",) else "fingers." + s.split(".")[1]
                break
            p = p.parent
        bones[b.name] = seg
    t = Truth(
        bones=bones,
        centres={},
        hinges={},
        left=np.asarray(left, float),
        forward=np.asarray(forward, float),
        up=np.asarray(up, float),
    )
    for seg in set(v for v in bones.values() if v):
        name = t.first_bone(seg, obj)
        if name is not None:
            t.centres[seg] = np.array(obj.data.bones[name].head_local)
    mw = np.array(obj.matrix_world)[:3, :3]
    scale = np.linalg.norm(mw[:, 0])
    t.unit = float(scale)
    t.data_to_world = mw / scale
    return t
