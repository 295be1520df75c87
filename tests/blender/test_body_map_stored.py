"""The body map stored on the armature: an edited field moves the segment's mass (and the
statics follow), survives save and reload, a stale field is an error naming it; partial and
non-humanoid rigs say what they lack; CMU's imported hand gets de Leva's centre of mass.

Expected torques are computed here by hand from the posed bone positions Blender reports
(MODEL.md section 2: tau_m[d] = -a_d . sum over the bones below d of (c_i - o_d) x m_i g,
root held), never from what the add-on printed.
"""

import json
import os
import subprocess
import types

import bpy
import numpy as np
import pytest
import rigs
from halfjoint_fatigue import (
    bake,
    body_map_props,
    compat,
    evaluation,
    motion_import,
    rig_mapping,
    simulation_builder,
)
from halfjoint_fatigue.core import anthropometry, body_map_messages
from mathutils import Quaternion, Vector

BODY = 80.0
THIGH = BODY * 0.1416  # de Leva male thigh, % of body mass
CLIP_01 = "/usr/share/assimp/models/BVH/01_01.bvh"


def _read(obj):
    return rig_mapping.read_rig(obj, bpy.context.scene, BODY, "male")


def _rig_with_short_helper():
    """Rigify-like figure plus a deforming bone under the left thigh, from the hip joint
    half way down it (a leaf lying along the thigh: the structure keeps it in the thigh)."""
    obj = rigs.rigify_like()
    rigs.build(obj, [("thigh_helper.L", "thigh.L", (0.1, 0, 0.95), (0.1, 0, 0.75))])
    return obj


def _detect(obj):
    bpy.context.view_layer.objects.active = obj
    bpy.context.scene.halfjoint.armature = obj
    assert bpy.ops.halfjoint.detect_body_map() == {"FINISHED"}
    return obj.data.halfjoint_body_map


def _muscle_torques(obj, rig, q):
    g = rig_mapping.gravity(obj)
    sk, sim, _ = simulation_builder.build(rig, bpy.context.scene.halfjoint, gravity=g)
    sim.set_loads(loads=[], gravity=g, supports=[])
    sim.set_angles(q)
    t = sim.evaluate()["torque"]
    sk.set_angles(q)
    return np.array([t[2 * d] - t[2 * d + 1] for d in range(rig.n_dofs)]), np.asarray(
        sk.torque_axes()
    )


def _hand_moment(obj, rig, bone, g):
    """sum over the bones below ``bone`` (itself included) of (c_i - o) x m_i g, the posed
    positions from Blender's pose bones (armature space, scale 1 here)."""
    names = {bone}
    for b in rig.bones:  # parents first
        if b.parent >= 0 and rig.bones[b.parent].name in names:
            names.add(b.name)
    o = np.array(obj.pose.bones[bone].head)
    m = np.zeros(3)
    for b in rig.bones:
        if b.name in names and b.mass > 0.0:
            m += np.cross(_posed_centre(obj, b) - o, b.mass * np.asarray(g))
    return m


def _posed_centre(obj, b):
    """Bone ``b``'s centre of mass at the current pose, from Blender's pose bone: its rest
    point carried by the bone's motion (pose matrix times inverse rest matrix), else its
    fraction along the posed bone (armature space, scale 1 here)."""
    pb = obj.pose.bones[b.name]
    if b.com_point is not None:
        motion = pb.matrix @ obj.data.bones[b.name].matrix_local.inverted()
        return np.array(motion @ Vector(b.com_point))
    h, t = np.array(pb.head), np.array(pb.tail)
    return h + b.com * (t - h)


def _raised_leg_check(obj, rig):
    """Thigh raised 90 degrees about its local X: the hip dofs' muscle torques against the
    statics by hand. Returns the moment."""
    pb = obj.pose.bones["thigh.L"]
    assert pb.rotation_mode == "QUATERNION"  # as the rig was read
    pb.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), np.radians(90.0))
    bpy.context.view_layer.update()
    q = rig_mapping.read_pose(obj, rig)
    tau, axes = _muscle_torques(obj, rig, q)
    g = rig_mapping.gravity(obj)
    moment = _hand_moment(obj, rig, "thigh.L", g)
    i = next(k for k, b in enumerate(rig.bones) if b.name == "thigh.L")
    dofs = [d for d, b in enumerate(rig.dof_bone) if b == i]
    assert dofs
    for d in dofs:
        assert tau[d] == pytest.approx(-axes[d] @ moment, abs=1e-6 * np.linalg.norm(moment))
    return moment


def test_an_edited_field_moves_the_thigh_mass_and_the_hip_torque_follows(tmp_path):
    obj = _rig_with_short_helper()
    before = _read(obj)
    by = {b.name: b for b in before.bones}
    assert by["thigh.L"].mass == pytest.approx(THIGH) and by["thigh_helper.L"].mass == 0.0
    m_before = _raised_leg_check(obj, before)
    obj.pose.bones["thigh.L"].rotation_quaternion = (1.0, 0.0, 0.0, 0.0)

    pg = _detect(obj)
    assert pg.thigh_L == "thigh.L" and pg.pelvis == "spine" and pg.hand_R == "hand.R"
    pg.thigh_L = "thigh_helper.L"
    path = str(tmp_path / "stored_map.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects["metarig"]
    assert obj.data.halfjoint_body_map.thigh_L == "thigh_helper.L"  # survives the reload
    after = _read(obj)
    by = {b.name: b for b in after.bones}
    assert by["thigh_helper.L"].mass == pytest.approx(THIGH)
    assert by["thigh.L"].mass == 0.0 and "stored body map" in by["thigh.L"].mass_note
    assert after.total_mass == pytest.approx(BODY, rel=1e-9)
    m_after = _raised_leg_check(obj, after)
    # Leg horizontal: the thigh's weight acts at 40.95 % of the bone carrying it, 0.43 m
    # (thigh) or 0.20 m (helper) long, so the hip moment drops by m g (0.43 - 0.20) 0.4095.
    drop = THIGH * 9.81 * (0.43 - 0.20) * 0.4095
    assert np.linalg.norm(m_before) - np.linalg.norm(m_after) == pytest.approx(drop, rel=1e-4)


def test_a_per_bone_mass_still_wins_over_the_stored_map():
    obj = _rig_with_short_helper()
    pg = _detect(obj)
    pg.thigh_L = "thigh_helper.L"
    props = obj.pose.bones["thigh_helper.L"].halfjoint
    props.mass_override, props.mass, props.com = True, 3.0, 0.25
    by = {b.name: b for b in _read(obj).bones}
    assert by["thigh_helper.L"].mass == 3.0 and by["thigh_helper.L"].com == 0.25


def test_redetect_resets_the_edits():
    obj = _rig_with_short_helper()
    pg = _detect(obj)
    pg.thigh_L = "thigh_helper.L"
    _detect(obj)
    assert pg.thigh_L == "thigh.L"
    assert body_map_props.stored_edits(obj.data) == {}


def test_reading_a_rig_stores_nothing():
    obj = rigs.rigify_like()
    _read(obj)
    assert compat.addon_props(obj.data, body_map_props.ATTR) is None


@pytest.mark.parametrize("edited", [False, True])
def test_a_stale_field_is_an_error_naming_segment_and_bone(edited):
    obj = _rig_with_short_helper()
    pg = _detect(obj)
    if edited:
        pg.thigh_L = "thigh_helper.L"
        bpy.context.view_layer.objects.active = obj
        bpy.ops.object.mode_set(mode="EDIT")
        obj.data.edit_bones.remove(obj.data.edit_bones["thigh_helper.L"])
        bpy.ops.object.mode_set(mode="OBJECT")
        bone = "thigh_helper.L"
    else:
        obj.data.bones["thigh.L"].name = "upper_leg.L"
        bone = "thigh.L"
    with pytest.raises(ValueError) as err:
        _read(obj)
    msg = str(err.value)
    assert f"thigh.L is bone {bone!r}" in msg and "'metarig'" in msg and "Re-detect" in msg
    assert [k for k, _v in body_map_props.stale_fields(obj.data)] == ["thigh_L"]


def _one_arm_no_legs():
    """A trunk, a head and one arm: not a humanoid by structure; names give the parts."""
    obj = rigs.armature("Torso")
    return rigs.build(
        obj,
        [
            ("hips", None, (0, 0, 0.95), (0, 0, 1.1)),
            ("chest", "hips", (0, 0, 1.1), (0, 0, 1.4)),
            ("head", "chest", (0, 0, 1.5), (0, 0, 1.75)),
            ("upper_arm.L", "chest", (0.18, 0, 1.4), (0.46, 0, 1.4)),
            ("forearm.L", "upper_arm.L", (0.46, 0, 1.4), (0.72, 0, 1.4)),
            ("hand.L", "forearm.L", (0.72, 0, 1.4), (0.8, 0, 1.4)),
            ("prop", "hand.L", (0.8, 0, 1.4), (0.8, -0.2, 1.4)),
            ("Bone", None, (1, 1, 0), (1, 1, 0.3)),
        ],
    )


def test_a_non_humanoid_says_so_and_keeps_per_bone_masses():
    obj = _one_arm_no_legs()
    rig = _read(obj)
    assert not rig.humanoid
    by = {b.name: b for b in rig.bones}
    for b in rig.bones:
        if b.role == "primary":
            assert b.mass > 0.0, b.name  # no silent zero on a bone carrying a segment
    col_total = anthropometry._column_total(0)
    assert by["upper_arm.L"].mass == pytest.approx(BODY * 2.71 / col_total)
    assert by["hand.L"].mass == pytest.approx(BODY * 0.61 / col_total)
    want = ["upper_arm.R", "forearm.R", "hand.R"] + [
        f"{p}.{s}" for s in "LR" for p in ("thigh", "shank", "foot")
    ]
    assert set(want) <= set(rig.missing_segments)
    lines = body_map_messages.lines(rig)
    assert "'Torso' is not a whole humanoid" in lines[0]
    assert any("no bone carries" in ln and "thigh.L" in ln for ln in lines)
    assert any("Bone" in ln and "no segment and no mass" in ln for ln in lines)
    assert rig.unmapped == ["Bone"]
    # A per-bone mass (the fallback of today) takes it off the list.
    props = obj.pose.bones["Bone"].halfjoint
    props.mass_override, props.mass = True, 2.0
    rig = _read(obj)
    assert rig.unmapped == [] and not any("no segment" in ln for ln in body_map_messages.lines(rig))
    assert {b.name: b for b in rig.bones}["Bone"].mass == 2.0


def test_the_stored_map_panel_and_detect_on_a_non_humanoid():
    obj = _one_arm_no_legs()
    pg = _detect(obj)
    assert not pg.humanoid and "thigh.L" in pg.missing
    assert pg.upper_arm_L == "upper_arm.L" and pg.upper_arm_R == ""
    # Giving the missing right hand a bone (the prop, say) puts de Leva's hand on it.
    pg.hand_R = "prop"
    by = {b.name: b for b in _read(obj).bones}
    assert by["prop"].segment == "hand" and by["prop"].side == "R"
    assert by["prop"].mass == pytest.approx(BODY * 0.61 / anthropometry._column_total(0))


def test_cmu_imported_hand_centre_of_mass_and_shoulder_statics():
    if not os.path.exists(CLIP_01):
        pytest.fail(f"{CLIP_01} missing: install Debian's assimp-testmodels")
    info = motion_import.import_bvh(CLIP_01)
    obj = bpy.data.objects[info.armature]
    rig = _read(obj)
    by = {b.name: b for b in rig.bones}
    hand, fa = by["LeftHand"], by["LeftForeArm"]
    assert hand.segment == "hand" and fa.segment == "forearm"
    wrist, elbow = np.array(hand.head), np.array(fa.head)
    forearm = np.linalg.norm(wrist - elbow)
    u = (wrist - elbow) / forearm
    # Blender's importer gives the zero-length hand its forearm's length along the forearm
    # (3.x, 4.x) or 5.6 mm across it (5.x): either way not the hand.
    hand_bone = np.array(hand.tail) - wrist
    along = np.linalg.norm(hand_bone) == pytest.approx(forearm, rel=1e-4)
    assert along or np.linalg.norm(hand_bone) < 0.01, hand_bone
    hand_len = forearm * 0.0862 / 0.2689  # de Leva male hand over forearm
    assert hand.com_point is not None, hand.mass_note
    np.testing.assert_allclose(hand.com_point, wrist + 0.79 * hand_len * u, atol=1e-6)
    # The shoulder's statics at the rest pose (root held): the hand's weight at de Leva's
    # place, worked out here from the rest geometry and de Leva's table.
    n = rig.n_dofs
    tau, axes = _muscle_torques(obj, rig, np.zeros(n))
    g = np.asarray(rig_mapping.gravity(obj))
    ua = by["LeftArm"]
    sh = np.array(ua.head)
    total = anthropometry._column_total(0) / 100.0
    pieces = [
        (BODY * 0.0271 / total, sh + 0.5772 * (np.array(ua.tail) - sh)),
        (BODY * 0.0162 / total, elbow + 0.4574 * (wrist - elbow)),
        (BODY * 0.0061 / total, wrist + 0.79 * hand_len * u),
    ]
    moment = sum(np.cross(p - sh, m * g) for m, p in pieces)
    i = next(k for k, b in enumerate(rig.bones) if b.name == "LeftArm")
    dofs = [d for d, b in enumerate(rig.dof_bone) if b == i]
    assert dofs
    # Only the arm's own bones weigh below the shoulder (fingers and thumb count in the hand).
    below = {"LeftArm"}
    for b in rig.bones:
        if b.parent >= 0 and rig.bones[b.parent].name in below:
            below.add(b.name)
    weighing = {b.name for b in rig.bones if b.name in below and b.mass > 0.0}
    assert weighing == {"LeftArm", "LeftForeArm", "LeftHand"}
    for d in dofs:
        assert tau[d] == pytest.approx(-axes[d] @ moment, abs=1e-6 * np.linalg.norm(moment))


def _rigify_metarig():
    """Blender's bundled Rigify human metarig (skipped where this Blender has none)."""
    import addon_utils

    if not any(m.__name__ == "rigify" for m in addon_utils.modules()):
        pytest.skip("this Blender has no bundled Rigify add-on")

    def raise_(exc):
        raise exc

    addon_utils.enable("rigify", default_set=True, handle_error=raise_)
    bpy.ops.object.armature_human_metarig_add()
    obj = bpy.context.view_layer.objects.active
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def test_rigify_hand_split_over_palm_bones_has_de_levas_centre_of_mass():
    """Rigify's hand.L runs from the wrist to mid-palm, its palm.01-04.L branch off along
    it: the hand segment (hand, palms, fingers, thumb) weighs de Leva's 0.61 % on hand.L,
    at de Leva's 79.0 % of his hand length (86.2 / 268.9 of this forearm) from the wrist
    along hand.L; the posed wrist carries that point, and the shoulder's statics hold it."""
    obj = _rigify_metarig()
    rig = _read(obj)
    by = {b.name: b for b in rig.bones}
    hand, fa = by["hand.L"], by["forearm.L"]
    assert hand.segment == "hand" and fa.segment == "forearm"
    wrist, elbow = np.array(hand.head), np.array(fa.head)
    forearm = np.linalg.norm(wrist - elbow)
    u = (np.array(hand.tail) - wrist) / np.linalg.norm(np.array(hand.tail) - wrist)
    hand_len = forearm * 0.0862 / 0.2689
    total = anthropometry._column_total(0) / 100.0
    assert hand.mass == pytest.approx(BODY * 0.0061 / total, rel=1e-12)
    assert hand.com_point is not None, hand.mass_note
    np.testing.assert_allclose(hand.com_point, wrist + 0.79 * hand_len * u, atol=1e-9)
    assert "split" in hand.mass_note and "palm.01.L" in hand.mass_note
    below = {"hand.L"}
    for b in rig.bones:  # parents first
        if b.parent >= 0 and rig.bones[b.parent].name in below:
            below.add(b.name)
    assert {"palm.01.L", "palm.04.L", "f_middle.03.L", "thumb.03.L"} <= below
    assert all(by[n].mass == 0.0 for n in below - {"hand.L"})
    # Wrist flexed 40 degrees and the elbow 30: the model's hand centre of mass is the rest
    # point carried by Blender's posed hand, and the shoulder's dofs hold the arm's weights.
    obj.pose.bones["hand.L"].rotation_quaternion = Quaternion((1.0, 0.0, 0.0), np.radians(40.0))
    obj.pose.bones["forearm.L"].rotation_quaternion = Quaternion((1.0, 0.0, 0.0), np.radians(30.0))
    bpy.context.view_layer.update()
    q = rig_mapping.read_pose(obj, rig)
    tau, axes = _muscle_torques(obj, rig, q)
    g = rig_mapping.gravity(obj)
    sk, _, _ = simulation_builder.build(rig, bpy.context.scene.halfjoint, gravity=g)
    sk.set_angles(q)
    i = next(k for k, b in enumerate(rig.bones) if b.name == "hand.L")
    np.testing.assert_allclose(sk.centers_of_mass()[i], _posed_centre(obj, hand), atol=1e-6)
    moment = _hand_moment(obj, rig, "upper_arm.L", g)
    j = next(k for k, b in enumerate(rig.bones) if b.name == "upper_arm.L")
    dofs = [d for d, b in enumerate(rig.dof_bone) if b == j]
    assert dofs
    for d in dofs:
        assert tau[d] == pytest.approx(-axes[d] @ moment, abs=1e-6 * np.linalg.norm(moment))


def test_the_bake_report_says_an_arm_alone_is_not_a_humanoid():
    obj = rigs.loaded_arm()
    job = bake.BakeJob(bpy.context.scene, obj, 1, 4)
    job.run(report=None)
    body = job.record().settings["body_map"]
    assert body["humanoid"] is False
    assert "'Arm' is not a whole humanoid" in body["messages"][0]
    assert {"thigh.L", "upper_arm.R", "head"} <= set(body["missing_segments"])
    # The arm's own bones keep de Leva's masses (the fallback by names).
    by = {b.name: b for b in job.rig.bones}
    assert by["forearm.L"].mass == pytest.approx(75.0 * 0.0162, rel=1e-9)


class _Layout:
    """Records what a panel draws (labels, fields, operators)."""

    def __init__(self, out=None):
        self.out = out if out is not None else []
        self.alert = False

    def column(self, align=False):
        return _Layout(self.out)

    row = column

    def label(self, text="", icon="NONE"):
        self.out.append(("label", text, icon, self.alert))

    def operator(self, idname, text="", icon="NONE"):
        assert hasattr(bpy.types, "HALFJOINT_OT_" + idname.split(".")[1])
        self.out.append(("operator", idname, text))

    def prop_search(self, data, prop, search_data, search_prop, text=""):
        assert prop in data.bl_rna.properties and search_prop == "bones"
        self.out.append(("field", text, getattr(data, prop), self.alert))


def _draw_panel():
    panel = types.SimpleNamespace(layout=_Layout())
    bpy.types.HALFJOINT_PT_fatigue_body_map.draw(panel, bpy.context)
    return panel.layout.out


def test_the_panel_shows_one_field_per_segment_edits_and_stale_bones():
    obj = _rig_with_short_helper()
    bpy.context.scene.halfjoint.armature = obj
    drawn = _draw_panel()
    assert ("operator", "halfjoint.detect_body_map", "Store Body Map") in drawn
    pg = _detect(obj)
    fields = [d for d in _draw_panel() if d[0] == "field"]
    assert len(fields) == 15 and ("field", "thigh.L", "thigh.L", False) in fields
    pg.thigh_L = "thigh_helper.L"
    obj.data.bones["hand.R"].name = "palm.R"
    drawn = _draw_panel()
    assert ("field", "thigh.L *", "thigh_helper.L", False) in drawn
    assert ("field", "hand.R", "hand.R", True) in drawn  # red: no such bone any more
    assert any(d[0] == "label" and "no bone 'hand.R'" in d[1] for d in drawn)


def test_editing_a_field_drops_the_cached_rig():
    obj = _rig_with_short_helper()
    pg = _detect(obj)
    scene = bpy.context.scene
    rig = evaluation.evaluator(obj, scene).rig
    assert {b.name: b for b in rig.bones}["thigh.L"].mass > 0.0
    pg.thigh_L = "thigh_helper.L"
    rig = evaluation.evaluator(obj, scene).rig  # a new evaluator reads the edited map
    by = {b.name: b for b in rig.bones}
    assert by["thigh.L"].mass == 0.0 and by["thigh_helper.L"].mass > 0.0


def test_the_cli_bake_says_an_arm_alone_is_not_a_humanoid(tmp_path):
    """scripts/halfjoint bake prints the body map's messages (~5 s: a second Blender)."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    scene = os.path.join(root, "sample_scenes", "arm_lift.blend")
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(root, "build"))
    out = tmp_path / "out"
    r = subprocess.run(
        ["/usr/bin/python3", os.path.join(root, "scripts", "halfjoint"), "bake", scene]
        + ["--frames", "1:3", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "halfjoint bake: armature 'ArmRig' is not a whole humanoid" in r.stdout
    assert "no bone carries: head, upper_arm.L" in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["body_map"]["humanoid"] is False
