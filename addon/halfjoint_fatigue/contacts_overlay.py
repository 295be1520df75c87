"""Viewport marks under the feet in contact (the last analysis, at the current frame).

A flat ring on the floor under each foot point touching (heel, ball), drawn by a
``POST_VIEW`` draw handler of its own. Drawing goes through gpu_compat (shader names and
line widths per Blender version); in ``--background`` nothing is drawn, but
``marks(scene)`` still returns the geometry (tests read it).
"""

import math

import bpy
import numpy as np

from . import analysis, gpu_compat

RING_RADIUS = 0.06  # Blender units
RING_SEGMENTS = 24
COLOUR = (0.1, 0.9, 0.3, 0.9)
_handle = None
stats = {"draws": 0, "segments": 0, "error": ""}  # last draw (window tests read it)


def marks(scene) -> list:
    """[(centre (3,), radius)] of every foot point in contact at the current frame."""
    out = []
    frame = scene.frame_current
    for name, res in analysis.last_results.items():
        if scene.objects.get(name) is None:
            continue
        i = res.index(frame)
        if i is None:
            continue
        for (side, point), on in res.touching.items():
            if on[i]:
                p = np.array(res.foot_points[(side, point)][i], dtype=float)
                out.append((p, RING_RADIUS))
    return out


def ring_lines(centre, radius) -> list:
    """Line segments (pairs of points) of a horizontal ring."""
    pts = [
        (centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), centre[2])
        for a in np.linspace(0.0, 2.0 * math.pi, RING_SEGMENTS + 1)
    ]
    out = []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        out += [a, b]
    return out


def _draw():
    try:
        scene = bpy.context.scene
        lines = []
        for centre, radius in marks(scene):
            lines += ring_lines(centre, radius)
        if not lines:
            return
        shader, is_polyline = gpu_compat.line_shader()
        if shader is None:
            return
        from gpu_extras.batch import batch_for_shader

        colours = [COLOUR] * len(lines)
        batch = batch_for_shader(shader, "LINES", {"pos": lines, "color": colours})
        gpu_compat.begin_overlay_state()
        shader.bind()
        gpu_compat.set_line_uniforms(shader, is_polyline, 3.0, bpy.context.region)
        batch.draw(shader)
        gpu_compat.end_overlay_state(is_polyline)
        stats["draws"] += 1
        stats["segments"] = len(lines) // 2
        stats["error"] = ""
    except Exception as exc:  # a draw callback must not raise
        stats["error"] = f"{type(exc).__name__}: {exc}"
        print(f"halfjoint contacts overlay: {exc}")


def register():
    global _handle
    if _handle is None and gpu_compat.drawing_available():
        _handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")


def unregister():
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
        _handle = None


stats = {"draws": 0, "segments": 0, "error": ""}  # last draw (window tests read it)
