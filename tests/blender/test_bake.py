"""Baking a loaded arm: fatigue rises while holding, falls at rest; keys evaluate back;
cancel leaves everything bit-identical; save, reload and re-bake reproduce the numbers."""

import os

import bpy
import numpy as np
import rigs
from halfjoint_fatigue import bake, compat, evaluation, rig_mapping, session

HOLD = 48


def _bake(obj, a=1, b=120):
    job = bake.BakeJob(bpy.context.scene, obj, a, b)
    job.run(report=None)
    return job


def _shoulder_fatigue(job):
    rec = job.record()
    labels = rec.half_joints
    f = rec.arrays["fatigue"]
    cols = [h for h, (bone, _, _) in enumerate(labels) if bone == "upper_arm.L"]
    return f[:, cols].max(axis=1), rec


def _snapshot():
    """Everything a bake could touch, exactly (floats as bytes)."""
    out = {"actions": sorted(a.name for a in bpy.data.actions)}
    for a in bpy.data.actions:
        for fc in compat.fcurves_read(a):
            kp = fc.keyframe_points
            co = np.zeros(2 * len(kp), dtype=np.float32)
            kp.foreach_get("co", co)
            hl = np.zeros(2 * len(kp), dtype=np.float32)
            kp.foreach_get("handle_left", hl)
            out[(a.name, fc.data_path, fc.array_index)] = (
                co.tobytes(),
                hl.tobytes(),
                [k.interpolation for k in kp],
            )
    for ob in bpy.data.objects:
        out[ob.name] = (
            ob.animation_data.action.name
            if ob.animation_data and ob.animation_data.action
            else None
        )
        if ob.type == "ARMATURE":
            for pb in ob.pose.bones:
                out[(ob.name, pb.name)] = (
                    sorted(pb.keys()),
                    tuple(pb.rotation_euler),
                    tuple(pb.rotation_quaternion),
                    [c.mute for c in pb.constraints],
                )
    out["frame"] = bpy.context.scene.frame_current
    return out


def test_fatigue_rises_while_holding_and_falls_at_rest():
    obj = rigs.loaded_arm()
    job = _bake(obj)
    f, rec = _shoulder_fatigue(job)
    assert 0.02 < f[HOLD - 1] < 1.0
    assert np.all(np.diff(f[:HOLD]) > 0)  # holding: it rises every frame
    assert f[-1] < f[HOLD + 6]  # hanging at rest: it falls
    assert np.all(np.diff(f[HOLD + 8 :]) <= 1e-12)
    assert abs(rec.time_s[-1] - 120 * 10.0 / 24.0) < 1e-9  # time_scale x frames / fps


def test_bake_writes_new_action_and_keys_evaluate_back():
    obj = rigs.loaded_arm()
    original = obj.animation_data.action
    before = _snapshot()
    job = _bake(obj)
    baked = obj.animation_data.action
    assert baked is not original and baked[bake.SOURCE_KEY] == original.name
    # The original action is untouched.
    after = _snapshot()
    for k, v in before.items():
        if isinstance(k, tuple) and k[0] == original.name:
            assert after[k] == v
    scene = bpy.context.scene
    rig = job.rig
    for i in (0, 10, HOLD + 3, 119):
        scene.frame_set(job.frames[i])
        q = rig_mapping.read_pose(obj, rig)
        assert np.allclose(q, job.outputs[i]["angles"], atol=1e-6)
        pb = obj.pose.bones["upper_arm.L"]
        for h, (bone, axis, side) in enumerate(rig.half_joint_labels()):
            if bone == "upper_arm.L":
                assert abs(pb[f"hj_fatigue_{axis}{side}"] - job.outputs[i]["fatigue"][h]) < 1e-6
    # Switching back restores the original action.
    bake.use_original_action(obj)
    assert obj.animation_data.action is original


def test_cancel_leaves_file_bit_identical():
    obj = rigs.loaded_arm()
    bpy.context.scene.frame_set(7)
    before = _snapshot()
    job = bake.BakeJob(bpy.context.scene, obj, 1, 120)
    job.start()  # the modal operator's invoke
    job.step(10)  # a few timer ticks
    job.step(10)
    job.cancel()  # Esc
    assert _snapshot() == before
    assert not session.get().is_busy


def test_failed_finish_rolls_back(monkeypatch):
    obj = rigs.loaded_arm()
    before = _snapshot()
    job = bake.BakeJob(bpy.context.scene, obj, 1, 30)
    job.start()
    job.step(30)

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(bake.compat, "assign_action", boom)
    try:
        job.finish()
    except RuntimeError:
        pass
    monkeypatch.undo()
    assert _snapshot() == before


def test_bake_operator_is_undoable():
    assert "UNDO" in bpy.types.HALFJOINT_OT_bake.bl_options
    obj = rigs.loaded_arm()
    bpy.context.scene.frame_end = 30
    assert bpy.ops.halfjoint.bake() == {"FINISHED"}
    assert obj.animation_data.action.name.endswith(".halfjoint")


def test_save_reload_rebake_same_numbers(tmp_path):
    obj = rigs.loaded_arm()
    obj.pose.bones["forearm.L"].halfjoint.strength_actions = "X+=elbow_flexion"
    first = _bake(obj, 1, 80)
    f1 = first.record().arrays["fatigue"]
    path = os.path.join(tmp_path, "arm.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    obj = scene.objects["Arm"]
    assert scene.halfjoint.time_scale == 10.0
    bake.use_original_action(obj)
    second = _bake(obj, 1, 80)
    f2 = second.record().arrays["fatigue"]
    assert np.array_equal(f1, f2)


def test_live_evaluation_cache_and_overlay_result():
    obj = rigs.loaded_arm()
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(30)  # computes 1..30 forward
    res = evaluation.last_result(obj)
    assert res is not None and res.frame == 30
    n = len(res.dof_bone)
    assert res.fatigue.shape == (2 * n,) and res.dof_axes_world.shape == (n, 3)
    ev = session.get().evaluators[obj.name]
    assert sorted(ev.cache) == list(range(1, 31))
    f30 = res.fatigue.copy()
    scene.frame_set(10)
    scene.frame_set(30)  # from the cache
    assert np.array_equal(evaluation.last_result(obj).fatigue, f30)
    evaluation.invalidate_from(obj, 20)
    assert max(ev.cache) == 19
    scene.frame_set(25)
    assert evaluation.last_result(obj).frame == 25
    scene.halfjoint.time_scale = 5.0  # any input change drops the cache
    assert obj.name not in session.get().evaluators
