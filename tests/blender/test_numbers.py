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


def test_baked_fatigue_equals_simulate_half_joint():
    obj = rigs.loaded_arm()
    job = bake.BakeJob(bpy.context.scene, obj, 1, 120)
    job.run(report=None)
    rec = job.record()
    dt = job.evaluator.dt_sim
    torque, st0, fatigue = (rec.arrays[k] for k in ("torque", "st0", "fatigue"))
    checked = 0
    for bone in ("upper_arm.L", "forearm.L"):
        for h in _columns(job.rig, bone):
            ref = halfjoint.simulate_half_joint(torque[:, h], st0[:, h], dt)
            assert np.allclose(fatigue[:, h], ref["fatigue"], rtol=0, atol=1e-12), (bone, h)
            assert np.allclose(rec.arrays["strength"][:, h], ref["strength"], atol=1e-9)
            checked += 1
    assert checked >= 4
    # The shoulder really gets tired while holding (not a trivially zero comparison).
    h_shoulder = job.rig.half_joint_labels().index(("upper_arm.L", "X", "+"))
    assert fatigue[47, h_shoulder] > 0.02


def test_loaded_arm_strengths_use_chaffin_and_tsunoda():
    obj = rigs.loaded_arm()
    rig, sk, sm = _strength_model(obj)
    acts = dict(zip(rig.half_joint_labels(), sm.actions, strict=True))
    assert acts[("upper_arm.L", "X", "+")] == "shoulder_flexion"
    assert acts[("upper_arm.L", "X", "-")] == "shoulder_extension"
    assert acts[("forearm.L", "X", "+")] == "elbow_flexion"
    assert acts[("forearm.L", "X", "-")] == "elbow_extension"
    assert rig.strength_notes == []
    # Arm horizontal, elbow straight: Chaffin with aE = 180, aS = 90; Tsunoda at 0 deg.
    sk.set_angles(np.zeros(sk.n_dofs))
    st0 = sm.evaluate(sk)["st0"]
    lab = rig.half_joint_labels()
    chaffin = (227.338 + 0.525 * 180.0 - 0.296 * 90.0) * 0.2845
    tsunoda = 69.5 * max(math.cos(math.radians(0.82 * (0.0 - 60.0))), 0.25)
    assert st0[lab.index(("upper_arm.L", "X", "+"))] == pytest.approx(chaffin, rel=1e-6)
    assert st0[lab.index(("forearm.L", "X", "+"))] == pytest.approx(tsunoda, rel=1e-6)
    # The held load pulls the arm down: the flexors (X+) carry it.
    job = bake.BakeJob(bpy.context.scene, obj, 1, 2)
    job.run(report=None)
    out = job.outputs[0]
    assert out["torque"][lab.index(("upper_arm.L", "X", "+"))] > 5.0
    assert out["torque"][lab.index(("upper_arm.L", "X", "-"))] == 0.0


@pytest.mark.skipif(not os.path.exists(SAMPLE_ARM), reason="sample scene not generated")
def test_sample_arm_strength_actions():
    bpy.ops.wm.open_mainfile(filepath=SAMPLE_ARM)
    obj = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    rig, sk, sm = _strength_model(obj)
    acts = dict(zip(rig.half_joint_labels(), sm.actions, strict=True))
    ua = next(b.name for b in rig.bones if b.joint == "shoulder" and b.axis_labels)
    fa = next(b.name for b in rig.bones if b.joint == "elbow" and b.axis_labels)
    assert acts[(ua, "X", "+")] == "shoulder_flexion"
    assert acts[(fa, "X", "+")] == "elbow_flexion"
    assert rig.strength_notes == []
    h = rig.half_joint_labels().index((ua, "X", "+"))
    assert sm.assignment(h)["bones"] == (ua, fa)
    assert not sm.assumed[h]


def _anderson(c1, c2, c3, theta, mass=75.0, height=1.75, floor=0.1):
    return c1 * mass * 9.81 * height * max(math.cos(math.radians(c2 * (theta - c3))), floor)


def test_hip_reads_zero_at_rest_and_plus_x_as_flexion():
    obj = rigs.rigify_like()
    for pb in obj.pose.bones:
        pb.rotation_mode = "XYZ"
    bpy.context.scene.halfjoint.armature = obj
    rig, sk, sm = _strength_model(obj)
    lab = rig.half_joint_labels()
    hp, hm = lab.index(("thigh.L", "X", "+")), lab.index(("thigh.L", "X", "-"))
    assert sm.actions[hp] == "hip_flexion" and sm.actions[hm] == "hip_extension"
    d = rig.dof_labels.index(("thigh.L", "X"))
    for theta in (0.0, 30.0, -10.0):
        q = np.zeros(sk.n_dofs)
        q[d] = math.radians(theta)
        sk.set_angles(q)
        st0 = sm.evaluate(sk)["st0"]
        assert st0[hp] == pytest.approx(_anderson(0.113, 0.738, -12.2613, theta), rel=1e-6)
        assert st0[hm] == pytest.approx(_anderson(0.161, 0.958, 53.3997, theta), rel=1e-6)
