"""End-to-end numbers: the baked fatigue equals halfjoint.simulate_half_joint fed the same
torque and strength series, and the strengths use the intended table actions."""

import math
import os

import bpy
import numpy as np
import pytest
import rigs
from halfjoint_fatigue import bake, native, rig_mapping, simulation_builder

import halfjoint

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE_ARM = os.path.join(ROOT, "sample_scenes", "arm_lift.blend")


def _columns(rig, bone):
    return [h for h, (b, _, _) in enumerate(rig.half_joint_labels()) if b == bone]


def _strength_model(obj):
    s = bpy.context.scene.halfjoint
    rig = rig_mapping.read_rig(obj, bpy.context.scene, s.body_mass, s.sex)
    sk = simulation_builder.build_skeleton(native.require(), rig)
    sm = simulation_builder.build_strength(
        native.require(), sk, rig, s, gravity=rig_mapping.gravity(obj)
    )
    return rig, sk, sm


def _loaded(rig, torque, bone):
    """(half-joint, action) of ``bone`` carrying the largest torque: physics picks it."""
    cols = _columns(rig, bone)
    h = max(cols, key=lambda h: torque[h])
    return h, _actions(rig)[h]


def _actions(rig):
    return [a for b in rig.bones for pair in b.actions for a in pair]


def test_baked_fatigue_equals_simulate_half_joint():
    obj = rigs.loaded_arm()
    job = bake.BakeJob(bpy.context.scene, obj, 1, 120)
    job.run(report=None)
    rec = job.record()
    dt = job.evaluator.dt_sim
    torque, st0, fatigue = (rec.arrays[k] for k in ("torque", "st0", "fatigue"))
    actions = _actions(job.rig)
    checked = passive = 0
    for bone in ("upper_arm.L", "forearm.L"):
        for h in _columns(job.rig, bone):
            if actions[h] == "passive":
                # No muscle group drives it: torque, but never fatigue.
                assert np.all(fatigue[:, h] == 0.0), (bone, h)
                passive += 1
                continue
            ref = halfjoint.simulate_half_joint(torque[:, h], st0[:, h], dt)
            assert np.allclose(fatigue[:, h], ref["fatigue"], rtol=0, atol=1e-12), (bone, h)
            assert np.allclose(rec.arrays["strength"][:, h], ref["strength"], atol=1e-9)
            checked += 1
    assert checked >= 4 and passive >= 2  # the elbow's ab/adduction is passive
    # The shoulder really gets tired while holding (not a trivially zero comparison).
    h_shoulder, action = _loaded(job.rig, torque[10], "upper_arm.L")
    assert action == "shoulder_flexion"
    assert fatigue[47, h_shoulder] > 0.02


def test_arm_held_forward_loads_the_flexors_with_chaffin_and_tsunoda_strength():
    obj = rigs.loaded_arm()
    rig, sk, sm = _strength_model(obj)
    assert rig.strength_notes == []
    job = bake.BakeJob(bpy.context.scene, obj, 1, 2)
    job.run(report=None)
    out = job.outputs[0]
    # The held load pulls the forward arm down: the shoulder and elbow flexors carry it,
    # their antagonists nothing.
    h_sh, a_sh = _loaded(rig, out["torque"], "upper_arm.L")
    h_el, a_el = _loaded(rig, out["torque"], "forearm.L")
    assert (a_sh, a_el) == ("shoulder_flexion", "elbow_flexion")
    assert out["torque"][h_sh] > 5.0 and out["torque"][h_sh ^ 1] == 0.0
    # Weight moment about the shoulder: 2 kg at 0.415 m plus the arm's own segments.
    assert out["torque"][h_sh] > 2.0 * 9.81 * 0.415
    # Arm horizontal, elbow straight: Chaffin with aE = 180, aS = 90; Tsunoda at 0 deg.
    sk.set_angles(np.zeros(sk.n_dofs))
    st0 = sm.evaluate(sk)["st0"]
    chaffin = (227.338 + 0.525 * 180.0 - 0.296 * 90.0) * 0.2845
    tsunoda = 69.5 * max(math.cos(math.radians(0.82 * (0.0 - 60.0))), 0.25)
    assert st0[h_sh] == pytest.approx(chaffin, rel=1e-6)
    assert st0[h_el] == pytest.approx(tsunoda, rel=1e-6)


@pytest.mark.skipif(not os.path.exists(SAMPLE_ARM), reason="sample scene not generated")
def test_sample_arm_holding_loads_shoulder_and_elbow_flexors():
    bpy.ops.wm.open_mainfile(filepath=SAMPLE_ARM)
    obj = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    rig, sk, sm = _strength_model(obj)
    ua = next(b.name for b in rig.bones if b.part == "upper_arm" and b.axis_labels)
    fa = next(b.name for b in rig.bones if b.part == "forearm" and b.axis_labels)
    assert rig.strength_notes == []
    job = bake.BakeJob(bpy.context.scene, obj, 100, 101)  # the hold (60-204)
    job.run(report=None)
    out = job.outputs[0]
    h_sh, a_sh = _loaded(rig, out["torque"], ua)
    h_el, a_el = _loaded(rig, out["torque"], fa)
    assert (a_sh, a_el) == ("shoulder_flexion", "elbow_flexion")
    assert sm.assignment(h_sh)["bones"] == (ua, fa)
    assert not sm.assumed[h_sh]


def _anderson(c1, c2, c3, theta, mass=75.0, height=1.75, floor=0.1):
    return c1 * mass * 9.81 * height * max(math.cos(math.radians(c2 * (theta - c3))), floor)


def test_hip_reads_zero_at_rest_and_the_knee_moving_forward_as_flexion():
    obj = rigs.rigify_like()
    for pb in obj.pose.bones:
        pb.rotation_mode = "XYZ"
    bpy.context.scene.halfjoint.armature = obj
    rig, sk, sm = _strength_model(obj)
    d = rig.dof_labels.index(("thigh.L", "X"))
    # Which sign of X moves the knee forward (the figure faces -Y): measured on the pose.
    pb = obj.pose.bones["thigh.L"]
    pb.rotation_euler.x = 0.3
    bpy.context.view_layer.update()
    forward = (
        1.0 if (obj.matrix_world @ pb.tail).y < obj.data.bones["thigh.L"].tail_local.y else -1.0
    )
    pb.rotation_euler.x = 0.0
    acts = sm.actions
    hp = next(h for h in (2 * d, 2 * d + 1) if acts[h] == "hip_flexion")
    hm = next(h for h in (2 * d, 2 * d + 1) if acts[h] == "hip_extension")
    # The flexion half-joint is the side of the dof that moves the knee forward.
    assert hp == (2 * d if forward > 0 else 2 * d + 1)
    for theta in (0.0, 30.0, -10.0):  # hip flexion angle, Anderson's convention
        q = np.zeros(sk.n_dofs)
        q[d] = forward * math.radians(theta)
        sk.set_angles(q)
        st0 = sm.evaluate(sk)["st0"]
        assert st0[hp] == pytest.approx(_anderson(0.113, 0.738, -12.2613, theta), rel=1e-6)
        assert st0[hm] == pytest.approx(_anderson(0.161, 0.958, 53.3997, theta), rel=1e-6)


ALL_MODES = ["QUATERNION", "AXIS_ANGLE", "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


@pytest.mark.parametrize("mode", ALL_MODES)
def test_angles_written_to_the_bones_are_blenders_pose(mode):
    """Anatomical ball joints (random rolls, every rotation mode): angles written through
    pose_writer into Blender's own channels give Blender's evaluated pose, the native
    skeleton's at those angles (every bone tail to 1e-5 m), and read back as the same
    angles (Blender stores float32 channels)."""
    import zoo
    from halfjoint_fatigue import pose_writer

    obj, _ = zoo.build("unreal", "T", "rolls")
    for pb in obj.pose.bones:
        pb.rotation_mode = mode
    scene = bpy.context.scene
    rig = rig_mapping.read_rig(obj, scene, 75.0, "male")
    anatomical = [b for b in rig.bones if b.dof_frame is not None]
    assert {b.part for b in anatomical} >= {"upper_arm", "forearm", "thigh", "shank", "foot"}
    rng = np.random.default_rng(len(mode))
    q = rng.uniform(-0.7, 0.7, rig.n_dofs)
    conv = pose_writer.PoseConverter(rig, pose_writer.base_values(obj, rig))
    for i, b in enumerate(rig.bones):
        if b.axis_labels:
            attr, _ = pose_writer.channel_of(b)
            setattr(obj.pose.bones[b.name], attr, conv.bone_values(i, q))
    bpy.context.view_layer.update()
    sk = simulation_builder.build_skeleton(native.require(), rig)
    sk.set_angles(q)
    tails = np.asarray(sk.tails())
    for k, b in enumerate(rig.bones):
        got = rig.scale * np.array(obj.pose.bones[b.name].tail)
        assert np.allclose(got, tails[k], atol=1e-5), (b.name, got, tails[k])
    back = rig_mapping.read_pose(obj, rig, previous=q)
    assert np.max(np.abs(back - q)) < 1e-5
