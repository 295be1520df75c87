"""The overlay's geometry as built from the evaluation cache (runs in --background too).

The window tests (tests/overlay) check the pixels; these check the arrays the draw
callback gets: arcs on circles around the joints, the radius factor, the bone filters,
following the pose between evaluations, and dimming for a result of another frame.
"""

import bpy
import numpy as np
import rigs
from halfjoint_fatigue import compat, evaluation, overlay


def _live_arm(frame=60):
    obj = rigs.loaded_arm(load_kg=4.0)
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(frame)
    settings = scene.halfjoint_overlay
    settings.show_overlay = True
    settings.show_everything = True  # the detailed view: every arc of every dof
    settings.show_guide = False
    settings.bones = "ALL"
    return obj, scene, settings


def _circles(obj, scene, settings):
    """(origins, radii) per dof, as the overlay computes them at the current pose."""
    res = evaluation.last_result(obj)
    overlay.build_arrays(scene)  # makes the per-rig cache
    cache = overlay._state.rigs[obj.name]
    origins, _axes, _refs, radii = overlay._rig_arrays(obj, res, cache, settings, scene)[:4]
    return np.asarray(origins), np.asarray(radii)


def _on_circle(positions, origins, radii):
    """Per vertex: the dof whose circle it lies on (-1: none), to 1e-4 of the radius."""
    d = np.linalg.norm(positions[:, None, :] - origins[None, :, :], axis=2)
    err = np.abs(d - radii[None, :]) / radii[None, :]
    best = np.argmin(err, axis=1)
    return np.where(err[np.arange(len(positions)), best] < 1e-4, best, -1)


def test_no_arrays_when_the_overlay_is_off():
    _, scene, settings = _live_arm()
    settings.show_overlay = False
    assert overlay.build_arrays(scene) == (None, None)


def test_every_vertex_lies_on_its_joints_circle_and_the_radius_factor_scales_it():
    obj, scene, settings = _live_arm()
    positions, colors = overlay.build_arrays(scene)
    assert positions is not None and len(positions) > 0 and len(colors) == len(positions)
    origins, radii = _circles(obj, scene, settings)
    on = _on_circle(positions, origins, radii)
    assert np.all(on >= 0)
    fatigue = evaluation.last_result(obj).fatigue.reshape(-1, 2).sum(axis=1)
    assert set(on) == set(np.flatnonzero(fatigue > 0.01))  # arcs where there is fatigue
    settings.radius_factor *= 2.0
    doubled, _ = overlay.build_arrays(scene)
    origins2, radii2 = _circles(obj, scene, settings)
    np.testing.assert_allclose(radii2, 2.0 * radii, rtol=1e-6)
    assert np.all(_on_circle(doubled, origins2, radii2) >= 0)


def test_selected_bones_and_fatigue_level_filters():
    obj, scene, settings = _live_arm()
    all_positions, _ = overlay.build_arrays(scene)
    origins, radii = _circles(obj, scene, settings)
    res = evaluation.last_result(obj)
    settings.bones = "SELECTED"
    for b in obj.data.bones:
        compat.set_bone_selected(obj, b.name, False)
    positions, _ = overlay.build_arrays(scene)
    assert positions is None or len(positions) == 0
    compat.set_bone_selected(obj, "forearm.L", True)
    positions, _ = overlay.build_arrays(scene)
    forearm = {d for d, n in enumerate(res.dof_bone_names) if n == "forearm.L"}
    assert len(positions) > 0 and set(_on_circle(positions, origins, radii)) <= forearm
    settings.bones = "ABOVE"
    settings.fatigue_level = float(np.max(res.fatigue)) + 0.01
    positions, _ = overlay.build_arrays(scene)
    assert positions is None or len(positions) == 0
    settings.fatigue_level = 0.0
    positions, _ = overlay.build_arrays(scene)
    assert len(positions) == len(all_positions)


def test_arcs_follow_the_pose_between_evaluations_and_dim_for_another_frame():
    obj = rigs.loaded_arm(load_kg=4.0)
    scene = bpy.context.scene
    settings = scene.halfjoint_overlay
    settings.show_overlay, settings.show_guide = True, False
    settings.show_everything = True
    scene.frame_set(60)
    assert bpy.ops.halfjoint.evaluate() == {"FINISHED"}  # live off: one evaluated frame
    before, colors = overlay.build_arrays(scene)
    obj.pose.bones["upper_arm.L"].rotation_euler.x += 0.4
    bpy.context.view_layer.update()
    after, _ = overlay.build_arrays(scene)
    origins, radii = _circles(obj, scene, settings)
    assert len(after) == len(before) and not np.allclose(after, before, atol=1e-4)
    assert np.all(_on_circle(after, origins, radii) >= 0)  # on the moved joints' circles
    scene.frame_set(scene.frame_current + 1)  # the result is of another frame now
    _, stale = overlay.build_arrays(scene)
    np.testing.assert_allclose(
        stale[:, 3].max(), settings.opacity * overlay.STALE_ALPHA * colors[:, 3].max(), rtol=1e-5
    )


def _rings_and_arcs(positions, colors, origins, radii):
    """(dofs with a guide ring, dofs with an arc): rings are the faint vertices."""
    on = _on_circle(positions, origins, radii)
    faint = colors[:, 3] < 0.5 * colors[:, 3].max()
    return set(on[faint].tolist()) - {-1}, set(on[~faint].tolist()) - {-1}


def test_default_reading_rings_only_for_selected_bones_arcs_above_the_threshold():
    obj = rigs.loaded_arm(load_kg=4.0)
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(60)
    settings = scene.halfjoint_overlay
    assert not settings.show_everything and settings.rings == "SELECTED"
    res = evaluation.last_result(obj)
    for b in obj.data.bones:
        compat.set_bone_selected(obj, b.name, False)
    positions, colors = overlay.build_arrays(scene)
    origins, radii = _circles(obj, scene, settings)
    rings, arcs = _rings_and_arcs(positions, colors, origins, radii)
    assert rings == set(), "no bone selected: no guide ring"
    f = np.asarray(res.fatigue).reshape(-1, 2)
    assert arcs == set(np.flatnonzero(f.max(axis=1) >= settings.arc_threshold).tolist())
    compat.set_bone_selected(obj, "forearm.L", True)
    positions, colors = overlay.build_arrays(scene)
    rings, _ = _rings_and_arcs(positions, colors, origins, radii)
    assert rings == {d for d, n in enumerate(res.dof_bone_names) if n == "forearm.L"}
    # One click back to the detailed view: a ring for every dof.
    settings.show_everything = True
    positions, colors = overlay.build_arrays(scene)
    rings, _ = _rings_and_arcs(positions, colors, origins, radii)
    assert rings == set(range(len(res.dof_bone_names)))


def test_a_pair_with_one_working_side_draws_one_arc():
    obj = rigs.loaded_arm(load_kg=4.0)
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(60)
    settings = scene.halfjoint_overlay
    settings.show_guide = False
    for b in obj.data.bones:
        compat.set_bone_selected(obj, b.name, False)
    res = evaluation.last_result(obj)
    f = np.asarray(res.fatigue)
    settings.arc_threshold = float(np.sort(f)[-1]) - 1e-9  # only the most fatigued one
    positions, _ = overlay.build_arrays(scene)
    origins, radii = _circles(obj, scene, settings)
    h = int(np.argmax(f))
    assert set(_on_circle(positions, origins, radii).tolist()) == {h // 2}
    # Its side only: every vertex on the side the half-joint sweeps to (d+ or d-).
    settings.show_everything = True
    both, _ = overlay.build_arrays(scene)
    assert len(both) > len(positions)


def test_labels_name_the_most_fatigued_in_words_with_percent():
    obj = rigs.loaded_arm(load_kg=4.0)
    scene = bpy.context.scene
    scene.halfjoint.live = True
    scene.frame_set(60)
    settings = scene.halfjoint_overlay
    settings.top_count = 3
    overlay.build_arrays(scene)
    labels = overlay._state.labels
    res = evaluation.last_result(obj)
    f = np.sort(np.asarray(res.fatigue))[::-1]
    assert len(labels) == min(3, int((f > 0).sum()))
    for (_, text, _), fi in zip(labels, f, strict=False):
        assert text.endswith(f"{100 * fi:.0f} %")
    rig = evaluation.rig_model(obj)
    from halfjoint_fatigue.core import half_joint_words

    words = set(half_joint_words.words_for_rig(rig).values())
    assert all(text.rsplit("  ", 1)[0] in words for _, text, _ in labels)
