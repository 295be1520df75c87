"""Scene inputs: cache invalidation on edits, IK chain_count, CoM task, export operator."""

import os

import bpy
import numpy as np
import rigs
from halfjoint_fatigue import bake, compat, evaluation, rig_mapping, session, simulation_builder


def _live(obj, frame=30):
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(frame)
    return session.get().evaluators[obj.name]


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
    goal.location = (-0.2, 0.5, 1.2)
    con = obj.pose.bones["forearm.L"].constraints.new("IK")
    con.target = goal
    con.chain_count = 1
    rig = rig_mapping.read_rig(obj, scene)
    (task,) = rig.tasks
    assert task.chain_count == 1
    assert [rig.bones[i].name for i in task.chain] == ["forearm.L"]
    assert rig.chain_dofs(task) == [3, 4, 5]  # forearm.L Z, Y, X (spine is locked)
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
    bake.use_original_action(obj)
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


def test_hand_posing_an_unkeyed_bone_drops_the_whole_cache():
    obj = rigs.loaded_arm()
    ev = _live(obj, 40)
    scene = bpy.context.scene
    assert max(ev.cache) == 40
    assert np.all(np.abs(ev.cache[1]["angles"] - 0.3) > 1e-3)
    # forearm.L has no keys: a hand edit holds on every frame, so every frame changes.
    obj.pose.bones["forearm.L"].rotation_euler.x = 0.3
    _edit_signal(scene, [obj])
    assert not ev.cache
    scene.frame_set(40)
    assert np.any(np.abs(ev.cache[1]["angles"] - 0.3) < 1e-6)  # the new pose is read
    # A hand edit of a keyed channel is undone by the next frame change: nothing dropped.
    obj.pose.bones["upper_arm.L"].rotation_euler.x = 0.2
    _edit_signal(scene, [obj])
    assert max(ev.cache) == 40


def _arm_with_goal(user_elbow=0.1):
    obj = rigs.loaded_arm()
    scene = bpy.context.scene
    goal = bpy.data.objects.new("Goal", None)
    scene.collection.objects.link(goal)
    goal.location = (-0.2, 0.45, 1.2)
    con = obj.pose.bones["forearm.L"].constraints.new("IK")
    con.target = goal
    con.chain_count = 2
    obj.pose.bones["forearm.L"].rotation_euler = (user_elbow, 0.0, 0.0)  # un-keyed
    return obj


def _channels(obj):
    """Every rotation channel of every pose bone, exactly (the user's data)."""
    return [
        (pb.name, tuple(pb.rotation_euler), tuple(pb.rotation_quaternion),
         tuple(pb.rotation_axis_angle))
        for pb in obj.pose.bones
    ]  # fmt: skip


def test_live_evaluation_is_one_way_and_shows_the_solved_pose():
    obj = _arm_with_goal(0.1)
    scene = bpy.context.scene
    forearm = obj.pose.bones["forearm.L"]
    channels = _channels(obj)
    keys = bpy.data.actions[:]
    ev = _live(obj, 30)
    assert ev.drives_pose
    # The user's un-keyed pose and keys are input only: not one channel changed.
    assert _channels(obj) == channels and bpy.data.actions[:] == keys
    assert forearm.rotation_euler.x == np.float32(0.1)
    assert not [k for k in obj.keys() if k.startswith("hj_")]  # no bookkeeping on the object
    # The solved pose is shown: the result's elbow moved away from the user's 0.1 towards
    # the goal, and the overlay draws the solved forearm from its solved head to its tail.
    res = evaluation.last_result(obj)
    elbow = [d for d, (b, a) in enumerate(ev.rig.dof_labels) if b == "forearm.L" and a == "X"][0]
    assert abs(res.outputs["angles"][elbow] - 0.1) > 1e-3
    from halfjoint_fatigue import overlay

    positions, colors = overlay.build_arrays(scene)
    b = [x.name for x in ev.rig.bones].index("forearm.L")
    head, tail = res.bone_heads_world[b], res.bone_tails_world[b]
    pairs = positions.reshape(-1, 2, 3)
    assert np.any(np.all(np.abs(pairs - np.array([head, tail])) < 1e-5, axis=(1, 2)))
    # The drawn solved skeleton reaches the goal (the IK task's target, 1 mm tolerance).
    goal = np.array(bpy.data.objects["Goal"].matrix_world.translation)
    assert np.linalg.norm(tail - goal) < 1e-3
    _edit_signal(scene, [obj])
    assert max(ev.cache) == 30  # the evaluation wrote nothing, so there is no edit to see
    first = ev.cache[1]["angles"].copy()
    # Computing again from the start, or after a reload, reads the same user's pose.
    evaluation.invalidate_from(obj, 1)
    scene.frame_set(30)
    np.testing.assert_array_equal(ev.cache[1]["angles"], first)
    evaluation.invalidate_all()  # what loading a file does
    scene.frame_set(30)
    np.testing.assert_array_equal(session.get().evaluators[obj.name].cache[1]["angles"], first)
    # A bake after live scrubbing starts from the user's pose too.
    job = bake.BakeJob(scene, obj, 1, 30)
    job.run(report=None)
    np.testing.assert_array_equal(job.outputs[0]["angles"], first)


def test_hand_edit_of_an_unkeyed_channel_is_the_new_input():
    obj = _arm_with_goal(0.1)
    scene = bpy.context.scene
    ev = _live(obj, 30)
    first = ev.cache[1]["angles"].copy()
    obj.pose.bones["forearm.L"].rotation_euler.x = 0.5
    _edit_signal(scene, [obj])
    assert not ev.cache
    scene.frame_set(30)
    assert not np.array_equal(ev.cache[1]["angles"], first)
    assert obj.pose.bones["forearm.L"].rotation_euler.x == np.float32(0.5)  # still the user's


def test_switching_back_from_a_bake_restores_the_users_unkeyed_pose():
    obj = _arm_with_goal(0.1)
    scene = bpy.context.scene
    forearm = obj.pose.bones["forearm.L"]
    ev = _live(obj, 30)
    assert forearm.rotation_euler.x == np.float32(0.1)  # live evaluation wrote nothing
    job = bake.BakeJob(scene, obj, 1, 30)
    job.run(report=None)
    scene.frame_set(30)
    assert abs(forearm.rotation_euler.x - 0.1) > 1e-3  # the baked keys drive it now
    bake.use_original_action(obj)
    assert abs(forearm.rotation_euler.x - 0.1) < 1e-6
    # A cancelled bake leaves the user's pose, and putting it back is no hand edit.
    evaluation.invalidate_all()
    ev = _live(obj, 30)
    job = bake.BakeJob(scene, obj, 1, 30)
    job.start()
    job.step(5)
    job.cancel()
    assert forearm.rotation_euler.x == np.float32(0.1)
    _edit_signal(scene, [obj])
    assert max(ev.cache) == 30


def test_toggling_live_keeps_the_cache_and_shows_the_frame_at_once():
    obj = rigs.loaded_arm()
    ev = _live(obj, 40)
    scene = bpy.context.scene
    scene.halfjoint.live = False
    assert session.get().evaluators.get(obj.name) is ev and max(ev.cache) == 40
    scene.frame_set(50)  # not evaluated: live is off
    assert evaluation.last_result(obj).frame == 40
    scene.halfjoint.live = True  # evaluates the current frame from the cache on
    assert session.get().evaluators.get(obj.name) is ev
    assert evaluation.last_result(obj).frame == 50 and max(ev.cache) == 50
