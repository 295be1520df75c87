"""Loads over time and external forces: keyed masses, forces along world directions."""

import math

import bpy
import numpy as np
import pytest
import rigs
from halfjoint_fatigue import bake, compat, evaluation, rig_mapping, session


def _torques(obj, a=1, b=30):
    job = bake.BakeJob(bpy.context.scene, obj, a, b)
    job.run(report=None)
    out = np.array([o["torque"] for o in job.outputs])
    bake.use_original_action(obj)
    return out


def _arm(load_kg):
    obj = rigs.loaded_arm(load_kg=load_kg)
    return obj, bpy.context.scene.objects["Weight"]


def _fresh():
    bpy.ops.wm.read_homefile(use_empty=True)
    evaluation.invalidate_all()


def test_a_keyed_load_mass_picks_the_weight_up_at_its_key():
    obj, _ = _arm(0.0)
    empty = _torques(obj)
    _fresh()
    obj, _ = _arm(2.0)
    held = _torques(obj)
    assert not np.allclose(empty, held)
    _fresh()
    obj, weight = _arm(0.0)
    for frame, kg in ((1, 0.0), (11, 2.0)):
        weight["halfjoint_load_kg"] = kg
        weight.keyframe_insert('["halfjoint_load_kg"]', frame=frame)
    for fc in compat.all_fcurves(weight.animation_data.action):
        for k in fc.keyframe_points:
            k.interpolation = "CONSTANT"
    keyed = _torques(obj)
    np.testing.assert_allclose(keyed[:10], empty[:10], atol=1e-9)
    np.testing.assert_allclose(keyed[10:], held[10:], atol=1e-9)


@pytest.mark.parametrize(
    "direction, kg_equivalent", [((0.0, 0.0, -1.0), 2.0), ((0.0, 0.0, 1.0), -2.0), (None, 2.0)]
)
def test_an_external_force_along_a_world_direction(direction, kg_equivalent):
    g = rig_mapping.G
    obj, weight = _arm(3.0)
    # 3 kg plus a 2 g-kilogram force down (or up): the same as 5 (or 1) kg.
    weight["halfjoint_force_n"] = 2.0 * g
    if direction is not None:
        weight["halfjoint_force_direction"] = direction
    with_force = _torques(obj)
    _fresh()
    obj, _ = _arm(3.0 + kg_equivalent)
    np.testing.assert_allclose(with_force, _torques(obj), atol=1e-9)


def test_the_force_direction_is_in_the_world_whatever_the_armature_turns():
    obj, weight = _arm(0.0)
    weight["halfjoint_force_n"] = 15.0
    weight["halfjoint_force_direction"] = (0.0, 0.0, -1.0)
    straight = _torques(obj)
    _fresh()
    obj, weight = _arm(0.0)
    obj.rotation_euler.z = math.pi / 2  # the whole figure turned: a downward pull is the same
    weight["halfjoint_force_n"] = 15.0
    weight["halfjoint_force_direction"] = (0.0, 0.0, -1.0)
    bpy.context.view_layer.update()
    np.testing.assert_allclose(_torques(obj), straight, atol=1e-9)
    # A horizontal pull (world +X) is a different load once the figure is turned.
    weight["halfjoint_force_direction"] = (0.0, 1.0, 0.0)
    assert not np.allclose(_torques(obj), straight, atol=1e-3)


@pytest.mark.parametrize(
    "prop, value, message",
    [
        ("halfjoint_force_n", "strong", "halfjoint_force_n must be a number"),
        ("halfjoint_force_direction", (0.0, 0.0, 0.0), "non-zero 3-vector"),
        ("halfjoint_load_kg", -1.0, r"halfjoint_load_kg must be in \[0, 10000\], got -1.0"),
    ],
)
def test_bad_load_settings_name_the_object_and_property(prop, value, message):
    obj, weight = _arm(2.0)
    if prop == "halfjoint_force_direction":
        weight["halfjoint_force_n"] = 10.0
    weight[prop] = value
    action_before = obj.animation_data.action
    with pytest.raises(ValueError, match="'Weight'.*" + message):
        bake.BakeJob(bpy.context.scene, obj, 1, 10).run(report=None)
    # The operator reports it (an error report is a RuntimeError from a script).
    with pytest.raises(RuntimeError, match="'Weight'.*" + message):
        bpy.ops.halfjoint.bake()
    assert obj.animation_data.action == action_before


def test_editing_an_unkeyed_load_by_hand_drops_the_cache():
    obj, weight = _arm(2.0)
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(40)
    ev = session.get().evaluators[obj.name]
    assert max(ev.cache) == 40
    evaluation.on_inputs_changed(scene, [weight])
    assert max(ev.cache) == 40  # nothing changed
    weight["halfjoint_load_kg"] = 3.0
    evaluation.on_inputs_changed(scene, [weight])
    assert not ev.cache
    scene.frame_set(40)
    weight["halfjoint_force_n"] = 5.0
    evaluation.on_inputs_changed(scene, [weight])
    assert not ev.cache


def test_a_keyed_mass_changing_with_the_frame_drops_nothing():
    obj, weight = _arm(0.0)
    for frame, kg in ((1, 0.0), (30, 2.0)):
        weight["halfjoint_load_kg"] = kg
        weight.keyframe_insert('["halfjoint_load_kg"]', frame=frame)
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(40)
    ev = session.get().evaluators[obj.name]
    scene.frame_set(20)  # the keyed value differs from the one at 40
    evaluation.on_inputs_changed(scene, [weight])
    assert max(ev.cache) == 40


def test_the_add_on_force_settings_match_the_custom_properties():
    obj, weight = _arm(1.0)
    weight["halfjoint_force_n"] = 12.0
    weight["halfjoint_force_direction"] = (0.0, -1.0, -1.0)
    by_custom = _torques(obj)
    _fresh()
    obj, weight = _arm(1.0)
    weight.halfjoint.force_n = 12.0
    weight.halfjoint.force_direction = (0.0, -1.0, -1.0)
    np.testing.assert_allclose(_torques(obj), by_custom, atol=1e-9)
    # Set in the add-on, the setting wins over a custom property.
    weight["halfjoint_force_n"] = 500.0
    np.testing.assert_allclose(_torques(obj), by_custom, atol=1e-9)
