"""Screenshots of a real Blender window for the tests in tests/overlay, and their pixels.

Pixels are (h, w, 4) float32 RGBA arrays with row 0 at the bottom, as in Blender's region
coordinates.
"""

import os

import bpy
import numpy as np
import window_harness as wh


def screenshot_area(name, directory):
    """The biggest 3D view's area as on screen, saved as ``<name>.png``; (path, source).

    Blender's own operator reads the window's GL front buffer. With Mesa 25's software
    GLX (Debian 13, Blender 4.3) that read returns only zeros although the window shows
    everything: the X server holds the real pixels. So when the operator's image is all
    black (never the case for Blender's grey UI), the same rectangle is read from the X
    server instead -- still a screenshot of the real window, overlay included.
    """
    window, area, _region = wh.view3d()
    path = os.path.join(directory, f"{name}.png")
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot_area(filepath=path)
    px = load_pixels(path)
    if float(px[..., :3].max()) > 0.0:
        return path, "screen.screenshot_area"
    h, w = px.shape[:2]
    # screenshot_area crops the area's inner rectangle: one pixel in from a shared edge.
    x0 = window.x + area.x + (1 if area.x > 0 else 0)
    y0 = window.y + area.y + (1 if area.y > 0 else 0)
    save_pixels(x11_screen_pixels()[y0 : y0 + h, x0 : x0 + w], path)
    return path, "the X server (screenshot_area came back black)"


def x11_screen_pixels():
    """(h, w, 4) float32 RGBA of the X screen ($DISPLAY), row 0 at the bottom."""
    import ctypes
    import ctypes.util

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
    h, w = px.shape[:2]
    img = bpy.data.images.new("halfjoint_shot", w, h, alpha=True)
    img.pixels.foreach_set(np.ascontiguousarray(px, dtype=np.float32).ravel())
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)


def load_pixels(path):
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)  # row 0 is the bottom, as in region coordinates
