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
        for a, (plus, _minus) in zip(axes, pairs, strict=True):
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


# ---- the map stored on the armature (core/body_map_overrides.py) ------------------------

from halfjoint_fatigue.core import body_map_overrides  # noqa: E402

G = 9.81


def _com_point(bone, frac):
    h, t = np.asarray(bone.head), np.asarray(bone.tail)
    return h + frac * (t - h)


def _centre(bone, bm):
    """Where mass mapping ``bm`` puts ``bone``'s centre of mass: its rest point, else its
    fraction along the bone."""
    if bm.com_point is not None:
        return np.asarray(bm.com_point)
    return _com_point(bone, bm.com)


def _with_helper_thigh():
    """The canonical figure plus a deforming helper beside the left thigh (hip to knee,
    hanging from the pelvis, a leaf): the structure keeps LeftUpLeg as the thigh."""
    bones, _truth, gravity, _rot = _figure("cmu")
    pelvis = next(i for i, b in enumerate(bones) if b.name == "Hips")
    off = np.array([0.02, 0.0, 0.0])
    bones.append(
        body_map.RestBone(
            "ThighHelper.L",
            pelvis,
            tuple(np.asarray(J["hip.L"]) + off),
            tuple(np.asarray(J["knee.L"]) + off),
        )
    )
    return bones, gravity


def test_a_stored_field_moves_the_segment_mass_and_its_moment():
    bones, gravity = _with_helper_thigh()
    bm = body_map.build_body_map(bones, gravity=gravity)
    auto = body_map_overrides.detected(bm, bones)
    assert auto["thigh_L"] == "LeftUpLeg" and auto["pelvis"] == "Hips"
    edited = body_map_overrides.apply(bm, bones, {"thigh_L": "ThighHelper.L"})
    m0 = anthropometry.map_masses(bones, bm, 80.0)
    m1 = anthropometry.map_masses(bones, edited, 80.0)
    by0 = {b.name: b for b in m0.bones}
    by1 = {b.name: b for b in m1.bones}
    thigh = 80.0 * 0.1416  # de Leva male thigh
    assert by0["LeftUpLeg"].mass == pytest.approx(thigh) and by0["ThighHelper.L"].mass == 0.0
    assert by1["ThighHelper.L"].mass == pytest.approx(thigh) and by1["LeftUpLeg"].mass == 0.0
    assert m1.total_mass == pytest.approx(m0.total_mass, rel=1e-12)
    assert "thigh.L" not in m1.missing_segments
    # The thigh's weight now hangs at 40.95 % of the helper (hip -> knee): its moment about
    # the hip joint is the helper's centre of mass times the weight.
    helper = bones[-1]
    c = _com_point(helper, by1["ThighHelper.L"].com)
    expect = _com_point(helper, 0.4095)
    np.testing.assert_allclose(c, expect, atol=1e-12)
    hip = np.asarray(J["hip.L"])
    moment = np.cross(c - hip, thigh * np.array([0, 0, -G]))
    np.testing.assert_allclose(moment, np.cross(expect - hip, [0, 0, -thigh * G]), atol=1e-9)


def test_a_cleared_field_leaves_the_segment_out_and_lists_it():
    bones, _truth, gravity, _rot = _figure("cmu")
    bm = body_map.build_body_map(bones, gravity=gravity)
    edited = body_map_overrides.apply(bm, bones, {"hand_R": ""})
    m = anthropometry.map_masses(bones, edited, 80.0)
    assert "hand.R" in m.missing_segments
    assert m.total_mass == pytest.approx(80.0 * (1 - 0.0061 / 0.99995), rel=1e-3)
    by = {b.name: b for b in m.bones}
    assert by["RightHand"].mass == 0.0 and "left out" in by["RightHand"].note


def test_stored_trunk_is_the_chain_from_pelvis_to_chest():
    bones, _truth, gravity, _rot = _figure("cmu")
    bm = body_map.build_body_map(bones, gravity=gravity)
    edited = body_map_overrides.apply(bm, bones, {"chest": "LowerBack"})
    names = [bones[i].name for i in edited.spine]
    assert names == ["Hips", "LowerBack"]
    m = anthropometry.map_masses(bones, edited, 80.0)
    by = {b.name: b for b in m.bones}
    # Two trunk bones: lower + mid trunk on the pelvis, upper trunk on the chest.
    assert by["Hips"].mass == pytest.approx(80.0 * (0.1117 + 0.1633) / 0.99995, rel=1e-3)
    assert by["LowerBack"].mass == pytest.approx(80.0 * 0.1596 / 0.99995, rel=1e-3)
    assert by["Spine1"].mass == 0.0
    with pytest.raises(ValueError, match="'LeftUpLeg' does not hang below pelvis bone 'LowerBack'"):
        body_map_overrides.apply(bm, bones, {"chest": "LeftUpLeg", "pelvis": "LowerBack"})


def test_a_stale_field_names_the_segment_and_the_bone():
    bones, _truth, gravity, _rot = _figure("cmu")
    bm = body_map.build_body_map(bones, gravity=gravity)
    with pytest.raises(body_map_overrides.StaleMapError) as err:
        body_map_overrides.apply(bm, bones, {"thigh_L": "LeftUpLeg_old"}, armature="Rig")
    msg = str(err.value)
    assert "thigh.L is bone 'LeftUpLeg_old'" in msg and "armature 'Rig'" in msg
    with pytest.raises(ValueError, match="two segments: thigh.L and shank.L"):
        body_map_overrides.apply(bm, bones, {"thigh_L": "LeftLeg", "shank_L": "LeftLeg"})


def _cmu_imported_hand(blender5=False):
    """The figure with CMU's hand as Blender's BVH import makes it (01_01.bvh): the finger
    base and the thumb start at the hand's head (BVH offset 0), and the zero-length hand
    bone got its parent's offset as its length (tail = wrist + elbow-to-wrist); Blender
    5.x's importer makes it a 5.6 mm bone across the forearm instead (``blender5``)."""
    bones, _truth, gravity, _rot = _figure("cmu")
    out = []
    for b in bones:
        if b.name.endswith("Fingers") or b.name.endswith("Thumb"):
            continue  # rebuilt below, under the hand
        out.append(b)
    idx = {b.name: i for i, b in enumerate(out)}
    for s, w in (("L", "Left"), ("R", "Right")):
        wrist, elbow = np.asarray(J[f"wrist.{s}"]), np.asarray(J[f"elbow.{s}"])
        h = idx[f"{w}Hand"]
        bone = wrist - elbow
        if blender5:
            bone = 0.0056 * np.array([0.0, -1.0, 0.0])  # across the forearm (along +-X)
        out[h] = body_map.RestBone(out[h].name, out[h].parent, tuple(wrist), tuple(wrist + bone))
        base = len(out)
        out += [
            body_map.RestBone(f"{w}FingerBase", h, tuple(wrist), J[f"knuckle.{s}"]),
            body_map.RestBone(f"{w}Fingers", base, J[f"knuckle.{s}"], J[f"tip.{s}"]),
            body_map.RestBone(f"{w}Thumb", h, tuple(wrist), J[f"thumb.{s}"]),
        ]
    return out, gravity


@pytest.mark.parametrize("blender5", [False, True])
@pytest.mark.parametrize("sex", ["male", "female"])
def test_an_imported_zero_length_hand_has_de_levas_centre_of_mass(sex, blender5):
    bones, gravity = _cmu_imported_hand(blender5)
    bm = body_map.build_body_map(bones, gravity=gravity)
    m = anthropometry.map_masses(bones, bm, 80.0, sex)
    by = {b.name: b for b in m.bones}
    i = next(k for k, b in enumerate(bones) if b.name == "LeftHand")
    assert bm.bones[i].part == "hand"
    wrist, elbow = np.asarray(J["wrist.L"]), np.asarray(J["elbow.L"])
    forearm = np.linalg.norm(wrist - elbow)  # 0.26 m
    # de Leva: hand (wrist -> MET3) 86.2 / 78.0 mm over forearm 268.9 / 264.3 mm; CoM at
    # 79.00 / 74.74 % of the hand from the wrist.
    hand_len = forearm * (0.0862 / 0.2689 if sex == "male" else 0.0780 / 0.2643)
    frac = 0.79 if sex == "male" else 0.7474
    c = _centre(bones[i], by["LeftHand"])
    expect = wrist + frac * hand_len * (wrist - elbow) / forearm
    np.testing.assert_allclose(c, expect, atol=1e-12)
    assert np.linalg.norm(c - wrist) == pytest.approx(frac * hand_len)  # ~0.066 m, not 0.21
    assert "not the hand" in by["LeftHand"].note
    # The arm's statics about the shoulder (arm held out level): with the hand's weight at
    # de Leva's place, the moment is what a hand calculation gives.
    sh = np.asarray(J["shoulder.L"])
    g = np.array([0.0, 0.0, -G])
    got = sum(
        np.cross(_centre(bones[k], by[bones[k].name]) - sh, by[bones[k].name].mass * g)
        for k in range(len(bones))
        if bones[k].name.startswith(
            ("LeftArm", "LeftForeArm", "LeftHand", "LeftFinger", "LeftThumb")
        )
    )
    col = 0 if sex == "male" else 1
    total = anthropometry._column_total(col) / 100.0
    m_ua, m_fa, m_h = (
        80.0 * anthropometry.DE_LEVA[s][col] / 100.0 / total
        for s in ("upper_arm", "forearm", "hand")
    )
    c_ua = anthropometry.DE_LEVA["upper_arm"][2 + col] / 100.0
    c_fa = anthropometry.DE_LEVA["forearm"][2 + col] / 100.0
    ua_len = np.linalg.norm(np.asarray(J["elbow.L"]) - sh)
    arm = (
        m_ua * c_ua * ua_len
        + m_fa * (ua_len + c_fa * forearm)
        + m_h * (ua_len + forearm + frac * hand_len)
    )
    # arm along +X, weight along -Z: moment (r x F) about -Y... |M| = G * sum m_i x_i
    assert np.linalg.norm(got) == pytest.approx(G * arm, rel=1e-12)


def test_a_hand_bone_of_hand_length_keeps_its_own_centre_of_mass():
    bones, _truth, gravity, _rot = _figure("cmu")
    bm = body_map.build_body_map(bones, gravity=gravity)
    m = anthropometry.map_masses(bones, bm, 80.0)
    by = {b.name: b for b in m.bones}
    assert by["LeftHand"].com == pytest.approx(0.79)  # wrist -> knuckle: 0.09 m, a hand


def _partial(drop=(), extra=False):
    """The canonical figure without the bones named in ``drop`` (and their children), with
    a third arm on the chest when ``extra``."""
    bones, _truth, gravity, _rot = _figure("cmu")
    keep, out, new_index = set(), [], {}
    for i, b in enumerate(bones):
        gone = any(k in b.name for k in drop) or (b.parent >= 0 and b.parent not in keep)
        if gone:
            continue
        keep.add(i)
        new_index[i] = len(out)
        out.append(body_map.RestBone(b.name, new_index.get(b.parent, -1), b.head, b.tail))
    if extra:
        chest = next(i for i, b in enumerate(out) if b.name == "Spine1")
        n = len(out)
        out += [
            body_map.RestBone("ExtraArm", chest, (0.0, -0.05, 1.30), (0.0, -0.33, 1.30)),
            body_map.RestBone("ExtraForeArm", n, (0.0, -0.33, 1.30), (0.0, -0.60, 1.30)),
        ]
    return out, gravity


@pytest.mark.parametrize(
    "drop, extra, absent",
    [
        (("RightShoulder",), False, ["upper_arm.R", "forearm.R", "hand.R"]),
        (("HipJoint",), False, [f"{p}.{s}" for s in "LR" for p in ("thigh", "shank", "foot")]),
        ((), True, []),
        (
            ("RightShoulder", "LHipJoint"),
            False,
            ["upper_arm.R", "forearm.R", "hand.R", "thigh.L", "shank.L", "foot.L"],
        ),
    ],
    ids=["one arm", "no legs", "extra limb", "one arm one leg"],
)
def test_partial_rigs_map_what_is_there_and_list_what_is_not(drop, extra, absent):
    bones, gravity = _partial(drop, extra)
    bm = body_map.build_body_map(bones, gravity=gravity)
    assert sorted(bm.missing) == sorted(absent)
    m = anthropometry.map_masses(bones, bm, 80.0)
    # No silent zero: every bone that carries a segment has a mass, and the mass present is
    # de Leva's share of the segments present.
    for b in m.bones:
        if b.role == "primary":
            assert b.mass > 0.0, b.name
    want = {"LeftArm": "upper_arm", "LeftForeArm": "forearm", "LeftHand": "hand"}
    by = {b.name: b for b in m.bones}
    for name, seg in want.items():
        assert by[name].segment == seg and by[name].mass == pytest.approx(
            80.0 * anthropometry.DE_LEVA[seg][0] / anthropometry._column_total(0)
        )
    lost = sum(anthropometry.DE_LEVA[s.split(".")[0]][0] for s in absent)
    assert m.total_mass == pytest.approx(
        80.0 * (1 - lost / anthropometry._column_total(0)), rel=1e-9
    )
    if extra:
        assert by["ExtraArm"].mass == 0.0 and by["ExtraArm"].role != "primary"


@pytest.mark.parametrize("sex", ["male", "female"])
def test_a_hand_split_over_palm_bones_has_de_levas_centre_of_mass_on_the_wrist_bone(sex):
    """Rigify's layout: the hand bone runs from the wrist to mid-palm (tilted 10 degrees down
    from the forearm), two palm bones branch off along it to the knuckles, the fingers
    hang from them. The whole hand's mass goes on the hand bone at de Leva's point: 79.00 /
    74.74 % of his hand length (86.2 / 268.9, 78.0 / 264.3 of this forearm) from the wrist,
    along the hand bone; the palms, fingers and thumb weigh 0."""
    bones, _truth, gravity, _rot = _figure("cmu")
    idx = {b.name: i for i, b in enumerate(bones)}
    wrist, elbow = np.asarray(J["wrist.L"]), np.asarray(J["elbow.L"])
    knuckle = np.asarray(J["knuckle.L"])
    tilt = np.radians(10.0)
    u = np.array([np.cos(tilt), 0.0, -np.sin(tilt)])  # the figure's left arm points along +X
    h = idx["LeftHand"]
    bones[h] = body_map.RestBone(
        "LeftHand", bones[h].parent, tuple(wrist), tuple(wrist + 0.054 * u)
    )
    palm_from = wrist + 0.3 * (knuckle - wrist)
    f = idx["LeftFingers"]
    palms = []
    for k, dy in enumerate((-0.01, 0.01)):
        palms.append(len(bones))
        bones.append(
            body_map.RestBone(
                f"LeftPalm{k}", h, tuple(palm_from + (0, dy, 0)), tuple(knuckle + (0, dy, 0))
            )
        )
    bones[f] = body_map.RestBone("LeftFingers", palms[0], J["knuckle.L"], J["tip.L"])
    bm = body_map.build_body_map(bones, gravity=gravity)
    assert bm.bones[h].part == "hand"
    m = anthropometry.map_masses(bones, bm, 80.0, sex)
    by = {b.name: b for b in m.bones}
    col = 0 if sex == "male" else 1
    forearm = np.linalg.norm(wrist - elbow)
    hand_len = forearm * (0.0862 / 0.2689, 0.0780 / 0.2643)[col]
    frac = (0.79, 0.7474)[col]
    total = anthropometry._column_total(col) / 100.0
    hand = by["LeftHand"]
    assert hand.mass == pytest.approx(80.0 * anthropometry.DE_LEVA["hand"][col] / 100.0 / total)
    np.testing.assert_allclose(hand.com_point, wrist + frac * hand_len * u, atol=1e-12)
    assert "split" in hand.note and "LeftPalm0" in hand.note
    for name in ("LeftPalm0", "LeftPalm1", "LeftFingers", "LeftThumb"):
        assert by[name].mass == 0.0 and by[name].segment == "hand", name
    assert "mass counted in LeftHand" in by["LeftPalm0"].note
    # The right hand (a bone from wrist to knuckle, fingers at its tail) is the whole hand.
    assert by["RightHand"].com_point is None and by["RightHand"].com == pytest.approx(frac)
