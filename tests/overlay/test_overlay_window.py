"""The fatigue arcs in a REAL Blender window (Xvfb, Mesa llvmpipe): run as a script,

    xvfb-run -a -s "-screen 0 1280x720x24" blender --factory-startup --python-exit-code 1 \
        --python tests/overlay/test_overlay_window.py

(scripts/test.sh runs it after tests/blender/run_pytest_in_blender.py with
HALFJOINT_PATHS_ONLY=1; alone it sets up the same paths itself). Exit code 0 = pass.

The arm scene (sample_scenes/arm_lift.blend) is posed by keys into a curl hold with a 4 kg
dumbbell, so fatigue rises with the frame. The 3D view looks along the flexion axis; the
script screenshots it at a low- and a high-fatigue frame with the overlay on, and again
with it off, then checks from the pixels that the arc colours sit on circles around the
projected joints only when on, and that the arcs' angular extent grows with the fatigue
(and roughly matches pi * fatigue). It also runs the sidebar panels' draw in the window.
Screenshots go to $HALFJOINT_ARTIFACTS (default tests/artifacts/overlay). They come from
``screen.screenshot_area``; where that read of the GL front buffer comes back black (Mesa 25
on Debian 13, i.e. the Blender 4.3 run of scripts/blender_chroot.sh 4.3 overlay) the same rectangle
is read from the X server, which shows the real window (window_pixels.screenshot_area).
"""

import math
import os
import shutil
import sys
import traceback

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import window_harness as wh  # noqa: E402
from window_harness import check  # noqa: E402
from window_pixels import load_pixels, screenshot_area  # noqa: E402

SCENE = os.path.join(wh.ROOT, "sample_scenes", "arm_lift.blend")
LOW_FRAME, HIGH_FRAME = 40, 280
SHOULDER_DEG, ELBOW_DEG = 35.0, 75.0  # the scene's curl hold

results = {}


# --------------------------------------------------------------------------- scene
def build_scene():
    bpy.ops.wm.open_mainfile(filepath=SCENE, load_ui=False)
    scene = bpy.context.scene
    arm = bpy.data.objects["ArmRig"]
    # Keyed angles instead of the IK goal: the same hold, whatever the solver does (an IK
    # constraint, even muted, would make the add-on drive the pose).
    for pb in arm.pose.bones:
        for c in list(pb.constraints):
            pb.constraints.remove(c)
    keys = {"DEF-upper_arm.R": SHOULDER_DEG, "DEF-forearm.R": ELBOW_DEG}
    for name, deg in keys.items():
        pb = arm.pose.bones[name]
        pb.rotation_mode = "XYZ"
        for frame, angle in ((1, 0.0), (20, deg), (scene.frame_end, deg)):
            pb.rotation_euler = (math.radians(angle), 0.0, 0.0)
            pb.keyframe_insert("rotation_euler", frame=frame)
    scene.halfjoint.armature = arm
    scene.halfjoint.live = True
    bpy.context.view_layer.objects.active = arm
    return scene, arm


def frame_view(area):
    from mathutils import Euler

    space = area.spaces.active
    space.show_region_ui = False
    space.show_region_toolbar = False
    r3d = space.region_3d
    r3d.view_perspective = "ORTHO"
    # Looking from -X towards +X, along the arm's flexion axis: the arcs appear as arcs.
    r3d.view_rotation = Euler((math.pi / 2, 0.0, -math.pi / 2)).to_quaternion()
    r3d.view_location = (-0.18, 0.1, 1.2)
    r3d.view_distance = 0.9


# --------------------------------------------------------------------------- pixels
def screenshot(name):
    path, source = screenshot_area(name, wh.ARTIFACTS)
    results.setdefault("shot_source", source)
    if source != "screen.screenshot_area":
        results["shot_source"] = source
    return path


def arc_mask(px):
    """Pixels in the arcs' green-yellow-red family (blue channel low, red or green high)."""
    import numpy as np

    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return (np.maximum(r, g) > 0.55) & (b < 0.3) & (np.maximum(r, g) - b > 0.4)


def joint_measures(scene, arm):
    """Projected centre and radius (pixels, area image coordinates) of each dof's circle."""
    import numpy as np
    from bpy_extras.view3d_utils import location_3d_to_region_2d
    from halfjoint_fatigue import overlay

    window, area, region = wh.view3d()
    r3d = area.spaces.active.region_3d
    res = overlay.result_for(arm)
    cache = overlay._state.rigs[arm.name]
    # The overlay's own per-dof centres and radii at the current pose (what it drew).
    origins, _axes, _refs, radii = overlay._rig_arrays(
        arm, res, cache, scene.halfjoint_overlay, scene
    )[:4]
    off = np.array([region.x - area.x, region.y - area.y])
    out = []
    for o, radius in zip(origins, radii, strict=True):
        # The circles lie in the YZ plane (flexion axis X): world Z is in their plane.
        p0 = np.array(location_3d_to_region_2d(region, r3d, o))
        p1 = np.array(location_3d_to_region_2d(region, r3d, o + radius * np.array([0, 0, 1.0])))
        out.append((p0 + off, float(np.linalg.norm(p1 - p0))))
    return out


def angular_coverage(mask, centre, radius_px, bin_deg=4.0):
    """Degrees of the circle around ``centre`` covered by arc pixels (an annulus)."""
    import numpy as np

    ys, xs = np.nonzero(mask)
    dx, dy = xs - centre[0], ys - centre[1]
    dist = np.hypot(dx, dy)
    near = (dist > 0.8 * radius_px) & (dist < 1.2 * radius_px)
    if not near.any():
        return 0.0, 0
    ang = np.degrees(np.arctan2(dy[near], dx[near])) % 360.0
    bins = np.unique((ang // bin_deg).astype(int))
    return len(bins) * bin_deg, int(near.sum())


# --------------------------------------------------------------------------- steps
def step_frame(frame):
    def run():
        scene = bpy.context.scene
        scene.halfjoint_overlay.show_overlay = True
        # Arcs only: labels and the legend (text, a colour ramp) are checked on the full
        # body (test_fullbody_window.py); here every added pixel must be an arc's.
        scene.halfjoint_overlay.show_labels = False
        scene.halfjoint_overlay.show_legend = False
        scene.frame_set(frame)
        from halfjoint_fatigue import overlay

        overlay.request_rebuild(scene)

    return run


def step_shot(name):
    def run():
        import numpy as np
        from halfjoint_fatigue import overlay

        scene = bpy.context.scene
        arm = scene.halfjoint.armature
        res = overlay.result_for(arm)
        path = screenshot(name)
        mask = arc_mask(load_pixels(path))
        joints = joint_measures(scene, arm)
        cov = []
        near_total = 0
        for d, (centre, rpx) in enumerate(joints):
            deg, n = angular_coverage(mask, centre, rpx)
            f = res.fatigue[2 * d : 2 * d + 2]
            cov.append(deg)
            near_total += n
            print(
                f"{name}: frame {res.frame} dof {d} {res.dof_bone_names[d]} f={np.round(f, 3)} "
                f"centre={np.round(centre, 1)} r={rpx:.1f}px coverage={deg:.0f} deg "
                f"(expected {180.0 * float(np.sum(f)):.0f}) pixels={n}"
            )
        results[name] = {
            "coverage": cov,
            "fatigue": np.array(res.fatigue, dtype=float),
            "near": near_total,
            "total": int(mask.sum()),
            "path": path,
            "batch": 0 if overlay._state.positions is None else len(overlay._state.positions),
        }

    return run


def step_overlay_off():
    bpy.context.scene.halfjoint_overlay.show_overlay = False


def step_panels():
    """Runs every sidebar panel's draw with a real layout (in a popup of the window)."""
    from halfjoint_fatigue import panel

    window, area, region = wh.view3d()
    arm = bpy.context.scene.halfjoint.armature
    arm.data.bones.active = arm.data.bones["DEF-forearm.R"]
    errors = []
    drawn = []

    class Holder:
        def __init__(self, layout):
            self.layout = layout

    def draw(menu, context):
        for cls in panel.CLASSES:
            try:
                if hasattr(cls, "poll") and not cls.poll(context):
                    continue
                holder = Holder(menu.layout.column())
                if hasattr(cls, "draw_header"):
                    cls.draw_header(holder, context)
                cls.draw(holder, context)
                drawn.append(cls.__name__)
            except Exception:  # collect, report all
                errors.append(f"{cls.__name__}: {traceback.format_exc()}")

    for mode in ("OBJECT", "POSE"):
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.object.mode_set(mode=mode)
            bpy.context.window_manager.popup_menu(draw, title="panels")
    # The load's own settings: the dumbbell active (its panel polls on a non-armature).
    view_layer = bpy.context.view_layer
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.object.mode_set(mode="OBJECT")
        view_layer.objects.active = bpy.data.objects["Dumbbell"]
        bpy.context.window_manager.popup_menu(draw, title="panels")
        view_layer.objects.active = arm
    for e in errors:
        print(e)
    results["panels"] = (drawn, errors)


def step_finish():
    import numpy as np

    low, high, off = results["low_on"], results["high_on"], results["high_off"]
    print(f"Blender {bpy.app.version_string}; screenshots read from {results['shot_source']}")
    f_low, f_high = low["fatigue"], high["fatigue"]
    check(
        float(np.max(f_high)) > float(np.max(f_low)) + 0.1,
        f"fatigue rises: max {np.max(f_low):.3f} at {LOW_FRAME} -> {np.max(f_high):.3f} at "
        f"{HIGH_FRAME}",
    )
    check(high["batch"] > 0 and low["batch"] > 0, "the overlay batch is built")
    check(high["near"] > 40, f"arc colours near the joints with the overlay on ({high['near']})")
    check(off["near"] < 5, f"no arc colours near the joints with it off ({off['near']})")
    added = high["total"] - off["total"]  # the selected rig's orange outline is in both
    check(
        added <= 1.1 * high["near"] + 50,
        f"what the overlay adds ({added} px) lies near the joints ({high['near']} px)",
    )
    for d in range(len(high["coverage"])):
        grow = high["coverage"][d] - low["coverage"][d]
        expected = 180.0 * (
            float(np.sum(f_high[2 * d : 2 * d + 2])) - np.sum(f_low[2 * d : 2 * d + 2])
        )
        if expected > 15.0:
            check(
                grow > 0.5 * expected, f"dof {d}: extent grows by {grow:.0f} deg (~{expected:.0f})"
            )
        for name, r in (("low", low), ("high", high)):
            exp = 180.0 * float(np.sum(r["fatigue"][2 * d : 2 * d + 2]))
            check(
                abs(r["coverage"][d] - exp) < 30.0,
                f"dof {d} {name}: extent {r['coverage'][d]:.0f} deg ~ pi*f = {exp:.0f} deg",
            )
    drawn, errors = results["panels"]
    check(not errors, f"panels draw without errors ({len(drawn)} draws)")
    check(
        {"HALFJOINT_PT_fatigue_bone", "HALFJOINT_PT_fatigue_object"} <= set(drawn),
        "the bone and object settings panels drew",
    )
    from halfjoint_fatigue import gpu_compat, overlay

    shader, is_polyline = gpu_compat.line_shader()
    check(
        shader is not None and overlay._state.draw_calls > 0,
        f"the draw callback drew ({overlay._state.draw_calls} draws, "
        f"{'polyline' if is_polyline else 'plain'} line shader)",
    )
    check(not overlay.last_error(), f"no overlay error ({overlay.last_error()!r})")
    if os.environ.get("HALFJOINT_UPDATE_DOCS_IMAGE") == "1" and not wh.failures:
        dst = os.path.join(wh.ROOT, "docs", "images", "overlay.png")
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        shutil.copyfile(low["path"], dst)  # mid-hold: two colours, one arc nearly full
        print(f"copied {low['path']} -> {dst}")
    wh.finish()


def main():
    wh.start(
        build_scene,
        [
            # After open_mainfile the old window pointers are stale: look the view up anew.
            lambda: frame_view(wh.view3d()[1]),
            step_frame(LOW_FRAME),
            step_shot("low_on"),
            step_frame(HIGH_FRAME),
            step_shot("high_on"),
            step_overlay_off,
            step_shot("high_off"),
            step_panels,
            step_finish,
        ],
        delay=0.6,
    )


main()
