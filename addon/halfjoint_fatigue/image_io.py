"""PNG in and out as numpy arrays, top row first, by Blender's own image code (the one image
library sure to be there, in every Blender version and chroot)."""

import bpy
import numpy as np


def read_png(path) -> np.ndarray:
    """(h, w, 3) float32 in [0, 1], row 0 at the top, as written (no colour transform)."""
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
    finally:
        bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[::-1, :, :3].copy()


def write_png(path, rgb) -> str:
    """Writes (h, w, 3) floats in [0, 1], row 0 at the top."""
    h, w = rgb.shape[:2]
    rgba = np.ones((h, w, 4), dtype=np.float32)
    rgba[:, :, :3] = np.clip(rgb[::-1], 0.0, 1.0)
    img = bpy.data.images.new("hj_png_out", w, h, alpha=False)
    try:
        img.pixels.foreach_set(rgba.ravel())
        img.filepath_raw = path
        img.file_format = "PNG"
        img.save()
    finally:
        bpy.data.images.remove(img)
    return path
