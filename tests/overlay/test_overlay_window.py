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
on Debian 13, i.e. the Blender 4.3 run of scripts/blender43.sh overlay) the same rectangle
is read from the X server, which shows the real window (see screenshot()).
"""

import math
import os
import shutil
import sys
import threading
import traceback

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.environ.get("HALFJOINT_ROOT") or os.path.dirname(os.path.dirname(HERE))
ARTIFACTS = os.environ.get("HALFJOINT_ARTIFACTS") or os.path.join(
    ROOT, "tests", "artifacts", "overlay"
)
SCENE = os.path.join(ROOT, "sample_scenes", "arm_lift.blend")
WATCHDOG_SECONDS = 240  # an exception or a stuck redraw must not hang CI
LOW_FRAME, HIGH_FRAME = 40, 280
SHOULDER_DEG, ELBOW_DEG = 35.0, 75.0  # the scene's curl hold

results = {}
failures = []


def _abs(path):
    return path if os.path.isabs(path) else os.path.join(ROOT, path)


def _setup_paths():
    build = _abs(os.environ.get("HALFJOINT_BUILD", "build"))
    for p in (os.path.join(ROOT, "addon"), os.path.join(build, "python")):
        if p not in sys.path:
            sys.path.insert(0, p)
    os.environ.setdefault("HALFJOINT_BUILD", build)
    bpy.context.preferences.view.show_splash = False


def _die(code, message):
    print(f"test_overlay_window: {message}")
    sys.stdout.flush()
    os._exit(code)


def check(cond, message):
    print(("PASS " if cond else "FAIL ") + message)
    if not cond:
        failures.append(message)


# --------------------------------------------------------------------------- scene
def enable_addon():
    import addon_utils

    def _raise(exc):
        raise exc

    addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=_raise)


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


def view3d():
    window = bpy.context.window_manager.windows[0]
    # The biggest 3D view of the default layout.
    area = max(
        (a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height
    )
    region = next(r for r in area.regions if r.type == "WINDOW")
    return window, area, region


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
    """The 3D view's area as on screen, saved as ``<name>.png`` in ARTIFACTS.

    Blender's own operator reads the window's GL front buffer. With Mesa 25's software
    GLX (Debian 13, Blender 4.3) that read returns only zeros although the window shows
    everything: the X server holds the real pixels. So when the operator's image is all
    black (never the case for Blender's grey UI), the same rectangle is read from the X
    server instead -- still a screenshot of the real window, overlay included.
    """
    window, area, region = view3d()
    path = os.path.join(ARTIFACTS, f"{name}.png")
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot_area(filepath=path)
    px = load_pixels(path)
    if float(px[..., :3].max()) > 0.0:
        results.setdefault("shot_source", "screen.screenshot_area")
        return path
    h, w = px.shape[:2]
    # screenshot_area crops the area's inner rectangle: one pixel in from a shared edge.
    x0 = window.x + area.x + (1 if area.x > 0 else 0)
    y0 = window.y + area.y + (1 if area.y > 0 else 0)
    save_pixels(x11_screen_pixels()[y0 : y0 + h, x0 : x0 + w], path)
    results["shot_source"] = "the X server (screenshot_area came back black)"
    return path


def x11_screen_pixels():
    """(h, w, 4) float32 RGBA of the X screen ($DISPLAY), row 0 at the bottom."""
    import ctypes
    import ctypes.util

    import numpy as np

    class XImage(ctypes.Structure):
        _fields_ = [
            ("width", ctypes.c_int),
            ("height", ctypes.c_int),
            ("xoffset", ctypes.c_int),
            ("format", ctypes.c_int),
            ("data", ctypes.POINTER(ctypes.c_ubyte)),
            ("byte_order", ctypes.c_int),
            ("bitmap_unit", ctypes.c_int),
            ("bitmap_bit_order", ctypes.c_int),
            ("bitmap_pad", ctypes.c_int),
            ("depth", ctypes.c_int),
            ("bytes_per_line", ctypes.c_int),
            ("bits_per_pixel", ctypes.c_int),
            ("red_mask", ctypes.c_ulong),
            ("green_mask", ctypes.c_ulong),
            ("blue_mask", ctypes.c_ulong),
        ]

    x = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
    x.XOpenDisplay.restype = ctypes.c_void_p
    x.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x.XDefaultScreen.argtypes = [ctypes.c_void_p]
    x.XDisplayWidth.argtypes = x.XDisplayHeight.argtypes = [ctypes.c_void_p, ctypes.c_int]
    x.XDefaultRootWindow.restype = ctypes.c_ulong
    x.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
    x.XGetImage.restype = ctypes.POINTER(XImage)
    x.XGetImage.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_int]
    x.XGetImage.argtypes += [ctypes.c_uint, ctypes.c_uint, ctypes.c_ulong, ctypes.c_int]
    x.XDestroyImage.argtypes = [ctypes.POINTER(XImage)]
    x.XCloseDisplay.argtypes = [ctypes.c_void_p]
    display = x.XOpenDisplay(None)
    if not display:
        raise RuntimeError(f"cannot open the X display {os.environ.get('DISPLAY')!r}")
    try:
        scr = x.XDefaultScreen(display)
        w, h = x.XDisplayWidth(display, scr), x.XDisplayHeight(display, scr)
        ptr = x.XGetImage(display, x.XDefaultRootWindow(display), 0, 0, w, h, 0xFFFFFFFF, 2)
        if not ptr:
            raise RuntimeError("XGetImage failed")
        try:
            img = ptr.contents
            if img.bits_per_pixel != 32:
                raise RuntimeError(f"X screen with {img.bits_per_pixel} bits per pixel")
            raw = ctypes.string_at(img.data, img.bytes_per_line * h)
            order = "<u4" if img.byte_order == 0 else ">u4"  # LSBFirst / MSBFirst
            v = np.frombuffer(raw, dtype=order).reshape(h, -1)[:, :w]
            out = np.ones((h, w, 4), dtype=np.float32)
            for c, mask in enumerate((img.red_mask, img.green_mask, img.blue_mask)):
                shift = (mask & -mask).bit_length() - 1
                out[..., c] = ((v & mask) >> shift) / float(mask >> shift)
        finally:
            x.XDestroyImage(ptr)
    finally:
        x.XCloseDisplay(display)
    return out[::-1]  # X rows run top-down


def save_pixels(px, path):
    """Writes (h, w, 4) float RGBA (row 0 at the bottom) as a PNG."""
    import numpy as np

    h, w = px.shape[:2]
    img = bpy.data.images.new("halfjoint_shot", w, h, alpha=True)
    img.pixels.foreach_set(np.ascontiguousarray(px, dtype=np.float32).ravel())
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)


def load_pixels(path):
    import numpy as np

    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)  # row 0 is the bottom, as in region coordinates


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

    window, area, region = view3d()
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

    window, area, region = view3d()
    arm = bpy.context.scene.halfjoint.armature
    arm.data.bones.active = arm.data.bones["DEF-forearm.R"]
    errors = []
    drawn = []

    class Holder:
        def __init__(self, layout):
            self.layout = layout

    def draw(menu, context):
        for cls in panel.classes:
            try:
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
    from halfjoint_fatigue import gpu_compat, overlay

    shader, is_polyline = gpu_compat.line_shader()
    check(
        shader is not None and overlay._state.draw_calls > 0,
        f"the draw callback drew ({overlay._state.draw_calls} draws, "
        f"{'polyline' if is_polyline else 'plain'} line shader)",
    )
    check(not overlay._state.error, f"no overlay error ({overlay._state.error!r})")
    if os.environ.get("HALFJOINT_UPDATE_DOCS_IMAGE") == "1" and not failures:
        dst = os.path.join(ROOT, "docs", "images", "overlay.png")
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        shutil.copyfile(low["path"], dst)  # mid-hold: two colours, one arc nearly full
        print(f"copied {low['path']} -> {dst}")
    _die(1 if failures else 0, f"{len(failures)} failure(s)" if failures else "all passed")


def run_steps(steps, delay=0.6):
    """Runs the steps from a timer, one per tick, so the window redraws in between."""
    queue = list(steps)

    def tick():
        try:
            if not queue:
                return None
            queue.pop(0)()
            return delay
        except Exception:  # an exception in a timer hangs Blender: fail loudly instead
            traceback.print_exc()
            _die(1, "step failed")

    bpy.app.timers.register(tick, first_interval=1.5)


def main():
    if bpy.app.background:
        _die(2, "needs a window: run under xvfb-run without --background")
    threading.Timer(WATCHDOG_SECONDS, _die, (3, "watchdog: timed out")).start()
    try:
        _setup_paths()
        os.makedirs(ARTIFACTS, exist_ok=True)
        enable_addon()
        build_scene()
    except Exception:
        traceback.print_exc()
        _die(1, "setup failed")
    run_steps(
        [
            # After open_mainfile the old window pointers are stale: look the view up anew.
            lambda: frame_view(view3d()[1]),
            step_frame(LOW_FRAME),
            step_shot("low_on"),
            step_frame(HIGH_FRAME),
            step_shot("high_on"),
            step_overlay_off,
            step_shot("high_off"),
            step_panels,
            step_finish,
        ]
    )


main()
