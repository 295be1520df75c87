"""GPU drawing differences between Blender versions, in one place (overlay only).

- Builtin shader names: 3.4 accepts "POLYLINE_SMOOTH_COLOR" and the "3D_" prefixed names;
  4.x only the unprefixed ones. The polyline shaders draw wide, anti-aliased lines on every
  backend (plain ``gpu.state.line_width_set`` is capped at 1 px on Metal and Vulkan) and
  need the ``viewportSize`` and ``lineWidth`` uniforms.
- ``bgl`` is gone in 5.0: blending goes through ``gpu.state``.
- In ``--background`` every ``gpu`` drawing call raises and ``gpu.platform`` getters
  segfault: callers check ``drawing_available()`` first and never touch ``gpu.platform``.
"""

import bpy

# Smooth-colour line shaders, best first: (name, is_polyline).
_LINE_SHADERS = (
    ("POLYLINE_SMOOTH_COLOR", True),
    ("SMOOTH_COLOR", False),
    ("3D_SMOOTH_COLOR", False),
)

_cache: dict = {}


def drawing_available() -> bool:
    """False in --background, where every gpu drawing call raises."""
    return not bpy.app.background


def line_shader():
    """(shader, is_polyline) for per-vertex-colour 3D lines, or (None, False)."""
    if "line" in _cache:
        return _cache["line"]
    result = (None, False)
    if drawing_available():
        import gpu

        for name, is_polyline in _LINE_SHADERS:
            try:
                result = (gpu.shader.from_builtin(name), is_polyline)
                break
            except (ValueError, SystemError):
                continue
    _cache["line"] = result
    return result


def set_line_uniforms(shader, is_polyline: bool, width: float, region) -> None:
    """Line width, the polyline shaders' way or the fixed-function way."""
    import gpu

    if is_polyline:
        shader.uniform_float("viewportSize", (float(region.width), float(region.height)))
        shader.uniform_float("lineWidth", float(width))
    else:
        gpu.state.line_width_set(float(width))


def begin_overlay_state() -> None:
    import gpu

    gpu.state.blend_set("ALPHA")
    # Drawn over the mesh like bones in X-ray: the arcs sit inside the body.
    gpu.state.depth_test_set("NONE")


def end_overlay_state(is_polyline: bool) -> None:
    import gpu

    gpu.state.blend_set("NONE")
    if not is_polyline:
        gpu.state.line_width_set(1.0)


# Smooth-colour triangle shaders (the legend), best first; POST_PIXEL positions are given
# as (x, y, 0) so the 3D variant serves where no 2D one exists.
_TRI_SHADERS = ("SMOOTH_COLOR", "3D_SMOOTH_COLOR", "2D_SMOOTH_COLOR")


def tri_shader():
    """A per-vertex-colour shader for triangles, or None."""
    if "tri" in _cache:
        return _cache["tri"]
    result = None
    if drawing_available():
        import gpu

        for name in _TRI_SHADERS:
            try:
                result = gpu.shader.from_builtin(name)
                break
            except (ValueError, SystemError):
                continue
    _cache["tri"] = result
    return result


def text_size(font_id: int, pixels: float) -> None:
    """``blf.size``: 3.x takes a dpi argument (72: the size is in pixels), 4.0 dropped it."""
    import blf

    try:
        blf.size(font_id, pixels)
    except TypeError:
        blf.size(font_id, pixels, 72)


def ui_scale() -> float:
    """The interface scale (Preferences > Interface > Resolution Scale, and HiDPI)."""
    prefs = getattr(bpy.context, "preferences", None)
    system = getattr(prefs, "system", None)
    return float(getattr(system, "ui_scale", 1.0) or 1.0)


def begin_pixel_state() -> None:
    import gpu

    gpu.state.blend_set("ALPHA")
    gpu.state.depth_test_set("NONE")


def end_pixel_state() -> None:
    import gpu

    gpu.state.blend_set("NONE")
