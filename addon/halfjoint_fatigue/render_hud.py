"""A burnt-in review HUD as scene geometry: a colour legend and a ranked fatigue bar chart.

Final renders show no draw handler, and a compositor text node does not exist, so the HUD
is made of objects parented to the camera, just in front of its near clip plane: flat
emissive quads and text objects. Everything that changes over the shot is keyed, so a
render node needs no add-on, no handler and no driver (like render_arcs):

- the legend (top left): the fatigue colour ramp from 0 to 100 % with its scale;
- the ranking (top right): one row per half-joint that is ever among the ``n_rows`` most
  fatigued; a row is its name in words (core/half_joint_words.py) and a bar whose length
  (scale, LINEAR keys) is f and whose colour is the fatigue ramp's (keyed); its place in
  the ranking is its keyed location (CONSTANT keys) and out-of-ranking rows move behind
  the camera.

Time and frame are the render stamp's (set per frame by the render CLI, halfjoint_cli).
Layout is in frame fractions (u right, v up, 0..1), so it holds at any resolution and lens.
"""

import bpy
import numpy as np
from mathutils import Vector

from . import compat, render_arcs

COLLECTION = "Fatigue HUD"
HUD_TAG = "hj_hud"
TEXT_RGB = (0.95, 0.95, 0.95)
PANEL_RGB = (0.03, 0.03, 0.035)
TRACK_RGB = (0.25, 0.25, 0.27)
LEGEND_BOX = (0.015, 0.75, 0.30, 0.935)  # u0, v0, u1, v1 (v up; below the stamp line)
RANKING_BOX = (0.66, 0.56, 0.985, 0.985)  # top right
LEGEND_STEPS = 12
TEXT_HEIGHT = 0.042  # of the frame height: 15 px at 360 rows
OFFSCREEN = Vector((0.0, 0.0, 10.0))  # behind the camera: a row out of the ranking


class _Frame:
    """Camera-space mapping of frame fractions at a depth just past the near clip plane."""

    def __init__(self, scene, cam):
        corners = cam.data.view_frame(scene=scene)
        z = corners[0].z
        self.depth = max(1.5 * cam.data.clip_start, 0.02)
        k = self.depth / abs(z)
        xs = [c.x * k for c in corners]
        ys = [c.y * k for c in corners]
        self.x0, self.x1 = min(xs), max(xs)
        self.y0, self.y1 = min(ys), max(ys)

    @property
    def height(self):
        return self.y1 - self.y0

    def point(self, u, v, dz=0.0):
        """Camera-local point of frame fraction (u, v); dz > 0 moves it towards the camera."""
        return Vector(
            (
                self.x0 + u * (self.x1 - self.x0),
                self.y0 + v * (self.y1 - self.y0),
                -self.depth + dz * self.depth,
            )
        )


def _material(name, rgb):
    return render_arcs.emissive_material(name, rgb, HUD_TAG)[0]  # flat: unlit, no shadow


def _tag(ob, col, parent):
    ob[HUD_TAG] = 1
    if ob.data is not None:
        ob.data[HUD_TAG] = 1
    col.objects.link(ob)
    ob.parent = parent
    compat.cast_no_shadow(obj=ob)
    return ob


def _quad(name, w, h, mat, col, parent, location):
    """A w x h rectangle with its origin at the left-bottom corner (bars scale from 0)."""
    me = bpy.data.meshes.new(name)
    me.from_pydata([(0, 0, 0), (w, 0, 0), (w, h, 0), (0, h, 0)], [], [(0, 1, 2, 3)])
    me.materials.append(mat)
    ob = _tag(bpy.data.objects.new(name, me), col, parent)
    ob.location = location
    return ob


def _text(name, body, size, mat, col, parent, location, align="LEFT"):
    cu = bpy.data.curves.new(name, "FONT")
    cu.body = body
    cu.size = size
    cu.align_x = align
    cu.materials.append(mat)
    ob = _tag(bpy.data.objects.new(name, cu), col, parent)
    ob.location = location
    return ob


def _keys(id_data, path, frames, values, index=0, constant=False):
    fc, _ = compat.fcurve_ensure(id_data, path, index, new_action_name=f"HJHud.{id_data.name}")
    fc.keyframe_points.clear()
    n = len(frames)
    fc.keyframe_points.add(n)
    co = np.empty(2 * n)
    co[0::2], co[1::2] = frames, values
    fc.keyframe_points.foreach_set("co", co.tolist())
    interp = 0 if constant else render_arcs.LINEAR  # 0: CONSTANT
    fc.keyframe_points.foreach_set("interpolation", [interp] * n)
    fc.update()


def fatigue_table(arm, curves=None):
    """(frames, keys, values): the baked fatigue at every whole frame of the bake,
    (n_frames, n_keys)."""
    curves = curves if curves is not None else render_arcs.fatigue_curves(arm)
    keys = sorted(curves)
    ends = [fc.keyframe_points[i].co[0] for fc in curves.values() for i in (0, -1)]
    frames = range(int(np.floor(min(ends))), int(np.ceil(max(ends))) + 1)
    values = np.array([[curves[k].evaluate(f) for k in keys] for f in frames])
    return np.asarray(frames), keys, np.clip(values, 0.0, 1.0)


def ranking(values, n_rows):
    """Per frame the column indices of the ``n_rows`` most fatigued, most fatigued first
    (ties by column, so the order is reproducible)."""
    order = np.argsort(-values, axis=1, kind="stable")
    return order[:, :n_rows]


def make_hud(scene, arm, words=None, n_rows=5, curves=None) -> list:
    """Creates (replacing an earlier one) the HUD on ``scene.camera``; returns its objects."""
    cam = scene.camera
    if cam is None:
        raise ValueError("the scene has no camera: the HUD is drawn in front of it")
    words = words or {}
    remove_hud()
    col = bpy.data.collections.new(COLLECTION)
    col[HUD_TAG] = 1
    scene.collection.children.link(col)
    fr = _Frame(scene, cam)
    root = bpy.data.objects.new("HUD", None)
    root[HUD_TAG] = 1
    col.objects.link(root)
    root.parent = cam
    made = [root]
    text_mat = _material("HUD.Text", TEXT_RGB)
    panel_mat = _material("HUD.Panel", PANEL_RGB)
    track_mat = _material("HUD.Track", TRACK_RGB)
    size = TEXT_HEIGHT * fr.height
    frame_w = fr.x1 - fr.x0

    # Legend: panel, title, ramp, scale.
    u0, v0, u1, v1 = LEGEND_BOX
    made.append(_quad("HUD.LegendPanel", (u1 - u0) * frame_w, (v1 - v0) * fr.height,
                      panel_mat, col, root, fr.point(u0, v0)))  # fmt: skip
    made.append(_text("HUD.LegendTitle", "fatigue", size, text_mat, col, root,
                      fr.point(u0 + 0.01, v1 - 0.06, 0.01)))  # fmt: skip
    ramp_u0, ramp_u1 = u0 + 0.01, u1 - 0.01
    step = (ramp_u1 - ramp_u0) / LEGEND_STEPS
    for i in range(LEGEND_STEPS):
        f = (i + 0.5) / LEGEND_STEPS
        mat = _material(f"HUD.Ramp{i:02d}", render_arcs.fatigue_color(f))
        made.append(_quad(f"HUD.Ramp{i:02d}", step * frame_w, 0.035 * fr.height, mat, col,
                          root, fr.point(ramp_u0 + i * step, v0 + 0.065, 0.01)))  # fmt: skip
    for frac, label, align in ((0.0, "0", "LEFT"), (0.5, "50", "CENTER"), (1.0, "100 %", "RIGHT")):
        made.append(_text(f"HUD.Scale{label}", label, 0.8 * size, text_mat, col, root,
                          fr.point(ramp_u0 + frac * (ramp_u1 - ramp_u0), v0 + 0.02, 0.01),
                          align))  # fmt: skip

    # Ranking: panel, title, one row per half-joint ever in the top n_rows.
    frames, keys, values = fatigue_table(arm, curves)
    top = ranking(values, n_rows)
    u0, v0, u1, v1 = RANKING_BOX
    made.append(_quad("HUD.RankPanel", (u1 - u0) * frame_w, (v1 - v0) * fr.height,
                      panel_mat, col, root, fr.point(u0, v0)))  # fmt: skip
    made.append(_text("HUD.RankTitle", "most fatigued", size, text_mat, col, root,
                      fr.point(u0 + 0.01, v1 - 0.06, 0.01)))  # fmt: skip
    row_h = (v1 - v0 - 0.09) / n_rows
    bar_u0, bar_u1 = u0 + 0.01, u1 - 0.01
    bar_w = (bar_u1 - bar_u0) * frame_w
    for j in sorted(set(top.ravel().tolist())):
        key = keys[j]
        name = f"HUD.Row.{key[0]}.{key[1]}{key[2]}"
        row = bpy.data.objects.new(name, None)
        row[HUD_TAG] = 1
        row["hj_half_joint"] = "|".join(key)
        col.objects.link(row)
        row.parent = root
        made.append(row)
        made.append(_text(name + ".Label", _label(words, key), 0.85 * size, text_mat, col,
                          row, Vector((fr.point(bar_u0, 0).x, 0.45 * row_h * fr.height,
                                       fr.point(0, 0, 0.02).z))))  # fmt: skip
        base = Vector((fr.point(bar_u0, 0).x, 0.08 * row_h * fr.height, fr.point(0, 0, 0.01).z))
        made.append(_quad(name + ".Track", bar_w, 0.3 * row_h * fr.height, track_mat, col,
                          row, base))  # fmt: skip
        bar_mat = _material(name + ".Bar", render_arcs.fatigue_color(0.0))
        bar = _quad(name + ".Bar", bar_w, 0.3 * row_h * fr.height, bar_mat, col, row,
                    base + Vector((0, 0, 0.01 * fr.depth)))  # fmt: skip
        made.append(bar)
        f = values[:, j]
        _keys(bar, "scale", frames, np.maximum(f, 1e-4), index=0)
        cols = np.array([render_arcs.fatigue_color(float(v)) for v in f])
        for c in range(3):
            _keys(bar_mat, "diffuse_color", frames, cols[:, c], index=c)
            path = 'nodes["Emission"].inputs[0].default_value'
            _keys(bar_mat.node_tree, path, frames, cols[:, c], index=c)
        # Place in the ranking per frame; out of it: behind the camera.
        slot = np.full(len(frames), -1)
        hit = top == j
        slot[hit.any(axis=1)] = np.argmax(hit, axis=1)[hit.any(axis=1)]
        y = [fr.point(0, v1 - 0.09 - (s + 1) * row_h).y for s in slot]
        where = np.array([(0.0, yy, 0.0) if s >= 0 else tuple(OFFSCREEN)
                          for s, yy in zip(slot, y, strict=True)])  # fmt: skip
        for axis in range(3):
            _keys(row, "location", frames, where[:, axis], index=axis, constant=True)
    return made


def _label(words, key):
    from .core import half_joint_words

    return half_joint_words.name_of(words, key)


def remove_hud() -> int:
    """Deletes every HUD object, its data, materials and actions, and the collection."""
    n = 0
    for ob in [o for o in bpy.data.objects if o.get(HUD_TAG)]:
        data = ob.data
        bpy.data.objects.remove(ob)
        n += 1
        if data is not None and data.users == 0:
            if isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
            else:
                bpy.data.curves.remove(data)
    for mat in [m for m in bpy.data.materials if m.get(HUD_TAG) and m.users == 0]:
        bpy.data.materials.remove(mat)
    col = bpy.data.collections.get(COLLECTION)
    if col is not None:
        bpy.data.collections.remove(col)
    for act in [a for a in bpy.data.actions if a.name.startswith("HJHud.") and a.users == 0]:
        bpy.data.actions.remove(act)
    return n
