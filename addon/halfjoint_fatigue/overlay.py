"""The fatigue semicircles in the 3D viewport (paper section 5, Figure 3).

Every half-joint's fatigue is an arc around its dof's current rotation axis, centred on
the joint, swept pi * fatigue radians (a half circle is exhaustion); the two half-joints
of a pair sweep to opposite sides of the bone, so a pair at double exhaustion closes the
circle. The geometry for all half-joints of all evaluated armatures is one native batch
(``halfjoint.fatigue_arc_batch``), rebuilt when the frame, the pose, the evaluation cache
or a setting changes; the draw callback only binds a shader and draws that batch. Results
and setting changes arrive from the session (session.py) as events: the overlay subscribes,
so it needs no timer and no particular order of Blender's handlers.

What is drawn reads on a full body by default (overlay_props): an arc only for a half-joint
whose fatigue reaches a small threshold (or of a selected bone), guide rings only for the
selected bones (or the Top most fatigued, or all), radii from the segment length but never
below a legible minimum in screen pixels (re-clamped when a zoom changes the pixel size at
the rigs by VIEW_CHANGE), line width in screen pixels times the interface scale; a
POST_PIXEL callback adds labels at the Top most fatigued half-joints (name in words from
the rig model, core/half_joint_words.py, and f in %) and the colour legend. "Every
Half-Joint" draws every arc and ring, the detailed view.

Between evaluations the arcs still follow the pose: each dof's origin and axis from the
last evaluated frame are carried by its bone's motion since then (exact for the bone's
own rigid motion; the fatigue numbers are those of the evaluated frame, drawn dimmed when
that frame is not the current one).

With goals, live evaluation solves the pose but writes it into no channel (the channels
are the user's input): the overlay draws the solved skeleton, one line per modelled bone
from head to tail, in a cold colour apart from the warm arcs, at the evaluated frame.

In ``--background`` the arrays are still built (tests and benchmarks read them) but no
GPU object is created and nothing is drawn.
"""

import time

import bpy
import numpy as np
from bpy.app.handlers import persistent

from . import compat, gpu_compat, overlay_props, session

VIEW_CHANGE = 0.15  # relative change of the pixel size at the rigs that re-clamps the radii
LABEL_PIXELS = 13  # label text height at UI scale 1
LEGEND_SIZE = (160, 12)  # colour ramp, pixels at UI scale 1
NESTED_RADIUS_STEP = 0.15  # 2nd and 3rd dof of a bone: 85 %, 70 % radius, so circles nest
STALE_ALPHA = 0.4  # opacity factor when the result is from another frame than the current
TWIST_COS = 0.9  # axis this close to the bone: the arcs start from the bone's Z instead
SOLVED_POSE_COLOR = (0.35, 0.75, 1.0)  # the solved skeleton's lines: cold, apart from arcs


class _State:
    def __init__(self):
        self.handle = None  # draw handler
        self.batch = None  # gpu batch, None when nothing to draw
        self.positions = None  # (m, 3) float32, the last built arrays (also in background)
        self.colors = None  # (m, 4) float32
        self.scene_name = ""
        self.line_width = 3.0
        self.keys = {}  # armature name -> id(FrameResult) of the built batch
        self.rigs = {}  # armature name -> _RigCache
        self.error = ""
        self.rebuild_seconds = 0.0  # Python time of the last rebuild
        self.draw_seconds = 0.0  # Python time of the last draw callback
        self.draw_calls = 0  # totals for benchmarks/overlay_benchmark.py
        self.draw_total = 0.0
        self.pixel_handle = None  # POST_PIXEL handler: labels and legend
        self.view = None  # (perspective matrix (4, 4), region width) of the last drawn view
        self.built_view = None  # the view the radii were clamped for
        self.labels = []  # [(world point (3,), text, rgb)] of the most fatigued half-joints
        self.show_legend = False
        self.ui_scale = 1.0
        self.legend = None  # (ui scale, gpu batch) of the colour ramp


_state = _State()


# --------------------------------------------------------------------------- adapter
def frame_results(scene) -> list:
    """(armature object, FrameResult) for every armature of ``scene`` with a result.

    The results are the session's: per armature the last evaluated frame's half-joint
    arrays (fatigue, torque, strength, normalized_torque, mht, overloaded, exhausted) and
    per dof the world axis, origin and pose bone name.
    """
    sess = session.get()
    out = []
    for obj in scene.objects:
        if obj.type != "ARMATURE":
            continue
        res = sess.result(obj.name)
        if res is not None and len(res.dof_bone_names) > 0:
            out.append((obj, res))
    return out


def result_for(obj):
    """The FrameResult of one armature, or None."""
    return session.get().result(obj.name) if obj is not None else None


def last_error() -> str:
    """The last rebuild's error ("" when it went well), for the panel."""
    return _state.error


def _evaluation_busy() -> bool:
    # The add-on's own frame changes (bake, computing forward) are not frames to show.
    return session.get().is_busy


# --------------------------------------------------------------------------- geometry
def _bone_world_matrices(obj, pose_index: np.ndarray) -> np.ndarray:
    """(k, 4, 4) world matrices of the pose bones at ``pose_index``, one foreach_get."""
    bones = obj.pose.bones
    flat = np.empty(len(bones) * 16, dtype=np.float32)
    bones.foreach_get("matrix", flat)
    # RNA hands matrices over column by column.
    m = flat.reshape(-1, 4, 4).transpose(0, 2, 1)[pose_index].astype(np.float64)
    return np.asarray(obj.matrix_world, dtype=np.float64) @ m


class _RigCache:
    """What one FrameResult needs from its armature, looked up once per result."""

    def __init__(self, obj, res):
        self.result_id = id(res)
        names = list(res.dof_bone_names)
        unique = list(dict.fromkeys(names))
        self.bone_names = unique
        self.pose_index = np.array([obj.pose.bones.find(n) for n in unique], dtype=np.int64)
        self.data_index = np.array([obj.data.bones.find(n) for n in unique], dtype=np.int64)
        where = {n: i for i, n in enumerate(unique)}
        self.dof_bone = np.array([where[n] for n in names], dtype=np.int64)
        rank = np.zeros(len(names))
        seen: dict = {}
        for d, n in enumerate(names):
            rank[d] = seen.get(n, 0)
            seen[n] = rank[d] + 1
        self.radius_scale = 1.0 - NESTED_RADIUS_STEP * np.minimum(rank, 2)
        self.valid = bool(np.all(self.pose_index >= 0))
        # The bones' world matrices when the result was first seen: the pose it belongs to.
        self.world_at_result = _bone_world_matrices(obj, self.pose_index) if self.valid else None
        self.origins = np.asarray(res.dof_origins_world, dtype=np.float64)
        self.axes = np.asarray(res.dof_axes_world, dtype=np.float64)
        self.words = _words(obj)
        self.label_points = self.origins
        self.labels = [(n, a) for n, a in zip(names, res.dof_axis_labels, strict=True)]


def _words(obj) -> dict:
    """Half-joint names in words from the evaluator's rig model ({} before there is one)."""
    from . import evaluation
    from .core import half_joint_words

    rig = evaluation.rig_model(obj)
    return half_joint_words.words_for_rig(rig) if rig is not None else {}


def pixel_size(points, view) -> np.ndarray:
    """World length of one screen pixel at each of ``points`` (n, 3) for ``view`` =
    (perspective matrix P, region width): 2 w / (|P row 0| width), w the clip-space depth
    and |P row 0| the projection's scale along the screen's x (the view's rotation taken
    out: P00 alone is 0 when looking along world x)."""
    persp, width = view
    w = points @ persp[3, :3] + persp[3, 3]
    return 2.0 * np.abs(w) / max(float(np.linalg.norm(persp[0, :3])) * width, 1e-12)


def _rig_arrays(obj, res, cache: _RigCache, settings, scene):
    """Per-dof inputs of fatigue_arc_batch for one armature at its current pose."""
    world = _bone_world_matrices(obj, cache.pose_index)
    # Carry the evaluated origins and axes by each bone's motion since the evaluation.
    delta = world @ np.linalg.inv(cache.world_at_result)
    d = delta[cache.dof_bone]
    origins = np.einsum("nij,nj->ni", d[:, :3, :3], cache.origins) + d[:, :3, 3]
    axes = np.einsum("nij,nj->ni", d[:, :3, :3], cache.axes)
    cache.label_points = origins
    bw = world[cache.dof_bone]
    bone_y = bw[:, :3, 1]
    bone_len_scale = np.linalg.norm(bone_y, axis=1)
    lengths = np.empty(len(obj.pose.bones), dtype=np.float32)
    obj.pose.bones.foreach_get("length", lengths)
    radii = lengths[cache.pose_index][cache.dof_bone] * bone_len_scale * settings.radius_factor
    radii = radii * cache.radius_scale
    # Arcs start along the bone (as in the paper's figure); for a twist axis, which runs
    # along the bone, from the bone's Z so the start turns with the bone.
    axis_n = axes / np.maximum(np.linalg.norm(axes, axis=1, keepdims=True), 1e-12)
    y_n = bone_y / np.maximum(bone_len_scale[:, None], 1e-12)
    twist = np.abs(np.einsum("ni,ni->n", axis_n, y_n)) > TWIST_COS
    refs = np.where(twist[:, None], bw[:, :3, 2], bone_y)

    fatigue = np.asarray(res.fatigue, dtype=np.float64)
    flags = np.asarray(res.overloaded, dtype=np.uint8) | (
        np.asarray(res.exhausted, dtype=np.uint8) << 1
    )
    if _state.view is not None and settings.min_radius_px > 0 and not settings.show_everything:
        # Never smaller on screen than the legible minimum (zoomed out on a full body).
        floor = settings.min_radius_px * _state.ui_scale * pixel_size(origins, _state.view)
        radii = np.maximum(radii, floor * cache.radius_scale)
    mask = None
    if settings.bones == "SELECTED":
        sel = compat.bones_selected(obj)
        mask = sel[cache.data_index][cache.dof_bone]
    elif settings.bones == "ABOVE":
        per_dof = fatigue.reshape(-1, 2).max(axis=1)
        per_bone = np.zeros(len(cache.bone_names))
        np.maximum.at(per_bone, cache.dof_bone, per_dof)
        mask = per_bone[cache.dof_bone] >= settings.fatigue_level
    shown, rings = _shown(obj, cache, settings, fatigue)
    if mask is not None:
        rings = rings & mask
    stale = res.frame != scene.frame_current
    return origins, axes, refs, radii, shown, flags, mask, stale, rings


def _top(fatigue, count):
    """Half-joint indices of the ``count`` most fatigued (f > 0), most fatigued first."""
    order = np.argsort(-fatigue, kind="stable")[:count]
    return order[fatigue[order] > 0]


def _shown(obj, cache, settings, fatigue):
    """(fatigue to draw (2n,), guide ring per dof (n,) bool) under the reading settings.

    Every Half-Joint: everything, as drawn before these settings existed. Otherwise a
    half-joint's arc shows when its fatigue reaches the threshold or its bone is selected
    (so a pair shows one arc when only one side works), and rings follow Guide Rings.
    """
    n = len(cache.dof_bone)
    if settings.show_everything:
        return fatigue, np.full(n, bool(settings.show_guide))
    selected = compat.bones_selected(obj)[cache.data_index][cache.dof_bone]
    keep = (fatigue >= settings.arc_threshold) | np.repeat(selected, 2)
    shown = np.where(keep, fatigue, 0.0)
    rings = np.zeros(n, dtype=bool)
    if settings.show_guide:
        if settings.rings == "ALL":
            rings[:] = True
        elif settings.rings == "SELECTED":
            rings = selected.copy()
        elif settings.rings == "TOP":
            rings[_top(fatigue, settings.top_count) // 2] = True
    return shown, rings


def _solved_pose_lines(res, alpha):
    """(positions, colors) of the solved skeleton: one line per model bone, head to tail."""
    heads = np.asarray(res.bone_heads_world, dtype=np.float32)
    tails = np.asarray(res.bone_tails_world, dtype=np.float32)
    positions = np.empty((2 * len(heads), 3), dtype=np.float32)
    positions[0::2], positions[1::2] = heads, tails
    colors = np.tile(np.array((*SOLVED_POSE_COLOR, alpha), dtype=np.float32), (len(positions), 1))
    return positions, colors


def build_arrays(scene):
    """(positions, colors) of the whole overlay of ``scene``, or (None, None)."""
    settings = overlay_props.settings(scene)
    if settings is None or not settings.show_overlay:
        _state.keys = {}
        _state.labels = []
        return None, None
    import halfjoint

    parts = []
    lines = []
    keys = {}
    for obj, res in frame_results(scene):
        if (
            res.solved_pose
            and settings.show_solved_pose
            and res.bone_heads_world is not None
            and res.frame == scene.frame_current
        ):
            lines.append(_solved_pose_lines(res, settings.opacity))
        cache = _state.rigs.get(obj.name)
        if cache is None or cache.result_id != id(res):
            cache = _RigCache(obj, res)
            _state.rigs[obj.name] = cache
        keys[obj.name] = id(res)
        if cache.valid:
            parts.append(_rig_arrays(obj, res, cache, settings, scene))
    _state.keys = keys
    if not parts and not lines:
        return None, None
    # One native call for the arcs and one for the rings of all armatures; stale rigs are
    # rare, so they get their own calls.
    out_p, out_c = [], []
    for stale in (False, True):
        group = [p for p in parts if p[7] == stale]
        if not group:
            continue
        cat = [np.concatenate([g[i] for g in group]) for i in range(6)]
        masks = [g[6] if g[6] is not None else np.ones(len(g[0]), dtype=bool) for g in group]
        mask = None if all(g[6] is None for g in group) else np.concatenate(masks)
        rings = np.concatenate([g[8] for g in group])
        alpha = settings.opacity * (STALE_ALPHA if stale else 1.0)
        batch = halfjoint.fatigue_arc_batch(*cat, mask=mask, guide=False, alpha=alpha)
        out_p.append(batch["positions"])
        out_c.append(batch["colors"])
        if rings.any():
            origins, axes, refs, radii = cat[:4]
            batch = halfjoint.fatigue_arc_batch(
                origins,
                axes,
                refs,
                radii,
                np.zeros(2 * len(radii)),
                mask=rings,
                guide=True,
                guide_alpha=0.25 * alpha,
                alpha=alpha,
            )
            out_p.append(batch["positions"])
            out_c.append(batch["colors"])
    out_p += [p for p, _ in lines]  # after the arcs: the arcs' vertices keep their places
    out_c += [c for _, c in lines]
    _state.labels = _labels(frame_results(scene), settings) if settings.show_labels else []
    if not out_p:
        return None, None
    if len(out_p) == 1:
        return out_p[0], out_c[0]
    return np.concatenate(out_p), np.concatenate(out_c)


def _labels(results, settings):
    """[(world point, text, rgb)] of the Top most fatigued half-joints over all rigs: the
    name in words (rig model) and f in %, placed at the joint."""
    import halfjoint

    cands = []
    for obj, res in results:
        cache = _state.rigs.get(obj.name)
        if cache is None or not cache.valid:
            continue
        f = np.asarray(res.fatigue, dtype=np.float64)
        for h in _top(f, settings.top_count):
            bone, axis = cache.labels[h // 2]
            key = (bone, axis, "+" if h % 2 == 0 else "-")
            cands.append((float(f[h]), obj.name, h, key, cache))
    cands.sort(key=lambda c: (-c[0], c[1], c[2]))
    from .core import half_joint_words

    out = []
    for f, _name, h, key, cache in cands[: settings.top_count]:
        text = f"{half_joint_words.name_of(cache.words, key)}  {100.0 * f:.0f} %"
        out.append((cache.label_points[h // 2], text, halfjoint.fatigue_color(f)))
    return out


def rebuild(scene) -> None:
    """Rebuilds the arrays and, with a GPU, the batch. Never raises (runs in handlers)."""
    t0 = time.perf_counter()
    try:
        _state.ui_scale = gpu_compat.ui_scale()
        _state.built_view = _state.view
        positions, colors = build_arrays(scene)
        _state.positions, _state.colors = positions, colors
        _state.scene_name = scene.name
        settings = overlay_props.settings(scene)
        width = settings.line_width if settings is not None else 4.0
        _state.line_width = width * _state.ui_scale  # screen pixels x the interface scale
        _state.show_legend = bool(settings and settings.show_overlay and settings.show_legend)
        _state.batch = None
        if positions is not None and len(positions) and gpu_compat.drawing_available():
            shader, _ = gpu_compat.line_shader()
            if shader is not None:
                from gpu_extras.batch import batch_for_shader

                _state.batch = batch_for_shader(
                    shader, "LINES", {"pos": positions, "color": colors}
                )
        _state.error = ""
    except Exception as exc:  # a handler must not raise: keep the last error for the panel
        _state.batch = None
        if str(exc) != _state.error:
            print(f"halfjoint overlay: {exc}")
        _state.error = str(exc)
    _state.rebuild_seconds = time.perf_counter() - t0


def tag_redraw() -> None:
    wm = getattr(bpy.context, "window_manager", None)
    if wm is None:
        return
    for window in wm.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def request_rebuild(scene=None) -> None:
    """Rebuild now and redraw the 3D views (settings updates, the panel, tests)."""
    scene = scene or bpy.context.scene
    if scene is not None:
        rebuild(scene)
        tag_redraw()


# --------------------------------------------------------------------------- drawing
def _view_changed(view) -> bool:
    """The pixel size at the rigs changed enough since the radii were clamped."""
    built = _state.built_view
    if built is None:
        return True
    pts = np.array([c.origins[0] for c in _state.rigs.values() if len(c.origins)])
    if not len(pts):
        return False
    now, then = pixel_size(pts, view), pixel_size(pts, built)
    return bool(np.any(np.abs(now - then) > VIEW_CHANGE * np.maximum(then, 1e-12)))


def _draw() -> None:
    """The POST_VIEW callback: binds the line shader and draws the prebuilt batch (rebuilt
    first when a zoom changed the screen-space clamp of the radii)."""
    t0 = time.perf_counter()
    context = bpy.context
    space = context.space_data
    rv3d = context.region_data
    if rv3d is not None and _state.rigs:
        _state.view = (np.array(rv3d.perspective_matrix, dtype=np.float64), context.region.width)
        if _view_changed(_state.view):
            rebuild(context.scene)
    batch = _state.batch
    if batch is None:
        return
    if context.scene.name != _state.scene_name or not space.overlay.show_overlays:
        return
    shader, is_polyline = gpu_compat.line_shader()
    gpu_compat.begin_overlay_state()
    shader.bind()
    gpu_compat.set_line_uniforms(shader, is_polyline, _state.line_width, context.region)
    batch.draw(shader)
    gpu_compat.end_overlay_state(is_polyline)
    _state.draw_seconds = time.perf_counter() - t0
    _state.draw_calls += 1
    _state.draw_total += _state.draw_seconds


def _region_points(points, view, region):
    """Region pixel coordinates of world ``points`` (n, 3); NaN behind the viewer."""
    persp, _ = view
    h = np.c_[points, np.ones(len(points))] @ persp.T
    w = h[:, 3:4]
    ndc = np.where(w > 1e-9, h[:, :2] / np.where(w > 1e-9, w, 1.0), np.nan)
    return (ndc + 1.0) * 0.5 * np.array([region.width, region.height])


def _draw_pixels() -> None:
    """The POST_PIXEL callback: labels at the most fatigued joints and the colour legend."""
    context = bpy.context
    if context.scene.name != _state.scene_name or not context.space_data.overlay.show_overlays:
        return
    if _state.batch is None and not _state.labels:
        return
    t0 = time.perf_counter()
    import blf

    scale = _state.ui_scale
    if _state.labels and _state.view is not None:
        pts = _region_points(
            np.array([p for p, _, _ in _state.labels]), _state.view, context.region
        )
        gpu_compat.text_size(0, LABEL_PIXELS * scale)
        blf.enable(0, blf.SHADOW)
        blf.shadow(0, 3, 0.0, 0.0, 0.0, 0.9)
        blf.shadow_offset(0, 1, -1)
        for (x, y), (_, text, rgb) in zip(_spread(pts, LABEL_PIXELS * scale * 1.3),
                                          _state.labels, strict=True):  # fmt: skip
            if np.isfinite(x):
                blf.color(0, *rgb, 1.0)
                blf.position(0, x + 8 * scale, y + 4 * scale, 0)
                blf.draw(0, text)
        blf.disable(0, blf.SHADOW)
    if _state.show_legend:
        _draw_legend(scale)
    _state.draw_seconds += time.perf_counter() - t0
    _state.draw_total += time.perf_counter() - t0


def _spread(pts, line):
    """Label anchors moved apart vertically so that no two labels overlap (joints of one
    arm project close together): top to bottom, each at least ``line`` below the last one
    it would overlap."""
    out = np.array(pts, dtype=np.float64)
    order = np.argsort(-np.nan_to_num(out[:, 1], nan=-1e9), kind="stable")
    placed = []
    for i in order:
        if not np.isfinite(out[i, 0]):
            continue
        for j in placed:
            if abs(out[i, 0] - out[j, 0]) < 12 * line and abs(out[i, 1] - out[j, 1]) < line:
                out[i, 1] = out[j, 1] - line
        placed.append(i)
    return out


def _draw_legend(scale) -> None:
    """The fatigue ramp, 0 to 100 %, in the lower left corner."""
    import blf
    from gpu_extras.batch import batch_for_shader

    import halfjoint

    shader = gpu_compat.tri_shader()
    if shader is None:
        return
    w, h = LEGEND_SIZE[0] * scale, LEGEND_SIZE[1] * scale
    x0, y0 = 20 * scale, 30 * scale
    if _state.legend is None or _state.legend[0] != scale:  # built once per UI scale
        steps = 16
        pos, col = [], []
        for i in range(steps):
            a, b = x0 + w * i / steps, x0 + w * (i + 1) / steps
            c = (*halfjoint.fatigue_color((i + 0.5) / steps), 1.0)
            pos += [(a, y0, 0), (b, y0, 0), (b, y0 + h, 0), (a, y0, 0), (b, y0 + h, 0),
                    (a, y0 + h, 0)]  # fmt: skip
            col += [c] * 6
        _state.legend = (scale, batch_for_shader(shader, "TRIS", {"pos": pos, "color": col}))
    batch = _state.legend[1]
    gpu_compat.begin_pixel_state()
    shader.bind()
    batch.draw(shader)
    gpu_compat.end_pixel_state()
    gpu_compat.text_size(0, 11 * scale)
    blf.color(0, 0.95, 0.95, 0.95, 1.0)
    for frac, text in ((0.0, "0"), (0.5, "50"), (1.0, "100 %")):
        tw = blf.dimensions(0, text)[0]
        blf.position(0, x0 + frac * w - frac * tw, y0 - 14 * scale, 0)
        blf.draw(0, text)
    blf.position(0, x0, y0 + h + 5 * scale, 0)
    blf.draw(0, "fatigue")


# --------------------------------------------------------------------------- events
def _on_session_event(kind, name) -> None:
    """A result published or dropped, or a drawing setting changed: rebuild and redraw."""
    if not _evaluation_busy():
        request_rebuild()


@persistent
def _on_frame_change(scene, depsgraph=None):
    # The pose moved with the frame: the arcs follow it. Whether the evaluation handler
    # ran before or after this one does not matter: its result arrives as a session event.
    if not _evaluation_busy():
        rebuild(scene)


@persistent
def _on_depsgraph_update(scene, depsgraph):
    # The pose, the bone selection or an object transform changed: arcs follow.
    if _evaluation_busy() or not _state.rigs and not frame_results(scene):
        return
    for update in depsgraph.updates:
        if isinstance(update.id, (bpy.types.Object, bpy.types.Armature)):
            rebuild(scene)
            return


@persistent
def _on_load(*_args):
    _state.rigs.clear()
    _state.keys = {}
    _state.batch = None
    _state.positions = _state.colors = None
    _state.labels = []
    _state.built_view = None


# --------------------------------------------------------------------------- UI
def draw_overlay_popover(self, context):
    """Appended to the viewport's Overlays popover (VIEW3D_PT_overlay)."""
    settings = overlay_props.settings(context.scene)
    if settings is None:
        return
    layout = self.layout
    layout.separator()
    layout.label(text="Fatigue")
    draw_settings(layout, settings)


def draw_settings(layout, settings) -> None:
    """The overlay controls, shared by the popover and the sidebar panel."""
    col = layout.column(align=True)
    col.prop(settings, "show_overlay")
    sub = col.column(align=True)
    sub.active = settings.show_overlay
    sub.prop(settings, "show_everything")  # one click: every arc and ring, as before
    reading = sub.column(align=True)
    reading.active = not settings.show_everything
    reading.prop(settings, "rings")
    reading.prop(settings, "arc_threshold")
    reading.prop(settings, "top_count")
    reading.prop(settings, "min_radius_px")
    row = sub.row(align=True)
    row.prop(settings, "show_labels", toggle=True)
    row.prop(settings, "show_legend", toggle=True)
    sub.prop(settings, "radius_factor")
    sub.prop(settings, "line_width")
    sub.prop(settings, "opacity")
    sub.prop(settings, "show_guide")
    sub.prop(settings, "show_solved_pose")
    sub.prop(settings, "bones")
    if settings.bones == "ABOVE":
        sub.prop(settings, "fatigue_level")


# --------------------------------------------------------------------------- register
def register():
    """Draw handler, Blender handlers, the popover entry and the session subscription (the
    settings group registers with the add-on's other classes, overlay_props.CLASSES)."""
    if _state.handle is None:
        _state.handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")
    if _state.pixel_handle is None:
        _state.pixel_handle = bpy.types.SpaceView3D.draw_handler_add(
            _draw_pixels, (), "WINDOW", "POST_PIXEL"
        )
    handlers = bpy.app.handlers
    for lst, fn in (
        (handlers.frame_change_post, _on_frame_change),
        (handlers.depsgraph_update_post, _on_depsgraph_update),
        (handlers.load_post, _on_load),
    ):
        if fn not in lst:
            lst.append(fn)
    bpy.types.VIEW3D_PT_overlay.append(draw_overlay_popover)
    session.get().subscribe(_on_session_event)


def unregister():
    session.get().unsubscribe(_on_session_event)
    bpy.types.VIEW3D_PT_overlay.remove(draw_overlay_popover)
    handlers = bpy.app.handlers
    for lst, fn in (
        (handlers.frame_change_post, _on_frame_change),
        (handlers.depsgraph_update_post, _on_depsgraph_update),
        (handlers.load_post, _on_load),
    ):
        if fn in lst:
            lst.remove(fn)
    if _state.handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_state.handle, "WINDOW")
        _state.handle = None
    if _state.pixel_handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_state.pixel_handle, "WINDOW")
        _state.pixel_handle = None
    _on_load()
