"""Anatomical action of every half-joint, from geometry (bpy-free).

Per joint, the anatomical axes are those of the anatomical position (standing, arms down,
palms forward, feet forward) in the body frame of the body map (up U, forward F, left L;
s = +1 on the left, -1 on the right), carried into the rig's rest pose by the smallest
rotation that takes the segment's anatomical direction onto its rest direction (an arm
held out in a T-pose keeps "forward" as flexion and "up" as abduction). Each dof's axis
(armature rest space, any roll, any Euler order) goes to the nearest of the three axes,
with the physical sign: the action of d+ is the one a positive rotation about the dof
performs (right-hand rule).

Axes and actions of a positive rotation about them, anatomical position:

| joint | -L (sagittal) | s F (frontal) | s x bone (axial) |
|---|---|---|---|
| shoulder | flexion (horizontal adduction for an arm at rest out to the side) | abduction | internal rotation |
| elbow | flexion | passive | pronation |
| wrist | flexion | radial deviation | passive |
| hip | flexion | abduction | generic (no table row) |
| knee | extension | passive | passive |
| ankle | dorsiflexion | generic | generic |

Trunk and neck: +L flexion, F and U lateral bending and rotation (one action for both
sides). Passive dofs carry torque but no muscle group drives them (knee and elbow
ab/adduction, the clavicle's girdle joint, the body's global orientation at the pelvis, a
bone inside a segment such as a twist bone): no fatigue, no guard, no comfort weight.
Toes and fingers are their own joints (generic), never the ankle or the wrist.
"""

import numpy as np

from . import anatomical_rotation

PASSIVE = "passive"
GENERIC = "generic"
CONFIDENT = 0.9  # |cos| between a dof and its anatomical axis below which a note is made

# part -> [(neutral axis name, action of + rotation about it, action of -)] in the order
# sagittal, frontal, axial. Axis names: "-L", "+L", "sF", "F", "sA" (s x the segment's
# anatomical direction), "A".
_TABLE = {
    "upper_arm": [
        ("-L", "shoulder_flexion", "shoulder_extension"),
        ("sF", "shoulder_abduction", "shoulder_adduction"),
        ("sA", "shoulder_internal_rotation", "shoulder_external_rotation"),
    ],
    "forearm": [
        ("-L", "elbow_flexion", "elbow_extension"),
        ("sF", PASSIVE, PASSIVE),
        ("sA", "forearm_pronation", "forearm_supination"),
    ],
    "hand": [
        ("-L", "wrist_flexion", "wrist_extension"),
        ("sF", "wrist_radial_deviation", "wrist_ulnar_deviation"),
        ("sA", PASSIVE, PASSIVE),
    ],
    "thigh": [
        ("-L", "hip_flexion", "hip_extension"),
        ("sF", "hip_abduction", "hip_adduction"),
        ("sA", GENERIC, GENERIC),
    ],
    "shank": [
        ("+L", "knee_flexion", "knee_extension"),
        ("sF", PASSIVE, PASSIVE),
        ("sA", PASSIVE, PASSIVE),
    ],
    "foot": [
        ("-L", "ankle_dorsiflexion", "ankle_plantarflexion"),
        ("sF", GENERIC, GENERIC),
        ("sA", GENERIC, GENERIC),
    ],
    "spine": [
        ("+L", "trunk_flexion", "trunk_extension"),
        ("F", "trunk_lateral_bending", "trunk_lateral_bending"),
        ("A", "trunk_rotation", "trunk_rotation"),
    ],
    "neck": [
        ("+L", "neck_flexion", "neck_extension"),
        ("F", "neck_lateral_bending", "neck_lateral_bending"),
        ("A", "neck_rotation", "neck_rotation"),
    ],
}
_TABLE["head"] = _TABLE["neck"]
_ALL_GENERIC = [("-L", GENERIC, GENERIC), ("sF", GENERIC, GENERIC), ("sA", GENERIC, GENERIC)]
_TABLE["toes"] = _ALL_GENERIC
_TABLE["finger"] = _ALL_GENERIC
_TABLE["face"] = _ALL_GENERIC
# Reasons for parts whose every dof is passive.
PASSIVE_PARTS = {
    "pelvis": "the body's orientation (no muscle between the body and the world)",
    "hip_bone": "inside the pelvis",
    "clavicle": "shoulder girdle: no strength data (docs/STRENGTH.md)",
}


def anatomical_direction(part, frame, side):
    """Unit direction of a segment in the anatomical position (body frame)."""
    s = 1.0 if side != "R" else -1.0
    if part in ("spine", "neck", "head", "pelvis"):
        return frame.up
    if part in ("foot", "toes"):
        return frame.forward
    if part in ("clavicle", "hip_bone"):
        return s * frame.left
    return -frame.up


def _rotation_between(a, b):
    """Smallest rotation taking unit a onto unit b (3x3)."""
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-9:
        if c > 0:
            return np.eye(3)
        # Opposite: half a turn about any axis normal to a.
        n = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(n) < 1e-6:
            n = np.cross(a, [0.0, 1.0, 0.0])
        n = n / np.linalg.norm(n)
        return 2.0 * np.outer(n, n) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def anatomical_axes(part, frame, side, rest_direction):
    """[(axis unit vector, action +, action -)] of a part, carried into its rest pose."""
    rows = _TABLE.get(part)
    if rows is None:
        return None
    s = 1.0 if side != "R" else -1.0
    a0 = anatomical_direction(part, frame, side)
    vec = {"-L": -frame.left, "+L": frame.left, "sF": s * frame.forward, "F": frame.forward}
    vec["sA"] = s * a0
    vec["A"] = a0
    d = np.asarray(rest_direction, dtype=float)
    n = np.linalg.norm(d)
    r0 = _rotation_between(a0, d / n) if n > 1e-12 else np.eye(3)
    if part == "upper_arm" and n > 1e-12 and abs(float(d @ frame.left)) > 0.7 * n:
        # An arm at rest out to the side (T-pose, within 45 deg of the lateral axis): the
        # forward swing about the vertical is horizontal adduction, the table's own row.
        rows = [
            ("-L", "shoulder_horizontal_adduction", "shoulder_horizontal_abduction"),
            *rows[1:],
        ]
    return [(r0 @ vec[name], plus, minus) for name, plus, minus in rows]


def dof_actions(
    part, frame, side, rest_direction, dof_axes, first_of_segment=True, attached=False, helper=False
):
    """(per dof (action of d+, action of d-), notes) for a bone of ``part``.

    ``dof_axes``: unit axes in armature rest space. A bone that is not the first of its
    segment (a twist bone inside a thigh) or that hangs from a segment off the body's main
    paths (a breast, a helper) has passive dofs: it turns inside the segment, not at a
    joint. Fingers, toes and face bones stay generic (muscles move them; no data).
    """
    notes = []
    if helper:
        return [(PASSIVE, PASSIVE)] * len(dof_axes), ["passive: a control bone, not the body"]
    if part is None:
        return [(GENERIC, GENERIC)] * len(dof_axes), notes
    if part in PASSIVE_PARTS:
        return [(PASSIVE, PASSIVE)] * len(dof_axes), [f"passive: {PASSIVE_PARTS[part]}"]
    if attached and part not in ("finger", "toes", "face"):
        return [(PASSIVE, PASSIVE)] * len(dof_axes), ["passive: hangs from its segment"]
    if not first_of_segment:
        return [(PASSIVE, PASSIVE)] * len(dof_axes), ["passive: turns inside its segment"]
    axes = anatomical_axes(part, frame, side, rest_direction)
    if axes is None:
        return [(GENERIC, GENERIC)] * len(dof_axes), notes
    # Each dof takes the nearest anatomical axis, the best-aligned pairs first, one dof per
    # axis (two dofs of a ball joint never both become flexion).
    cos = np.array([[float(np.asarray(a, dtype=float) @ e) for e, _, _ in axes] for a in dof_axes])
    choice = {}
    free_axes = set(range(len(axes)))
    for k, j in sorted(
        ((k, j) for k in range(len(dof_axes)) for j in range(len(axes))),
        key=lambda kj: -abs(cos[kj]),
    ):
        if k in choice or j not in free_axes:
            continue
        choice[k] = j
        free_axes.discard(j)
    out = []
    for k in range(len(dof_axes)):
        j = choice.get(k, int(np.argmax(np.abs(cos[k]))))
        _, plus, minus = axes[j]
        out.append((plus, minus) if cos[k, j] > 0 else (minus, plus))
        if abs(cos[k, j]) < CONFIDENT:
            deg = float(np.degrees(np.arccos(min(1.0, abs(cos[k, j])))))
            notes.append(f"dof {k} is {deg:.0f} deg off its anatomical axis ({out[-1][0]})")
    return out, notes


# Parts whose three rotation dofs become the anatomical axes (ball_joint_dofs): the joints
# with strength rows. Toes, fingers, face and passive parts keep the rig's own channels.
ANATOMICAL_PARTS = (
    "upper_arm",
    "forearm",
    "hand",
    "thigh",
    "shank",
    "foot",
    "spine",
    "neck",
    "head",
)
# Joints whose parent is the trunk or the pelvis (upright in the body frame): their sagittal
# axis is the body's own. The others carry it with their segment from the anatomical
# position (an elbow of a T-pose rig, palms forward, flexes about the vertical).
PROXIMAL_PARTS = ("upper_arm", "thigh", "spine", "neck", "head")
LETTERS = ("X", "Y", "Z")
# Ball joints whose torques are read on the swing-carried frame (docs/MODEL.md 1.1,
# native swing_twist.hpp) instead of on their dofs' axes: any three-axis sequence has a
# gimbal lock, and only the shoulder's lies within its range of motion (the arm out to the
# side for this sequence; the arm hanging, or forward, for the others). The swing frame's
# only singular direction is straight opposite the hanging arm (overhead). The hip's lock
# (thigh along the lateral axis, 90 deg of abduction) and the trunk's (90 deg of lateral
# bending) are out of their range.
TORQUE_FRAME_PARTS = ("upper_arm",)
# |a3 x a1| below which the bone lies along its sagittal axis at rest (a T-pose arm, within
# 30 deg): the floating axis is then the joint's frontal axis, the axial one normal to it.
# (Taking the floating axis normal to a bone that nearly lies along a1 would turn it with
# the bone's slightest forward lean: a T-pose arm 10 deg forward would have a vertical one
# and carry its weight on no dof.)
PARALLEL = 0.5
# Elbows and knees are hinges: the plane of their rest bend (real rigs bend them a few
# degrees) gives the flexion axis when the bend is at least this (radians, 2 deg).
HINGE_PARTS = ("forearm", "shank")
MIN_BEND = 0.035


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def ball_joint_dofs(
    part,
    frame,
    side,
    rest_direction,
    bone_axes,
    first_of_segment=True,
    attached=False,
    helper=False,
    parent_direction=None,
):
    """Anatomical dofs of a bone with three rotation dofs, or None (it keeps its channels).

    The joint coordinate system of core/anatomical_rotation.py: a1 the sagittal axis
    (table's first row; the body's for PROXIMAL_PARTS, carried with the segment for the
    others), a3 the bone's rest direction (the table's axial sense), a2 normal to both
    (the table's frontal sense; the frontal axis itself when the bone lies along a1).
    ``bone_axes``: the bone's local X, Y, Z in armature rest space. Returns a dict:
    ``axes`` (3 unit vectors, armature rest space, outermost first), ``frame`` (a
    DofFrame, bone rest frame), ``letters`` (the bone channel nearest each axis, one each:
    the name the dof is shown and overridden by; each dof points along its channel),
    ``cos`` (|cos| to that channel), ``actions`` [(action d+, action d-)], ``notes`` and
    ``torque_frame``: for TORQUE_FRAME_PARTS (neutral direction, three axes), armature rest
    space, the native Skeleton.set_torque_frame's arguments; else None.
    ``parent_direction``: the parent bone's rest direction; an elbow or knee bent at rest
    flexes about the normal of that bend (HINGE_PARTS).
    """
    if helper or attached or not first_of_segment or part not in ANATOMICAL_PARTS:
        return None
    rows = _TABLE.get(part)
    d = np.asarray(rest_direction, dtype=float)
    if rows is None or np.linalg.norm(d) < 1e-12:
        return None
    s = 1.0 if side != "R" else -1.0
    a0 = anatomical_direction(part, frame, side)
    vec = {"-L": -frame.left, "+L": frame.left, "sF": s * frame.forward, "F": frame.forward}
    vec["sA"], vec["A"] = s * a0, a0
    d = d / np.linalg.norm(d)
    r0 = _rotation_between(a0, d)
    sag = vec[rows[0][0]] if part in PROXIMAL_PARTS else r0 @ vec[rows[0][0]]
    fro = r0 @ vec[rows[1][0]]
    ax = (s if rows[2][0] == "sA" else 1.0) * d  # r0 carries a0 onto d exactly
    a1 = _unit(sag)
    notes = []
    if part in HINGE_PARTS and parent_direction is not None:
        hinge = np.cross(_unit(parent_direction), d)
        if np.linalg.norm(hinge) > np.sin(MIN_BEND):
            hinge = _unit(hinge)
            a1 = hinge if float(hinge @ a1) >= 0.0 else -hinge
    n = np.cross(ax, a1)
    if np.linalg.norm(n) > PARALLEL:
        a2 = _unit(n)
        if float(a2 @ fro) < 0.0:
            a2 = -a2
    else:
        a2 = _unit(fro - a1 * float(a1 @ fro))
        if abs(float(a2 @ ax)) > 1e-6:
            off = float(np.degrees(np.arcsin(min(1.0, abs(float(a2 @ ax))))))
            notes.append(
                f"axial dof {off:.1f} deg off the bone (the bone lies within 30 deg of its "
                f"sagittal axis at rest)"
            )
    m3 = np.cross(a1, a2)
    t2 = 1.0
    if float(m3 @ ax) < 0.0:  # keep M a rotation and the rest abduction within +-90 deg
        a2, m3, t2 = -a2, -m3, -1.0
    theta = float(np.arctan2(float(np.cross(m3, ax) @ a2), float(m3 @ ax)))
    a3 = np.cos(theta) * m3 + np.sin(theta) * np.cross(a2, m3)
    canonical, table_sense = [a1, a2, a3], [1.0, t2, 1.0]
    bx = [_unit(a) for a in bone_axes]
    cos = np.array([[float(e @ b) for b in bx] for e in canonical])
    # Best-aligned pairs first; on a tie (a T-pose arm lies along its sagittal axis) the
    # bone's own long axis names the axial dof.
    letter_of, used = {}, set()
    pairs = ((k, j) for k in range(3) for j in range(3))
    for k, j in sorted(pairs, key=lambda kj: (-round(abs(cos[kj]), 9), -kj[0])):
        if k in letter_of or j in used:
            continue
        letter_of[k] = j
        used.add(j)
    axes, letters, actions, cosines, signs = [], [], [], [], []
    for k, (_, plus, minus) in enumerate(rows):
        j = letter_of[k]
        sign = 1.0 if cos[k, j] >= 0.0 else -1.0
        signs.append(sign)
        axes.append(sign * canonical[k])
        letters.append(LETTERS[j])
        actions.append((plus, minus) if sign * table_sense[k] > 0 else (minus, plus))
        cosines.append(abs(float(cos[k, j])))
        if cosines[-1] < CONFIDENT:
            deg = float(np.degrees(np.arccos(min(1.0, cosines[-1]))))
            what = ("sagittal", "frontal", "axial")[k]
            notes.append(
                f"dof {LETTERS[j]} turns about the {what} axis, {deg:.0f} deg off the bone's "
                f"{LETTERS[j]} (its limit is not used)"
            )
    b = np.column_stack(bx)  # bone rest frame -> armature
    m_local = b.T @ np.column_stack([a1, a2, m3])
    dof_frame = anatomical_rotation.DofFrame(
        m=tuple(tuple(float(x) for x in row) for row in m_local),
        theta=theta,
        sign=tuple(signs),
    )
    torque_frame = None
    if part in TORQUE_FRAME_PARTS:
        # The frame in the anatomical position (arm hanging): the axis of each dof's table
        # row, signed like the dof's actions (a positive torque on it is actions[k][0]).
        senses = [sg * ts for sg, ts in zip(signs, table_sense, strict=True)]
        torque_frame = (
            tuple(float(x) for x in a0),
            tuple(
                tuple(float(x) for x in sense * vec[name])
                for sense, (name, _, _) in zip(senses, rows, strict=True)
            ),
        )
    return {
        "torque_frame": torque_frame,
        "axes": [tuple(float(x) for x in a) for a in axes],
        "frame": dof_frame,
        "letters": letters,
        "cos": cosines,
        "actions": actions,
        "notes": notes,
    }
