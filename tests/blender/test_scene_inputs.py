"""scene_inputs: every add-on property read through one strict reader.

A bad value is a ValueError naming the object, the property and the value, raised when the
rig is read (before any frame); a good value still gives the numbers it gave before.
"""

import math
import os
import subprocess
import sys

import bpy
import numpy as np
import pytest
import rigs
from halfjoint_fatigue import bake, evaluation, rig_mapping, scene_inputs

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
ARM_LIFT = os.path.join(ROOT, "sample_scenes", "arm_lift.blend")


def _read(obj):
    return rig_mapping.read_rig(obj, bpy.context.scene)


def _refused(obj, *words):
    with pytest.raises(ValueError) as exc:
        _read(obj)
    msg = str(exc.value)
    for w in words:
        assert w in msg, msg
    return msg


def _goal(name="Goal", **props):
    ob = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(ob)
    ob.location = (0.2, 0.5, 1.2)
    for k, v in props.items():
        ob[k] = v
    return ob


# -- supports: booleans are booleans ---------------------------------------------------------


@pytest.mark.parametrize("bad", ["False", "True", "yes", 2, -1, 0.5, [1]])
def test_support_must_be_a_boolean(bad):
    obj = rigs.loaded_arm()
    obj.pose.bones["hand.L"]["halfjoint_support"] = bad
    _refused(obj, "'hand.L'", "'Arm'", "halfjoint_support", "boolean", repr(bad)[:6])


@pytest.mark.parametrize("good, is_support", [(True, True), (1, True), (1.0, True), (0, False)])
def test_support_booleans_and_0_1(good, is_support):
    obj = rigs.loaded_arm()
    obj.pose.bones["hand.L"]["halfjoint_support"] = good
    rig = _read(obj)
    assert [rig.bones[i].name for i, _ in rig.supports] == (["hand.L"] if is_support else [])


# -- loads and forces -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "prop, bad, words",
    [
        ("halfjoint_load_kg", "2", ["a number", "'2'"]),
        ("halfjoint_load_kg", math.nan, ["finite", "nan"]),
        ("halfjoint_load_kg", math.inf, ["finite", "inf"]),
        ("halfjoint_load_kg", -1.0, ["[0, 10000]", "-1.0"]),
        ("halfjoint_load_kg", 1e9, ["[0, 10000]", "1000000000.0"]),
        ("halfjoint_load_kg", [1.0, 2.0], ["a number", "[1.0, 2.0]"]),
        ("halfjoint_force_n", "10", ["a number", "'10'"]),
        ("halfjoint_force_n", 1e300, ["[-1e+06, 1e+06]", "1e+300"]),
        ("halfjoint_force_direction", [0.0, 0.0, 0.0], ["non-zero", "[0.0, 0.0, 0.0]"]),
        ("halfjoint_force_direction", [1.0, 0.0], ["3 finite numbers", "[1.0, 0.0]"]),
        ("halfjoint_force_direction", "down", ["3 numbers", "'down'"]),
        ("halfjoint_force_direction", [1.0, math.nan, 0.0], ["3 finite numbers", "nan"]),
    ],
)
def test_bad_load_values_name_object_property_value(prop, bad, words):
    obj = rigs.loaded_arm()
    w = bpy.context.scene.objects["Weight"]
    w[prop] = bad
    if prop == "halfjoint_force_direction":
        w["halfjoint_force_n"] = 10.0
    _refused(obj, "object 'Weight'", prop, *words)


def test_force_direction_is_checked_without_a_force_too():
    obj = rigs.loaded_arm()
    bpy.context.scene.objects["Weight"]["halfjoint_force_direction"] = "up"
    _refused(obj, "'Weight'", "halfjoint_force_direction", "'up'")


def test_addon_load_nan_is_refused():
    obj = rigs.loaded_arm()
    w = bpy.context.scene.objects["Weight"]
    w.halfjoint.force_n = math.nan  # Blender's FloatProperty lets nan through
    _refused(obj, "'Weight'", "halfjoint.force_n", "nan")


def test_load_on_a_missing_bone_is_an_error():
    obj = rigs.loaded_arm()
    w = bpy.context.scene.objects["Weight"]
    w.parent_bone = "no_such_bone"
    _refused(obj, "'Weight'", "'no_such_bone'", "'Arm'")


def test_good_loads_give_the_same_force_as_before():
    obj = rigs.loaded_arm(load_kg=2.0)
    scene = bpy.context.scene
    w = scene.objects["Weight"]
    w["halfjoint_force_n"] = 5
    w["halfjoint_force_direction"] = [0, 3, 4]  # ints are numbers; normalised to (0, .6, .8)
    rig = _read(obj)
    (f,) = rig_mapping.read_load_forces(obj, scene, rig)
    # gravity on 2 kg plus 5 N along (0, 0.6, 0.8): from first principles
    np.testing.assert_allclose(f, (0.0, 3.0, -2.0 * 9.81 + 4.0), atol=1e-9)


# -- goals -------------------------------------------------------------------------------------


def test_goal_naming_a_missing_bone_is_an_error_not_dropped():
    obj = rigs.loaded_arm()
    _goal(halfjoint_goal_bone="hand.R")
    _refused(obj, "object 'Goal'", "halfjoint_goal_bone", "'hand.R'", "'Arm'")


def test_addon_goal_naming_a_missing_bone_is_an_error():
    obj = rigs.loaded_arm()
    g = _goal()
    g.halfjoint.goal_bone = "hnad.L"
    _refused(obj, "object 'Goal'", "halfjoint.goal_bone", "'hnad.L'")


def test_goal_of_another_armature_belongs_to_it():
    obj = rigs.loaded_arm()
    other = rigs.build(rigs.armature("Other"), [("hand.R", None, (0, 0, 0), (0, 0.1, 0))])
    _goal(halfjoint_goal_bone="hand.R")
    assert _read(obj).tasks == []
    tasks = rig_mapping.read_rig(other, bpy.context.scene).tasks
    assert [t.target_object for t in tasks] == ["Goal"]


@pytest.mark.parametrize(
    "prop, bad, words",
    [
        ("halfjoint_priority", 1.5, ["integer", "1.5"]),
        ("halfjoint_priority", -1, ["integer in [0, 1000]", "-1"]),
        ("halfjoint_priority", "1", ["integer", "'1'"]),
        ("halfjoint_priority", 10**9, ["integer in [0, 1000]", "1000000000"]),
        ("halfjoint_goal_weight", 0.0, ["(0, 1e+06]", "0.0"]),
        ("halfjoint_goal_weight", math.nan, ["finite", "nan"]),
        ("halfjoint_chain_count", -2, ["integer in [0, 255]", "-2"]),
        ("halfjoint_goal_bone", 3, ["a string", "3"]),
    ],
)
def test_bad_goal_settings(prop, bad, words):
    obj = rigs.loaded_arm()
    g = _goal(halfjoint_goal_bone="hand.L")
    g[prop] = bad
    _refused(obj, "object 'Goal'", prop, *words)


def test_goal_chain_is_to_the_root_or_its_count():
    obj = rigs.loaded_arm()
    g = _goal(halfjoint_goal_bone="forearm.L", halfjoint_priority=2.0)  # integral float: 2
    rig = _read(obj)
    (t,) = rig.tasks
    assert t.priority == 2 and t.weight == 1.0
    assert [rig.bones[i].name for i in t.chain] == ["forearm.L", "upper_arm.L", "spine"]
    g["halfjoint_chain_count"] = 1
    (t,) = _read(obj).tasks
    assert [rig.bones[i].name for i in t.chain] == ["forearm.L"] and t.chain_count == 1
    del g["halfjoint_chain_count"]
    g.halfjoint.goal_bone = "hand.L"  # the add-on's settings win over the custom property
    g.halfjoint.goal_chain_count = 2
    (t,) = _read(obj).tasks
    assert [rig.bones[i].name for i in t.chain] == ["hand.L", "forearm.L"]


def test_ik_subtarget_missing_bone_is_an_error():
    obj = rigs.loaded_arm()
    other = rigs.build(rigs.armature("Target"), [("tip", None, (0, 0, 0), (0, 0.1, 0))])
    con = obj.pose.bones["forearm.L"].constraints.new("IK")
    con.target = other
    con.subtarget = "tip"
    assert _read(obj).tasks[0].target_bone == "tip"
    other.data.bones["tip"].name = "tip2"  # the constraint keeps the old name
    if con.subtarget == "tip":
        _refused(obj, "'forearm.L'", "IK constraint", "'tip'", "'Target'")


# -- bone settings ----------------------------------------------------------------------------


def test_bone_mass_and_strength_overrides_are_checked():
    obj = rigs.loaded_arm()
    pb = obj.pose.bones["forearm.L"]
    pb.halfjoint.mass_override = True
    pb.halfjoint.mass = math.nan
    _refused(obj, "'forearm.L'", "halfjoint.mass", "nan")
    pb.halfjoint.mass = 1.5
    pb.halfjoint.strength_actions = "X+=elbow_flexion X-elbow_extension"
    _refused(obj, "'forearm.L'", "halfjoint.strength_actions", "'X-elbow_extension'")
    pb.halfjoint.strength_actions = "X+=elbow_flexion, X-=elbow_extension"
    rig = _read(obj)
    fore = next(b for b in rig.bones if b.name == "forearm.L")
    assert fore.mass == 1.5
    assert fore.actions[fore.axis_labels.index("X")] == ("elbow_flexion", "elbow_extension")


# -- scene settings ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, bad, words",
    [
        ("time_scale", math.inf, ["halfjoint.time_scale", "finite"]),  # stored as FLT_MAX
        ("time_scale", math.nan, ["halfjoint.time_scale", "finite", "nan"]),
        ("time_scale", 1e7, ["halfjoint.time_scale", "(0, 1e+06]"]),
        ("body_mass", math.nan, ["halfjoint.body_mass", "nan"]),
        ("w_rest", math.inf, ["halfjoint.w_rest", "finite"]),
    ],
)
def test_bad_scene_settings_before_any_frame(name, bad, words):
    obj = rigs.loaded_arm()
    scene = bpy.context.scene
    setattr(scene.halfjoint, name, bad)
    with pytest.raises(ValueError) as exc:
        bake.BakeJob(scene, obj, 1, 5).run(report=None)
    for w in ["scene", *words]:
        assert w in str(exc.value), str(exc.value)


# -- 0 rotational dofs: an error, not a native crash (UI through the real frame handler) ------

ZERO_DOF_SCRIPT = r"""
import sys, bpy
sys.path[:0] = [{rigs_dir!r}]
import addon_utils
addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=lambda e: (_ for _ in ()).throw(e))
import rigs
from halfjoint_fatigue import evaluation, session
bpy.ops.wm.read_homefile(use_empty=True)
kind = {kind!r}
obj = rigs.loaded_arm()
if kind == "no_bones":
    obj = rigs.armature("Empty")
    bpy.context.scene.halfjoint.armature = obj
elif kind == "locked":
    for pb in obj.pose.bones:
        pb.lock_rotation = (True, True, True)
elif kind == "disabled":
    for pb in obj.pose.bones:
        pb.halfjoint.enabled = False
scene = bpy.context.scene
scene.halfjoint.live = True  # the update callback evaluates the current frame
print("AFTER LIVE:", session.get().status.error)
scene.frame_set(5)  # the real frame_change_post handler
scene.frame_set(6)
print("STATUS:", session.get().status.error)
print("RESULT:", evaluation.last_result(obj))
"""


@pytest.mark.parametrize("kind", ["no_bones", "locked", "disabled"])
def test_zero_dof_rig_live_is_harmless_and_says_why(tmp_path, kind):
    script = tmp_path / "zero.py"
    script.write_text(ZERO_DOF_SCRIPT.format(rigs_dir=HERE, kind=kind))
    env = dict(os.environ)
    r = subprocess.run(
        [bpy.app.binary_path, "--background", "--factory-startup", "--python-exit-code", "1"]
        + ["--python", os.path.join(HERE, "run_pytest_in_blender.py"), "--python", str(script)],
        capture_output=True,
        text=True,
        env=dict(env, HALFJOINT_PATHS_ONLY="1"),
        timeout=300,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out  # a crash (SIGSEGV) would be -11
    status = next(line for line in r.stdout.splitlines() if line.startswith("STATUS:"))
    assert "has no rotational dofs" in status and "nothing to compute" in status, out
    why = "it has no bones" if kind == "no_bones" else "locked or its Dofs (halfjoint.enabled) off"
    assert why in status, status
    assert "AFTER LIVE: evaluation failed" in r.stdout, out
    assert "RESULT: None" in r.stdout


def test_zero_dof_read_rig_message():
    obj = rigs.loaded_arm()
    for pb in obj.pose.bones:
        pb.lock_rotation = (True, True, True)
    _refused(obj, "armature 'Arm' has no rotational dofs", "nothing to compute")
    assert scene_inputs.rotational_dof_count(obj) == 0


# -- the goal-empty chain on the paper's arm (sample_scenes/arm_lift.blend) -------------------


def _arm_lift_reach(use_ik):
    bpy.ops.wm.open_mainfile(filepath=ARM_LIFT, load_ui=False)
    evaluation.invalidate_all()
    scene = bpy.context.scene
    obj = scene.objects["ArmRig"]
    # A reachable target: where the hand's tail is with shoulder 0.7 and elbow 0.9 rad.
    ua, fa = obj.pose.bones["DEF-upper_arm.R"], obj.pose.bones["DEF-forearm.R"]
    obj.animation_data.action = None
    ua.rotation_euler.x, fa.rotation_euler.x = 0.7, 0.9
    bpy.context.view_layer.update()
    target = obj.matrix_world @ obj.pose.bones["DEF-hand.R"].tail
    ua.rotation_euler.x = fa.rotation_euler.x = 0.0
    goal = bpy.data.objects.new("Reach", None)
    scene.collection.objects.link(goal)
    goal.location = target
    if use_ik:
        con = obj.pose.bones["DEF-hand.R"].constraints.new("IK")
        con.target = goal
        con.use_tail = True
        con.chain_count = 0
    else:
        goal["halfjoint_goal_bone"] = "DEF-hand.R"
    bpy.context.view_layer.update()
    job = bake.BakeJob(scene, obj, 1, 48)
    job.run(report=None)
    return job


def test_goal_empty_on_arm_lift_bakes_and_reaches_like_the_ik_constraint():
    goal = _arm_lift_reach(use_ik=False)
    (t,) = goal.rig.tasks
    names = [goal.rig.bones[i].name for i in t.chain]
    assert names == ["DEF-hand.R", "DEF-forearm.R", "DEF-upper_arm.R", "DEF-spine.003"]
    err_goal = goal.outputs[-1]["task_errors"][0]
    ik = _arm_lift_reach(use_ik=True)
    err_ik = ik.outputs[-1]["task_errors"][0]
    assert err_goal < 1e-3 and err_ik < 1e-3  # metres: the target is reachable by design
    # Same task, same chain, same solver: the same angles (up to float round-off).
    np.testing.assert_allclose(goal.outputs[-1]["angles"], ik.outputs[-1]["angles"], atol=1e-6)
    np.testing.assert_allclose(goal.outputs[-1]["angles"], [0.7, 0.9], atol=2e-3)


if __name__ == "__main__":
    sys.exit("run with tests/blender/run_pytest_in_blender.py")
