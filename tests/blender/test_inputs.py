"""Scene inputs: cache invalidation on edits, IK chain_count, CoM task, export operator."""

import os

import bpy
import numpy as np
import rigs
from halfjoint_fatigue import bake, compat, evaluation, rig_mapping, simulation_builder


def _live(obj, frame=30):
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(frame)
    return evaluation._evaluators[obj.name]


def _edit_signal(scene, ids):
    # The depsgraph handler, as Blender calls it after an edit (also fired by update()).
    bpy.context.view_layer.update()
    evaluation.on_inputs_changed(scene, ids)


def test_editing_a_key_drops_cache_from_the_key_before():
    obj = rigs.loaded_arm()
    ev = _live(obj, 60)
    assert max(ev.cache) == 60
    scene = bpy.context.scene
    action = obj.animation_data.action
    fc = next(fc for fc in compat.fcurves_read(action) if fc.data_path.endswith("rotation_euler"))
    # Move the key at frame 54 (hold_frames + 6): frames after key 48 change.
    k = next(k for k in fc.keyframe_points if int(k.co[0]) == 54)
    k.co[1] += 0.1
    fc.update()
    _edit_signal(scene, [action])
    assert max(ev.cache) == 47
    assert evaluation.last_result(obj) is None or evaluation.last_result(obj).frame < 48
    # Nothing changed: nothing dropped.
    scene.frame_set(60)
    assert max(ev.cache) == 60
    _edit_signal(scene, [action])
    assert max(ev.cache) == 60


def test_moving_a_load_or_goal_drops_the_cache():
    obj = rigs.loaded_arm()
    ev = _live(obj, 40)
    scene = bpy.context.scene
    weight = scene.objects["Weight"]
    weight.location.y -= 0.05  # unkeyed: every frame changes
    _edit_signal(scene, [weight])
    assert not ev.cache
    # A depsgraph update of an unrelated object changes nothing.
    scene.frame_set(40)
    other = bpy.data.objects.new("Other", None)
    scene.collection.objects.link(other)
    other.location.x = 1.0
    _edit_signal(scene, [other])
    assert max(ev.cache) == 40


def test_depsgraph_handler_is_registered():
    assert evaluation.on_depsgraph_update in bpy.app.handlers.depsgraph_update_post


def test_ik_chain_count_is_read_and_honoured():
    obj = rigs.loaded_arm()
    scene = bpy.context.scene
    goal = bpy.data.objects.new("Goal", None)
    scene.collection.objects.link(goal)
    goal.location = (0.2, 0.5, 1.2)
    con = obj.pose.bones["forearm.L"].constraints.new("IK")
    con.target = goal
    con.chain_count = 1
    rig = rig_mapping.read_rig(obj, scene)
    (task,) = rig.tasks
    assert task.chain_count == 1
    assert [rig.bones[i].name for i in task.chain] == ["forearm.L"]
    assert rig.chain_dofs(task) == [3, 4, 5]  # forearm.L Z, Y, X (spine is locked)
    assert rig.limitations() == []
    # The native task moves only the chain: a chain of 1 leaves the upper arm as it was.
    settings = scene.halfjoint
    settings.comfort = False  # comfort may move any dof in the null space; isolate the goal
    _, sim, (tid,) = simulation_builder.build(rig, settings)
    sim.set_target(tid, (0.3, -0.3, 1.0))
    sim.set_loads(loads=[], supports=[])
    for _ in range(24):
        out = sim.step(1 / 24, 1 / 24)
    moved = np.abs(out["angles"]) > 1e-9
    assert moved.any()
    assert set(np.flatnonzero(moved)) <= set(rig.chain_dofs(task))
    con.chain_count = 0
    rig = rig_mapping.read_rig(obj, scene)
    assert [rig.bones[i].name for i in rig.tasks[0].chain] == ["forearm.L", "upper_arm.L", "spine"]
    assert rig.limitations() == []


def test_com_task_for_a_standing_rig():
    obj = rigs.rigify_like()
    scene = bpy.context.scene
    for side in "LR":
        obj.pose.bones[f"foot.{side}"]["halfjoint_support"] = True
    for pb in obj.pose.bones:
        pb.rotation_mode = "XYZ"
    scene.halfjoint.armature = obj
    scene.halfjoint.com_task = True
    scene.halfjoint.com_priority = 0
    scene.frame_start, scene.frame_end = 1, 5
    job = bake.BakeJob(scene, obj, 1, 5)
    job.run(report=None)
    kinds = [t.kind for t in job.rig.tasks]
    assert kinds == ["com"]
    assert len(job.outputs[-1]["task_errors"]) == 1
    assert job.outputs[-1]["task_errors"][0] < 0.05


def test_export_report_operator(tmp_path):
    obj = rigs.loaded_arm()
    bpy.context.scene.frame_end = 20
    assert bpy.ops.halfjoint.bake() == {"FINISHED"}
    assert obj.name in bake.last_records
    out = os.path.join(tmp_path, "report")
    assert bpy.ops.halfjoint.export_report(directory=out) == {"FINISHED"}
    for name in ("fatigue.csv", "summary.json", "fatigue.png"):
        assert os.path.getsize(os.path.join(out, name)) > 0


def test_live_checkpoints_match_a_straight_bake():
    obj = rigs.loaded_arm()
    scene = bpy.context.scene
    job = bake.BakeJob(scene, obj, 1, 70)
    job.run(report=None)
    straight = np.array([o["fatigue"] for o in job.outputs])
    bake.switch_action(obj, use_baked=False)
    evaluation.invalidate_all()
    scene.halfjoint.live = True
    scene.frame_set(60)
    scene.frame_set(10)  # cached: the simulation stays at 60
    evaluation.invalidate_from(obj, 40)  # back to the checkpoint at 24, then forward
    scene.frame_set(55)
    assert np.array_equal(evaluation.last_result(obj).fatigue, straight[54])
    scene.frame_set(70)
    assert np.array_equal(evaluation.last_result(obj).fatigue, straight[69])


def test_depsgraph_update_fires_the_invalidation():
    obj = rigs.loaded_arm()
    ev = _live(obj, 60)
    action = obj.animation_data.action
    fc = next(fc for fc in compat.fcurves_read(action) if fc.data_path.endswith("rotation_euler"))
    k = next(k for k in fc.keyframe_points if int(k.co[0]) == 54)
    k.co[1] += 0.1
    fc.update()
    action.update_tag()
    bpy.context.view_layer.update()  # Blender runs depsgraph_update_post here
    assert max(ev.cache) == 47
