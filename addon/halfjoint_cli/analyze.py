"""``halfjoint analyze CLIP --out DIR ...``: fatigue of recorded motion (BVH, FBX, .blend).

Checks what can be checked without Blender (the file, the options, that ``--out`` can be
written) before starting it; the Blender side is blender_analyze.py. Nothing is written
unless the whole analysis succeeds: the reports go to a temporary folder next to ``--out``
and are moved into place at the end.
"""

import json
import os
import tempfile

from . import checks
from .launch import ROOT, ensure_module, run_in_blender
from .main import UsageError

CLIP_TYPES = (".bvh", ".fbx", ".blend")
# The add-on's analysis.MIN_DYNAMICS_WINDOW: this side runs without Blender, so without
# the add-on's imports. The default window depends on the clip's frame rate (Blender side).
MIN_WINDOW = 5


def add_parser(sub):
    p = sub.add_parser(
        "analyze", help="analyse a motion clip (.bvh/.fbx/.blend): contacts, statics, fatigue"
    )
    p.add_argument("clip", metavar="CLIP")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the reports")
    p.add_argument("--frames", metavar="A:B", help="frame range (default: the whole clip)")
    p.add_argument("--step", type=int, default=1, metavar="N", help="analyse every N-th frame")
    p.add_argument("--body-mass", type=float, metavar="KG", help="default: the scene's (75)")
    p.add_argument("--sex", choices=("male", "female"), help="default: the scene's (male)")
    p.add_argument(
        "--percentile",
        type=float,
        metavar="P",
        help="strength percentile (default: the scene's, 50)",
    )
    p.add_argument("--strength-multiplier", type=float, metavar="X")
    p.add_argument("--factors", choices=("continuous", "paper_literal"))
    p.add_argument("--integrator", choices=("exact", "paper_euler"))
    p.add_argument("--w-rest", type=float, metavar="S", help="MHT window at rest (s)")
    p.add_argument("--w-load", type=float, metavar="S", help="MHT window under load (s)")
    p.add_argument("--armature", help="armature object of a .blend (default: the animated one)")
    p.add_argument("--bvh-scale", type=float, metavar="M",
                   help="metres per BVH unit (default: from the skeleton's height)")  # fmt: skip
    p.add_argument("--dynamics", action="store_true",
                   help="torques with the segments' accelerations (inverse dynamics, "
                        "docs/DYNAMICS.md) instead of the static ones; the ground reaction "
                        "from the body's momentum, split between the feet as in the statics")  # fmt: skip
    p.add_argument("--dynamics-window", type=int, default=None, metavar="N",
                   help="clip frames of the smoothing differentiator with --dynamics: odd, "
                        f">= {MIN_WINDOW}, at most the analysed range (default: the odd number "
                        "nearest 0.1 s of clip, 13 at 120 Hz, 5 at 30 Hz)")  # fmt: skip
    p.add_argument("--video", action="store_true",
                   help="also render a short review video with the fatigue arcs (review.mp4)")  # fmt: skip
    p.add_argument("--video-seconds", type=float, default=4.0, metavar="S",
                   help="length of the review video in clip seconds (default 4)")  # fmt: skip
    return p


def parse_frames(text):
    """--frames A:B -> [A, B]: the grammar and limits of every subcommand (core/frame_range)."""
    return checks.frames(text)


def check_dynamics_window(args, frames):
    """--dynamics-window: odd, >= 5, within --frames (the clip's length is checked once it is
    read, before the analysis). Given without --dynamics it is an error, not ignored."""
    w = args.dynamics_window
    if w is None:
        return None  # the clip's default, once its frame rate is known
    if not args.dynamics:
        raise UsageError("--dynamics-window needs --dynamics")
    if w < MIN_WINDOW:
        raise UsageError(f"--dynamics-window {w} is too small: at least {MIN_WINDOW} frames")
    if w % 2 == 0:
        raise UsageError(f"--dynamics-window {w} is even: it must be odd (centred on its frame)")
    if frames is not None and w > frames[1] - frames[0] + 1:
        raise UsageError(
            f"--dynamics-window {w} is longer than --frames {frames[0]}:{frames[1]} "
            f"({frames[1] - frames[0] + 1} frames)"
        )
    return w


def check_out(out: str) -> None:
    """--out must be a folder we can create or replace: fail before any work."""
    if os.path.exists(out) and not os.path.isdir(out):
        raise UsageError(f"--out {out!r} exists and is not a folder")
    parent = os.path.dirname(os.path.abspath(out)) or "."
    probe = parent
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe):
        raise UsageError(f"--out {out!r}: {probe!r} is not a folder")
    # access() says yes to root everywhere: really create (and remove) a folder there.
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".halfjoint-probe-", dir=probe))
    except OSError as exc:
        raise UsageError(
            f"--out {out!r}: cannot write in {probe!r} ({exc.strerror or exc})"
        ) from None


def run(args) -> int:
    clip = os.path.abspath(args.clip)
    if not os.path.isfile(clip) or not os.access(clip, os.R_OK):
        raise UsageError(f"cannot read {args.clip!r}: no such readable file")
    ext = os.path.splitext(clip)[1].lower()
    if ext not in CLIP_TYPES:
        raise UsageError(
            f"{args.clip!r}: unknown clip type {ext!r} (expected {', '.join(CLIP_TYPES)})"
        )
    if args.step < 1:
        raise UsageError(f"--step must be >= 1, got {args.step}")
    if args.body_mass is not None and not args.body_mass > 0:
        raise UsageError(f"--body-mass must be positive, got {args.body_mass}")
    if args.percentile is not None and not 0 < args.percentile < 100:
        raise UsageError(f"--percentile must be between 0 and 100, got {args.percentile}")
    for name in ("strength_multiplier", "w_rest", "w_load", "bvh_scale"):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise UsageError(f"--{name.replace('_', '-')} must be positive, got {v}")
    if not args.video_seconds > 0:
        raise UsageError("--video-seconds must be positive")
    frames = parse_frames(args.frames)
    window = check_dynamics_window(args, frames)
    out = os.path.abspath(args.out)
    check_out(out)
    job = {
        "clip": clip,
        "out": out,
        "frames": frames,
        "step": args.step,
        "settings": {
            k: v
            for k, v in (
                ("body_mass", args.body_mass),
                ("sex", args.sex),
                ("percentile", args.percentile),
                ("strength_multiplier", args.strength_multiplier),
                ("factors", args.factors),
                ("integrator", args.integrator),
                ("w_rest", args.w_rest),
                ("w_load", args.w_load),
            )
            if v is not None
        },
        "armature": args.armature,
        "bvh_scale": args.bvh_scale,
        "dynamics": bool(args.dynamics),
        "dynamics_window": window,
        "video": bool(args.video),
        "video_seconds": args.video_seconds,
    }
    try:
        ensure_module()
    except RuntimeError as exc:
        raise UsageError(str(exc)) from exc
    script = os.path.join(ROOT, "addon", "halfjoint_cli", "blender_analyze.py")
    return run_in_blender(script, [json.dumps(job)], "analyze")
