"""The two-foot split setting (MODEL.md 2): the scene's support_split reaches the core, a
load held to one side loads that foot's leg more, and frames that would tip over are
listed in summary.json."""

import bpy
import numpy as np
import rigs
from halfjoint_fatigue import bake, evaluation, simulation_builder
from halfjoint_fatigue.core import reports


def _standing_with_weight(kg, x):
    """The Rigify-like rig on both feet holding ``kg`` at (x, 0, 1.3), fixed to the spine."""
    bpy.ops.wm.read_homefile(use_empty=True)
    evaluation.invalidate_all()
    obj = rigs.rigify_like()
    scene = bpy.context.scene
    for side in "LR":
        obj.pose.bones[f"foot.{side}"]["halfjoint_support"] = True
    for pb in obj.pose.bones:
        pb.rotation_mode = "XYZ"
    weight = bpy.data.objects.new("Weight", None)
    scene.collection.objects.link(weight)
    weight.parent = obj
    weight.parent_type = "BONE"
    weight.parent_bone = "spine"
    weight["halfjoint_load_kg"] = kg
    weight.matrix_world.translation = (x, 0.0, 1.3)
    scene.frame_start, scene.frame_end = 1, 3
    scene.halfjoint.armature = obj
    return obj, scene


def _bake(scene, obj):
    job = bake.BakeJob(scene, obj, 1, 3)
    job.run(report=None)
    rec = job.record()
    bake.use_original_action(obj)
    return job, rec


def test_setting_reaches_the_core_and_the_load_side_foot_carries_more():
    obj, scene = _standing_with_weight(20.0, 0.3)
    assert scene.halfjoint.support_split == "resultant"
    assert simulation_builder.sim_options(scene.halfjoint, False)["support_split"] == "resultant"
    job, rec = _bake(scene, obj)
    out = job.outputs[-1]
    # The share of the support at +X (the load's side) is 1 - t for the first, t for the
    # second; it must be the larger one.
    first_x = np.asarray(job.rig.supports[0][1], dtype=float)[0]
    t = out["support_t"]
    load_side_share = 1.0 - t if first_x > 0 else t
    assert load_side_share > 0.55
    assert not out["tipping"]
    assert reports.summary(rec)["tipping_frames"] == []
    resultant = np.array(out["muscle_torque"])
    scene.halfjoint.support_split = "segment_mass"
    job_old, _ = _bake(scene, obj)
    assert abs(job_old.outputs[-1]["support_t"] - 0.5) < 0.02  # the rig is symmetric
    assert not np.allclose(resultant, job_old.outputs[-1]["muscle_torque"])


def test_tipping_frames_are_listed_in_the_summary():
    obj, scene = _standing_with_weight(80.0, 1.2)
    _job, rec = _bake(scene, obj)
    tipping = reports.summary(rec)["tipping_frames"]
    assert [t["frame"] for t in tipping] == [1, 2, 3]
    assert all(t["t_unclamped"] < 0.0 or t["t_unclamped"] > 1.0 for t in tipping)
    assert rec.settings["model"]["support_split"] == "resultant"
