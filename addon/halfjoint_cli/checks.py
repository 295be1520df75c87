"""Checks of command-line values shared by the subcommands (bpy-free, numpy-free).

Each raises ``UsageError`` (exit 2, one line naming the option and the value) before
Blender is started, so that nothing is computed on a value that would be clamped,
ignored or turned into something else later (Blender clamps inf to 3.4e38 in a float
setting, a nan arc thickness draws nothing).
"""

import math
import os

from halfjoint_fatigue.core import frame_range, reports

from .main import UsageError

MAX_TIME_SCALE = 1.0e6  # scene_inputs.MAX_TIME_SCALE: one frame = 11.6 simulated hours


def finite(option, value, lo=-math.inf, hi=math.inf, lo_open=False):
    """A finite float in [lo, hi] ((lo, hi] with ``lo_open``); None passes (not given)."""
    if value is None:
        return None
    if not math.isfinite(value):
        raise UsageError(f"{option} must be a finite number, got {value}")
    if value < lo or value > hi or (lo_open and value == lo):
        left = "(" if lo_open else "["
        raise UsageError(f"{option} must be in {left}{lo:g}, {hi:g}], got {value:g}")
    return value


def integer(option, value, lo, hi):
    if value is not None and not lo <= value <= hi:
        raise UsageError(f"{option} must be in [{lo}, {hi}], got {value}")
    return value


def frames(text, option="--frames"):
    try:
        r = frame_range.parse(text, option)
    except frame_range.FrameRangeError as exc:
        raise UsageError(str(exc)) from None
    return list(r) if r is not None else None


def frame(value, option="--frame"):
    if value is None:
        return None
    try:
        return frame_range.check_frame(value, option)
    except frame_range.FrameRangeError as exc:
        raise UsageError(str(exc)) from None


def out_dir(text, names=reports.REPORT_NAMES, force=False, option="--out"):
    """An output folder that can be written, holding no earlier ``names`` unless ``force``."""
    if not text or not text.strip():
        raise UsageError(f"{option} must name a folder, got {text!r}")
    path = os.path.abspath(text)
    try:
        reports.check_out_dir(path, names, force)
    except reports.ReportError as exc:
        raise UsageError(f"{option}: {exc}") from None
    return path


def save_path(text, option="--save", out=None):
    """A .blend path whose folder exists and can be written (checked before baking), or a
    file straight in ``out`` (the reports' folder, checked by out_dir, made when the reports
    are moved into place; the scene is saved after them)."""
    if text is None:
        return None
    if not text.strip():
        raise UsageError(f"{option} must name a file, got {text!r}")
    path = os.path.abspath(text)
    folder = os.path.dirname(path)
    if os.path.isdir(path):
        raise UsageError(f"{option} {text}: is a folder")
    if out is not None and folder == os.path.abspath(out):
        return path
    if not os.path.isdir(folder):
        raise UsageError(f"{option} {text}: no folder {folder}")
    try:
        reports.check_out_dir(folder, (), force=True)
    except reports.ReportError as exc:
        raise UsageError(f"{option}: {exc}") from None
    return path
