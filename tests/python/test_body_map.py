"""The body map and the anatomical actions, on synthetic skeletons (plain Python, no bpy).

Every skeleton is one standing figure (1.75 m, arms in a T-pose or hanging) expressed in
several conventions, facings, up axes and scales. The expected answers come from the
figure's own geometry: which bone runs from the hip joint to the knee, where the toes
point, and where a bone's tip goes when it turns about a dof (right-hand rule) — never from
names or from what the code returns.
"""

import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "addon"))

from halfjoint_fatigue.core import anthropometry, body_map, joint_actions  # noqa: E402

# Joint positions of the canonical figure, facing -Y, Z up, metres (left = +X).
J = {
    "pelvis": (0, 0, 0.95),
    "spine1": (0, 0, 1.10),
    "chest": (0, 0, 1.30),
    "neck": (0, 0, 1.45),
    "skull": (0, 0, 1.58),
    "top": (0, 0, 1.75),
}
for s, x in (("L", 1), ("R", -1)):
    J[f"hip.{s}"] = (0.09 * x, 0, 0.92)
    J[f"knee.{s}"] = (0.09 * x, -0.01, 0.50)
    J[f"ankle.{s}"] = (0.09 * x, 0, 0.08)
    J[f"ball.{s}"] = (0.09 * x, -0.14, 0.02)
    J[f"toe.{s}"] = (0.09 * x, -0.20, 0.02)
    J[f"sc.{s}"] = (0.03 * x, -0.02, 1.42)
    J[f"shoulder.{s}"] = (0.19 * x, 0, 1.42)
    J[f"elbow.{s}"] = (0.47 * x, 0, 1.42)
    J[f"wrist.{s}"] = (0.73 * x, 0, 1.42)
    J[f"knuckle.{s}"] = (0.82 * x, 0, 1.42)
    J[f"tip.{s}"] = (0.90 * x, 0, 1.42)
    J[f"thumb.{s}"] = (0.78 * x, -0.04, 1.40)

# (name template, parent template, from joint, to joint, true part) -- CMU-like naming
CMU = [
    ("Hips", None, "pelvis", "spine1", "pelvis"),
    ("LowerBack", "Hips", "spine1", "chest", "spine"),
    ("Spine1", "LowerBack", "chest", "neck", "spine"),
    ("Neck", "Spine1", "neck", "skull", "neck"),
    ("Head", "Neck", "skull", "top", "head"),
]
for s, w in (("L", "Left"), ("R", "Right")):
    CMU += [
        (f"{s}HipJoint", "Hips", "pelvis", f"hip.{s}", "hip_bone"),
        (f"{w}UpLeg", f"{s}HipJoint", f"hip.{s}", f"knee.{s}", "thigh"),
        (f"{w}Leg", f"{w}UpLeg", f"knee.{s}", f"ankle.{s}", "shank"),
        (f"{w}Foot", f"{w}Leg", f"ankle.{s}", f"ball.{s}", "foot"),
        (f"{w}ToeBase", f"{w}Foot", f"ball.{s}", f"toe.{s}", "toes"),
        (f"{w}Shoulder", "Spine1", f"sc.{s}", f"shoulder.{s}", "clavicle"),
        (f"{w}Arm", f"{w}Shoulder", f"shoulder.{s}", f"elbow.{s}", "upper_arm"),
        (f"{w}ForeArm", f"{w}Arm", f"elbow.{s}", f"wrist.{s}", "forearm"),
        (f"{w}Hand", f"{w}ForeArm", f"wrist.{s}", f"knuckle.{s}", "hand"),
        (f"{w}Fingers", f"{w}Hand", f"knuckle.{s}", f"tip.{s}", "finger"),
        (f"{w}Thumb", f"{w}Hand", f"wrist.{s}", f"thumb.{s}", "finger"),
    ]


def _rename(bones, style):
    """Same bones, other names: 'cmu', 'plain' (Bone, Bone.001 ... structure alone)."""
    if style == "cmu":
        return bones
    names = {b[0]: ("Bone" if k == 0 else f"Bone.{k:03d}") for k, b in enumerate(bones)}
    return [(names[n], names.get(p), a, b, part) for n, p, a, b, part in bones]


def _rot(axis, deg):
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    t = math.radians(deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k


# Figure placements: (rotation applied to the whole figure, scale).
PLACEMENTS = {
    "facing -Y": (np.eye(3), 1.0),
    "facing +Y": (_rot((0, 0, 1), 180), 1.0),
    "facing +X": (_rot((0, 0, 1), 90), 1.0),
    "Y-up": (_rot((1, 0, 0), -90), 1.0),  # Z-up figure laid into a Y-up frame
    "cm": (np.eye(3), 100.0),
}


def _figure(style="cmu", placement="facing -Y"):
    rot, scale = PLACEMENTS[placement]
    raw = _rename(CMU, style)
    index = {n: i for i, (n, *_r) in enumerate(raw)}
    bones, truth = [], []
    for name, parent, a, b, part in raw:
        head = scale * rot @ np.asarray(J[a], dtype=float)
        tail = scale * rot @ np.asarray(J[b], dtype=float)
        bones.append(
            body_map.RestBone(name, index[parent] if parent else -1, tuple(head), tuple(tail))
        )
        side = "L" if ".L" in a or ".L" in b else ("R" if ".R" in a or ".R" in b else None)
        truth.append((part, side))
    gravity = rot @ np.array([0.0, 0.0, -9.81])
    return bones, truth, gravity, rot


@pytest.mark.parametrize("placement", list(PLACEMENTS))
@pytest.mark.parametrize("style", ["cmu", "plain"])
def test_parts_and_sides_come_from_the_structure(style, placement):
    bones, truth, gravity, rot = _figure(style, placement)
    bm = body_map.build_body_map(bones, gravity=gravity)
    assert bm.humanoid
    got = [
        (p.part, p.side if p.part not in ("pelvis", "spine", "neck", "head") else None)
        for p in bm.bones
    ]
    assert got == truth
    assert bm.missing == []
    np.testing.assert_allclose(bm.frame.up, rot @ (0, 0, 1), atol=1e-9)
    np.testing.assert_allclose(bm.frame.forward, rot @ (0, -1, 0), atol=1e-9)


@pytest.mark.parametrize("placement", list(PLACEMENTS))
def test_every_segment_has_its_de_leva_mass(placement):
    bones, truth, gravity, _ = _figure("plain", placement)
    bm = body_map.build_body_map(bones, gravity=gravity)
    ins = [anthropometry.BoneIn(b.name, b.parent, b.head, b.tail) for b in bones]
    m = anthropometry.map_masses(ins, bm, 75.0, "male")
    assert m.total_mass == pytest.approx(75.0, rel=1e-9)
    for bm_bone, (part, _side) in zip(m.bones, truth, strict=True):
        if part in ("thigh", "shank", "foot", "upper_arm", "forearm", "hand", "head"):
            assert bm_bone.mass == pytest.approx(
                75.0 * anthropometry.DE_LEVA[part][0] / 99.98, rel=1e-3
            )
    assert m.unmapped == []


def _tip_motion(axis, direction):
    """Where a bone's tip goes when it turns by a small + angle about ``axis``."""
    return np.cross(axis, direction)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("placement", ["facing -Y", "facing +X", "Y-up"])
def test_actions_follow_the_motion_whatever_the_axes(seed, placement):
    """Random orthonormal dof frames (any roll, any order): each dof's + action is what a +
    rotation about it does to the tip, judged in the figure's own frame."""
    bones, truth, gravity, rot = _figure("cmu", placement)
    bm = body_map.build_body_map(bones, gravity=gravity)
    up, fwd, left = rot @ (0, 0, 1), rot @ (0, -1, 0), rot @ (1, 0, 0)
    rng = np.random.default_rng(seed)
    by_part = {(p, s): i for i, (p, s) in enumerate(truth)}
    for (part, side), i in by_part.items():
        if part not in ("thigh", "shank", "foot", "upper_arm", "forearm"):
            continue
        b = bones[i]
        d = np.subtract(b.tail, b.head)
        d /= np.linalg.norm(d)
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        axes = [q[:, k] for k in range(3)]
        pairs, _ = joint_actions.dof_actions(part, bm.frame, side, d, axes)
        s = 1.0 if side == "L" else -1.0
        for a, (plus, minus) in zip(axes, pairs, strict=True):
            v = _tip_motion(a, d)
            if part == "thigh" and plus in ("hip_flexion", "hip_extension"):
                # Thigh hangs down: flexion swings the knee forward.
                assert (v @ fwd > 0) == (plus == "hip_flexion")
            if part == "shank" and plus in ("knee_flexion", "knee_extension"):
                assert (v @ fwd < 0) == (plus == "knee_flexion")  # the foot goes back
            if part == "foot" and plus in ("ankle_dorsiflexion", "ankle_plantarflexion"):
                assert (v @ up > 0) == (plus == "ankle_dorsiflexion")  # the toes go up
            if part == "upper_arm" and plus in ("shoulder_abduction", "shoulder_adduction"):
                # T-pose: abduction raises the arm further.
                assert (v @ up > 0) == (plus == "shoulder_abduction")
            if part == "thigh" and plus in ("hip_abduction", "hip_adduction"):
                assert (v @ (s * left) > 0) == (plus == "hip_abduction")
            if part == "upper_arm" and plus.startswith("shoulder_horizontal"):
                # From a T-pose the arm swings forward in horizontal adduction.
                assert (v @ fwd > 0) == (plus == "shoulder_horizontal_adduction")
            assert part != "upper_arm" or plus not in ("shoulder_flexion", "shoulder_extension")


def test_knee_and_elbow_ab_adduction_are_passive():
    bones, truth, gravity, rot = _figure()
    bm = body_map.build_body_map(bones, gravity=gravity)
    fwd = rot @ (0, -1, 0)
    for part, i in ((p, k) for k, (p, s) in enumerate(truth) if s == "L"):
        if part not in ("shank", "forearm"):
            continue
        b = bones[i]
        d = np.subtract(b.tail, b.head)
        d /= np.linalg.norm(d)
        # The frontal-plane axis of the hanging shank is forward; of the T-pose forearm too.
        pairs, _ = joint_actions.dof_actions(part, bm.frame, "L", d, [fwd])
        assert pairs == [("passive", "passive")]


def test_a_one_armed_rig_maps_what_is_there_and_lists_what_is_not():
    bones, truth, gravity, _ = _figure()
    keep = [
        k
        for k, (_p, s) in enumerate(truth)
        if not (s == "R" and _p in ("clavicle", "upper_arm", "forearm", "hand", "finger"))
    ]
    remap = {k: n for n, k in enumerate(keep)}
    cut = [
        body_map.RestBone(
            bones[k].name, remap.get(bones[k].parent, -1), bones[k].head, bones[k].tail
        )
        for k in keep
    ]
    bm = body_map.build_body_map(cut, gravity=gravity)
    assert {"upper_arm.R", "forearm.R", "hand.R"} <= set(bm.missing)
    assert "upper_arm.L" not in bm.missing and "thigh.R" not in bm.missing
    ins = [anthropometry.BoneIn(b.name, b.parent, b.head, b.tail) for b in cut]
    m = anthropometry.map_masses(ins, bm, 75.0)
    thigh_r = [b for b, k in zip(m.bones, keep, strict=True) if truth[k] == ("thigh", "R")]
    assert thigh_r[0].mass > 10.0
