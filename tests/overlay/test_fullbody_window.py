"""The overlay's reading defaults on the full-body rig, in a REAL Blender window (Xvfb):

    xvfb-run -a -s "-screen 0 1280x720x24" blender --factory-startup --python-exit-code 1 \
        --python tests/overlay/test_fullbody_window.py

(scripts/test.sh runs every tests/overlay/test_*.py this way). Exit code 0 = pass.

sample_scenes/box_lift.blend (55 bones) evaluated live to frame 120 of the hold, the view
from the scene camera's direction with the body filling it. From screenshots with the
overlay on (no bone selected), with one bone selected and with the overlay off:

- guide rings only for selected bones: none drawn with nothing selected, and selecting
  DEF-upper_arm.R adds pixels only within its rings' projected circles;
- the most fatigued half-joint's arc is drawn where the overlay says (arc-coloured pixels
  along its projected vertices), its screen length is legible (>= MIN_ARC_PX) and its
  line is as wide as Line Width x the UI scale (within 2 px: anti-aliased edges).

Screenshots go to $HALFJOINT_ARTIFACTS (default tests/artifacts/overlay).
"""

import math
import os
import shutil
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import window_harness as wh  # noqa: E402
from window_harness import check  # noqa: E402
from window_pixels import load_pixels, screenshot_area  # noqa: E402

SCENE = os.path.join(wh.ROOT, "sample_scenes", "box_lift.blend")
FRAME = 120
SELECTED = "DEF-upper_arm.R"
MIN_ARC_PX = 12.0  # pixels: an arc one can read the sweep of
shots = {}
geometry = {}


def build_scene():
    bpy.ops.wm.open_mainfile(filepath=SCENE, load_ui=False)
    scene = bpy.context.scene
    arm = scene.halfjoint.armature or next(o for o in scene.objects if o.type == "ARMATURE")
    from halfjoint_fatigue import compat

    for b in arm.data.bones:
        compat.set_bone_selected(arm, b.name, False)
    bpy.context.view_layer.objects.active = arm
    scene.halfjoint.live = True
    return scene, arm


def frame_view():
    _, area, _ = wh.view3d()
    space = area.spaces.active
    space.show_region_ui = False
    space.show_region_toolbar = False
    scene = bpy.context.scene
    r3d = space.region_3d
    r3d.view_perspective = "PERSP"
    r3d.view_rotation = scene.camera.matrix_world.to_quaternion()
    r3d.view_location = (0.0, -0.1, 1.0)
    r3d.view_distance = 2.6


def step_frame():
    from halfjoint_fatigue import overlay

    scene = bpy.context.scene
    scene.frame_set(FRAME)
    overlay.request_rebuild(scene)


def _arrays():
    import numpy as np
    from halfjoint_fatigue import overlay

    if overlay._state.positions is None:
        return np.zeros((0, 3)), np.zeros((0, 4))
    return np.array(overlay._state.positions), np.array(overlay._state.colors)


def step_shot(name):
    def run():
        geometry[name] = _arrays()
        path, _ = screenshot_area(name, wh.ARTIFACTS)
        shots[name] = load_pixels(path)

    return run


def step_select():
    from halfjoint_fatigue import compat, overlay

    scene = bpy.context.scene
    arm = scene.halfjoint.armature or next(o for o in scene.objects if o.type == "ARMATURE")
    compat.set_bone_selected(arm, SELECTED, True)
    overlay.request_rebuild(scene)


def step_labels(show):
    """Labels on or off: their text is drawn in the arcs' colours, so the line width is
    measured on a shot without them."""

    def run():
        from halfjoint_fatigue import overlay

        bpy.context.scene.halfjoint_overlay.show_labels = show
        overlay.request_rebuild(bpy.context.scene)

    return run


def step_overlay_off():
    bpy.context.scene.halfjoint_overlay.show_overlay = False


def _project(points):
    """Area-image pixel coordinates of world points (what the screenshot shows)."""
    import numpy as np
    from bpy_extras.view3d_utils import location_3d_to_region_2d

    _, area, region = wh.view3d()
    r3d = area.spaces.active.region_3d
    off = np.array([region.x - area.x, region.y - area.y])
    return np.array([np.array(location_3d_to_region_2d(region, r3d, p)) + off for p in points])


def _distance_to_segments(q, segments):
    """Smallest distance (px) from point q to segments (n, 2, 2) on screen."""
    import numpy as np

    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    t = np.clip(np.sum((q - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-12), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - q, axis=1)))


def arc_mask(px):
    """Pixels in the arcs' green-yellow-red family (as tests/overlay/test_overlay_window)."""
    import numpy as np

    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return (np.maximum(r, g) > 0.55) & (b < 0.3) & (np.maximum(r, g) - b > 0.4)


def step_check():
    import numpy as np
    from halfjoint_fatigue import gpu_compat, overlay

    scene = bpy.context.scene
    arm = scene.halfjoint.armature or next(o for o in scene.objects if o.type == "ARMATURE")
    settings = scene.halfjoint_overlay
    res = overlay.result_for(arm)
    check(res is not None and res.frame == FRAME, f"live result at frame {FRAME}")
    pos_on, col_on = geometry["on"]
    pos_sel, col_sel = geometry["selected"]
    check(len(pos_on) > 0, f"arcs drawn on the full body ({len(pos_on)} vertices)")

    # Rings: faint vertices (guide alpha) only with a selection, on the selected bone.
    full = float(col_on[:, 3].max()) if len(col_on) else 1.0
    check(int((col_on[:, 3] < 0.5 * full).sum()) == 0, "no guide ring with no bone selected")
    faint = pos_sel[col_sel[:, 3] < 0.5 * full]
    check(len(faint) > 0, f"rings for the selected {SELECTED} ({len(faint)} vertices)")
    cache = overlay._state.rigs[arm.name]
    dofs = [d for d, n in enumerate(res.dof_bone_names) if n == SELECTED]
    origins = cache.label_points[dofs]
    near = np.min(np.linalg.norm(faint[:, None, :] - origins[None], axis=2), axis=1)
    check(bool(np.all(near < 0.5)), "every ring vertex is at the selected bone's joint")
    # Pixels: what the selection added lies inside the rings' projected extent.
    added = np.abs(shots["selected"][..., :3] - shots["on"][..., :3]).max(axis=2) > 0.04
    ys, xs = np.nonzero(added)
    ring_px = _project(faint)
    lo, hi = ring_px.min(axis=0) - 4, ring_px.max(axis=0) + 4
    inside = (xs >= lo[0]) & (xs <= hi[0]) & (ys >= lo[1]) & (ys <= hi[1])
    check(len(xs) > 20, f"selecting {SELECTED} draws its rings ({len(xs)} px changed)")
    check(float(inside.mean()) > 0.95 if len(xs) else False,
          f"the added pixels are the rings' ({float(inside.mean()) if len(xs) else 0:.2f} "
          "inside their extent)")  # fmt: skip

    # The most fatigued half-joint's arc: its vertices, screen length and line width.
    f = np.asarray(res.fatigue)
    h = int(np.argmax(f))
    d = h // 2
    origins_now, _axes, _refs, radii = overlay._rig_arrays(arm, res, cache, settings, scene)[:4]
    arc_r = float(radii[d])
    seg = pos_on.reshape(-1, 2, 3)  # LINES: vertices 2k, 2k + 1 are one segment
    seg_alpha = col_on[:, 3].reshape(-1, 2).min(axis=1)
    seg_dist = np.linalg.norm(seg - origins_now[d], axis=2)
    on_arc = (seg_alpha >= 0.5 * full) & np.all(np.abs(seg_dist - arc_r) < 0.01 * arc_r, axis=1)
    mine = seg[on_arc].reshape(-1, 3)
    px = _project(mine)
    length = float(np.sum(np.linalg.norm(px[1::2] - px[0::2], axis=1)))
    print(f"most fatigued: {res.dof_bone_names[d]} f={f[h]:.3f} r={arc_r:.3f} m "
          f"{len(mine)} vertices, screen length {length:.1f} px")  # fmt: skip
    # At least the clamped radius' arc, pi f r_min (the pair's other side may add to it).
    floor = max(MIN_ARC_PX, 0.9 * math.pi * f[h] * settings.min_radius_px * gpu_compat.ui_scale())
    check(length >= floor, f"its arc is {length:.0f} px long on screen (>= {floor:.0f})")
    mask = arc_mask(shots["bare"])
    # The other drawn segments on screen: a sample nearer one of them than this arc's own
    # segment is that arc's pixel, not this one's width (arcs of a wrist and an elbow, or
    # of two dofs of a bone, can pass within a few pixels of each other).
    others = _project(seg[~on_arc & (seg_alpha > 0.0)].reshape(-1, 3)).reshape(-1, 2, 2)
    hits = 0
    widths = []
    for a, b in zip(px[0::2], px[1::2], strict=True):
        mid = 0.5 * (a + b)
        t = b - a
        if np.linalg.norm(t) < 1e-6:
            continue
        n = np.array([-t[1], t[0]]) / np.linalg.norm(t)
        run = 0
        for s in np.arange(-8, 8.5, 0.5):
            q = mid + s * n
            if len(others) and _distance_to_segments(q, others) < abs(s):
                continue
            x, y = q.round().astype(int)
            if 0 <= y < mask.shape[0] and 0 <= x < mask.shape[1] and mask[y, x]:
                run += 1
        if run:
            hits += 1
            widths.append(0.5 * run)
    frac = hits / max(len(px) // 2, 1)
    check(frac >= 0.7, f"arc-coloured pixels along {frac:.0%} of its segments")
    want = settings.line_width * gpu_compat.ui_scale()
    width = float(np.median(widths)) if widths else 0.0
    # (Measured 4.2 px on Blender 3.4 and 4.5 px on 4.3 for 4.2. The 7.5 px once read on
    # 4.3 was a label's green text lying over the arc, now kept out of the shot.)
    check(-2.0 <= width - want <= 2.0, f"its line is {width:.1f} px wide (Line Width x "
          f"UI scale = {want:.1f})")  # fmt: skip
    # Off: the arc pixels go (the armature's own orange selection outline stays).
    gone = int((arc_mask(shots["on"]) & ~arc_mask(shots["off"])).sum())
    check(gone > 50, f"overlay off: {gone} arc-coloured pixels go")
    if os.environ.get("HALFJOINT_UPDATE_DOCS_IMAGE") == "1" and not wh.failures:
        src = os.path.join(wh.ARTIFACTS, "selected.png")
        dst = os.path.join(wh.ROOT, "docs", "images", "overlay_full_body.png")
        shutil.copyfile(src, dst)  # labels, legend, arcs, the selected bone's rings
        print(f"copied {src} -> {dst}")
    wh.finish()


def main():
    wh.start(
        lambda: build_scene(),
        [
            frame_view,
            step_frame,
            step_shot("on"),
            step_labels(False),
            step_shot("bare"),
            step_labels(True),
            step_select,
            step_shot("selected"),
            step_overlay_off,
            step_shot("off"),
            step_check,
        ],
        watchdog_seconds=280,
    )


main()
