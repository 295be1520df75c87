"""Frame ranges of the command line (``--frames A:B``, ``--frame N``) and their limits.

One grammar for every subcommand (bake, render, analyze): two integers, the start and the
end, both included, separated by a colon; spaces around them are allowed, a sign is
allowed (Blender has negative frames). ``12``, ``1:``, ``1:2:3``, ``1.5:3`` and ``9:3``
are errors.

Limits, checked before any work:

- Blender's frame limits, ``MIN_FRAME``..``MAX_FRAME`` (Blender's MINAFRAME/MAXFRAME): a
  frame outside is clamped by ``scene.frame_set``, so frames 2000000.. would be computed at
  1048574 and labelled 2000000..;
- the size of a bake, frames x (half-joints + ``FRAME_OVERHEAD``) <= ``MAX_CELLS``: a bake
  keeps every frame's outputs in memory until it writes them, ~21 numpy arrays per frame
  (measured with Blender 3.4 on the 9-dof test arm: 4.2 kB a frame for 18 half-joints,
  ~100 bytes per half-joint and the arrays' own headers worth ~24 half-joints), and the CSV
  gets one row per frame and half-joint. 20 million is about 2 GB in memory and a CSV of
  up to ~1.7 GB; beyond that a bake is refused up front with the numbers instead of
  running out of memory hours later.

bpy-free: the launchers (which run outside Blender) and the Blender side share it.
"""

import re

MIN_FRAME = -1048574  # Blender's MINAFRAME
MAX_FRAME = 1048574  # Blender's MAXFRAME
MAX_CELLS = 20_000_000  # frames x (half-joints + FRAME_OVERHEAD) of one bake (see above)
FRAME_OVERHEAD = 24  # a frame's array headers, in half-joints' worth of memory

_RANGE = re.compile(r"\s*([+-]?\d+)\s*:\s*([+-]?\d+)\s*")
_FRAME = re.compile(r"\s*([+-]?\d+)\s*")


class FrameRangeError(ValueError):
    """A frame range the user can fix: the message is one line that names the option."""


def check_frame(frame: int, option: str = "--frame") -> int:
    if not MIN_FRAME <= frame <= MAX_FRAME:
        raise FrameRangeError(
            f"{option} {frame}: outside Blender's frame limits {MIN_FRAME}..{MAX_FRAME}"
        )
    return frame


def parse_frame(text: str, option: str = "--frame") -> int:
    m = _FRAME.fullmatch(text or "")
    if not m:
        raise FrameRangeError(f"{option} must be an integer frame, got {text!r}")
    return check_frame(int(m.group(1)), option)


def parse(text: str | None, option: str = "--frames") -> tuple | None:
    """``"A:B"`` -> (A, B), inside Blender's limits, A <= B; None -> None (the scene's)."""
    if text is None:
        return None
    m = _RANGE.fullmatch(text)
    if not m:
        raise FrameRangeError(f"{option} must be A:B with integers, got {text!r}")
    a, b = int(m.group(1)), int(m.group(2))
    if b < a:
        raise FrameRangeError(f"{option} {text}: the end comes before the start")
    check_limits(a, b, option)
    return a, b


def check_limits(a: int, b: int, option: str = "--frames") -> None:
    for f in (a, b):
        if not MIN_FRAME <= f <= MAX_FRAME:
            raise FrameRangeError(
                f"{option} {a}:{b}: frame {f} is outside Blender's frame limits "
                f"{MIN_FRAME}..{MAX_FRAME}"
            )


def n_frames(a: int, b: int) -> int:
    return b - a + 1


def check_size(a: int, b: int, n_half_joints: int, cap: int = MAX_CELLS, option="--frames"):
    """Refuses a bake larger than ``cap`` (frames x (half-joints + overhead)), with the
    numbers and the most frames this rig may bake at once."""
    per_frame = n_half_joints + FRAME_OVERHEAD
    cells = n_frames(a, b) * per_frame
    if cells > cap:
        raise FrameRangeError(
            f"{option} {a}:{b}: {n_frames(a, b)} frames x ({n_half_joints} half-joints + "
            f"{FRAME_OVERHEAD}) = {cells}, more than the size cap of {cap} "
            f"(at most {cap // per_frame} frames for this rig; bake in parts)"
        )
