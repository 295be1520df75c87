"""Rig mapping: dofs from rotation modes and locks, limits, de Leva masses, unmapped bones."""

import math

import bpy
import numpy as np
import pytest
import rigs
from halfjoint_fatigue import rig_mapping
from halfjoint_fatigue.core import euler


def _read(obj, mass=80.0, sex="male"):
    return rig_mapping.read_rig(obj, bpy.context.scene, mass, sex)


def test_rigify_like_dofs_limits_masses():
    obj = rigs.rigify_like()
    pbs = obj.pose.bones
    pbs["upper_arm.L"].rotation_mode = "QUATERNION"
    fa = pbs["forearm.L"]
    fa.rotation_mode = "XYZ"
    fa.lock_rotation = (False, True, True)
    fa.use_ik_limit_x, fa.ik_min_x, fa.ik_max_x = True, 0.0, math.radians(150)
    shin = pbs["shin.L"]
    shin.rotation_mode = "ZXY"
    con = shin.constraints.new("LIMIT_ROTATION")
    con.owner_space = "LOCAL"
    con.use_limit_x, con.min_x, con.max_x = True, -0.1, 2.5
    rig = _read(obj)
    by = {b.name: b for b in rig.bones}
    # Ball joints of anatomical joints: anatomical dofs (sagittal, frontal, axial), each
    # named after its nearest channel (docs/STRENGTH.md 4.1), whatever the rotation mode.
    # (a T-pose arm: its long axis Y is the axial dof; X points forward, the frontal one)
    assert by["upper_arm.L"].axis_labels == ["Z", "X", "Y"]
    assert by["forearm.L"].axis_labels == ["X"]
    assert by["forearm.L"].limits == [pytest.approx((0.0, math.radians(150)))]
    assert by["shin.L"].axis_labels == ["X", "Z", "Y"]
    assert by["shin.L"].limits[0] == pytest.approx((-0.1, 2.5))  # X's limit on X's dof
    assert by["shin.L"].limits[1] == rig_mapping.UNLIMITED
    # Axes are the bone's rest frame columns in armature space.
    frame = obj.data.bones["forearm.L"].matrix_local.to_3x3()
    assert np.allclose(by["forearm.L"].axes[0], tuple(frame.col[0]))
    assert rig.total_mass == pytest.approx(80.0, rel=1e-9)
    assert rig.unmapped == []  # the prop socket hangs from the trunk: part of it
    assert by["prop_socket"].segment == "trunk" and by["prop_socket"].mass == 0.0
    assert by["spine.006"].segment == "head" and by["spine.006"].mass == pytest.approx(80 * 0.0694)
    assert by["spine.004"].role == "auxiliary" and by["spine.004"].mass == 0.0
    assert by["upper_arm.L"].mass == pytest.approx(80 * 0.0271)
    assert by["upper_arm.L"].com == pytest.approx(0.5772)
    assert by["thigh.R"].mass == pytest.approx(80 * 0.1416)
    assert by["f_index.01.L"].role == "auxiliary"
    assert not rig.missing_segments
    # T-pose, palms down: the forearm's X axis (world -Y) lifts the forearm up and down,
    # which no elbow muscle does (the elbow flexes forward, about the vertical).
    assert by["forearm.L"].actions == [("passive", "passive")]


def test_mixamo_like_masses_female_and_override():
    obj = rigs.mixamo_like()
    rig = _read(obj, 60.0, "female")
    by = {b.name: b for b in rig.bones}
    assert rig.total_mass == pytest.approx(60.0, rel=1e-9)
    assert rig.unmapped == []
    assert by["mixamorig:LeftForeArm"].segment == "forearm"
    assert by["mixamorig:LeftForeArm"].mass == pytest.approx(60 * 0.0138 / 0.9999)
    assert by["mixamorig:RightLeg"].segment == "shank"
    assert by["mixamorig:Head"].mass == pytest.approx(60 * 0.0668 / 0.9999)
    # Default rotation mode is quaternion: three dofs per bone.
    assert rig.n_dofs == 3 * len(rig.bones)
    # Everything is editable per bone.
    pb = obj.pose.bones["mixamorig:LeftHand"]
    pb.halfjoint.mass_override, pb.halfjoint.mass = True, 2.0
    pb.halfjoint.enabled = False
    rig2 = _read(obj, 60.0, "female")
    b2 = {b.name: b for b in rig2.bones}["mixamorig:LeftHand"]
    assert b2.mass == 2.0 and b2.axis_labels == []


def test_unmapped_bone_with_user_mass_is_no_longer_listed():
    obj = rigs.rigify_like()
    pb = obj.pose.bones["prop_socket"]
    pb.halfjoint.mass_override, pb.halfjoint.mass = True, 1.5
    rig = _read(obj)
    assert rig.unmapped == []
    assert rig.total_mass == pytest.approx(81.5)


def test_euler_orders_outermost_first():
    assert euler.outermost_first("XYZ") == ["Z", "Y", "X"]
    assert euler.unlocked_axes("YXZ", (False, True, False)) == ["Z", "X"]


def test_loads_supports_and_ik_goals_are_read():
    obj = rigs.loaded_arm()
    pb = obj.pose.bones["hand.L"]
    target = bpy.data.objects.new("Target", None)
    bpy.context.scene.collection.objects.link(target)
    target.location = (-0.2, 0.7, 1.5)
    ik = pb.constraints.new("IK")
    ik.target, ik.chain_count = target, 3
    obj.pose.bones["spine"].halfjoint.support = True
    bpy.context.view_layer.update()
    rig = _read(obj)
    assert [(ld.name, rig.bones[ld.bone].name, ld.mass_kg) for ld in rig.loads] == [
        ("Weight", "hand.L", 2.0)
    ]
    # The weight sits in the middle of the hand bone, at rest.
    assert np.allclose(rig.loads[0].rest_point, (-0.2, 0.615, 1.4), atol=1e-5)
    assert [rig.bones[b].name for b, _ in rig.supports] == ["spine"]
    assert [(rig.bones[t.bone].name, t.source) for t in rig.tasks] == [("hand.L", "ik")]
    assert np.allclose(rig_mapping.read_targets(obj, bpy.context.scene, rig)[0], (-0.2, 0.7, 1.5))


def test_scale_and_rotation_of_the_armature_object():
    obj = rigs.loaded_arm()
    obj.scale = (2.0, 2.0, 2.0)
    obj.rotation_euler = (0.0, math.pi / 2, 0.0)
    bpy.context.view_layer.update()
    rig = _read(obj)
    assert rig.scale == pytest.approx(2.0)
    assert rig.bones[1].head == pytest.approx((-0.4, 0.0, 2.8))
    # World -Z seen from an armature turned 90 degrees about Y.
    assert np.allclose(rig_mapping.gravity(obj), (9.81, 0.0, 0.0), atol=1e-6)


def test_load_rest_point_does_not_depend_on_the_pose_shown():
    obj = rigs.loaded_arm()
    scene = bpy.context.scene
    hand_middle = (-0.2, 0.66 - 0.045, 1.4)  # rigs.loaded_arm puts the weight there
    rest = rig_mapping.read_rig(obj, scene).loads[0].rest_point
    np.testing.assert_allclose(rest, hand_middle, atol=1e-6)
    # Bit for bit whatever the pose on show (before and after the depsgraph catches up):
    # the evaluation must not depend on the frame it was started at.
    obj.pose.bones["upper_arm.L"].rotation_euler.x = -1.0
    obj.pose.bones["forearm.L"].rotation_euler.z = 0.7
    np.testing.assert_array_equal(rig_mapping.read_rig(obj, scene).loads[0].rest_point, rest)
    bpy.context.view_layer.update()
    np.testing.assert_array_equal(rig_mapping.read_rig(obj, scene).loads[0].rest_point, rest)
