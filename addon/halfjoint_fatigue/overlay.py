"""The fatigue semicircles in the 3D viewport (paper section 5, Figure 3).

Every half-joint's fatigue is an arc around its dof's current rotation axis, centred on
the joint, swept pi * fatigue radians (a half circle is exhaustion); the two half-joints
of a pair sweep to opposite sides of the bone, so a pair at double exhaustion closes the
circle. The geometry for all half-joints of all evaluated armatures is one native batch
(``halfjoint.fatigue_arc_batch``), rebuilt when the frame, the pose, the evaluation cache
or a setting changes; the draw callback only binds a shader and draws that batch. Results
and setting changes arrive from the session (session.py) as events: the overlay subscribes,
so it needs no timer and no particular order of Blender's handlers.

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


def _rig_arrays(obj, res, cache: _RigCache, settings, scene):
    """Per-dof inputs of fatigue_arc_batch for one armature at its current pose."""
    world = _bone_world_matrices(obj, cache.pose_index)
    # Carry the evaluated origins and axes by each bone's motion since the evaluation.
    delta = world @ np.linalg.inv(cache.world_at_result)
    d = delta[cache.dof_bone]
    origins = np.einsum("nij,nj->ni", d[:, :3, :3], cache.origins) + d[:, :3, 3]
    axes = np.einsum("nij,nj->ni", d[:, :3, :3], cache.axes)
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
    mask = None
    if settings.bones == "SELECTED":
        sel = compat.bones_selected(obj)
        mask = sel[cache.data_index][cache.dof_bone]
    elif settings.bones == "ABOVE":
        per_dof = fatigue.reshape(-1, 2).max(axis=1)
        per_bone = np.zeros(len(cache.bone_names))
        np.maximum.at(per_bone, cache.dof_bone, per_dof)
        mask = per_bone[cache.dof_bone] >= settings.fatigue_level
    stale = res.frame != scene.frame_current
    return origins, axes, refs, radii, fatigue, flags, mask, stale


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
    # One native call for all armatures; stale rigs are rare, so they get their own call.
    out_p, out_c = [], []
    for stale in (False, True):
        group = [p for p in parts if p[7] == stale]
        if not group:
            continue
        cat = [np.concatenate([g[i] for g in group]) for i in range(6)]
        masks = [g[6] if g[6] is not None else np.ones(len(g[0]), dtype=bool) for g in group]
        mask = None if all(g[6] is None for g in group) else np.concatenate(masks)
        alpha = settings.opacity * (STALE_ALPHA if stale else 1.0)
        batch = halfjoint.fatigue_arc_batch(
            *cat,
            mask=mask,
            guide=settings.show_guide,
            guide_alpha=0.25 * alpha,
            alpha=alpha,
        )
        out_p.append(batch["positions"])
        out_c.append(batch["colors"])
    out_p += [p for p, _ in lines]  # after the arcs: the arcs' vertices keep their places
    out_c += [c for _, c in lines]
    if len(out_p) == 1:
        return out_p[0], out_c[0]
    return np.concatenate(out_p), np.concatenate(out_c)


def rebuild(scene) -> None:
    """Rebuilds the arrays and, with a GPU, the batch. Never raises (runs in handlers)."""
    t0 = time.perf_counter()
    try:
        positions, colors = build_arrays(scene)
        _state.positions, _state.colors = positions, colors
        _state.scene_name = scene.name
        settings = overlay_props.settings(scene)
        _state.line_width = settings.line_width if settings is not None else 3.0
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
def _draw() -> None:
    """The POST_VIEW callback: binds the line shader and draws the prebuilt batch."""
    batch = _state.batch
    if batch is None:
        return
    t0 = time.perf_counter()
    context = bpy.context
    space = context.space_data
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
    _on_load()
