"""``halfjoint bake SCENE.blend --out DIR ...``: bake fatigue headless, write the reports."""

import json
import os

from .launch import ROOT, ensure_module, run_in_blender
from .main import UsageError


def add_parser(sub):
    p = sub.add_parser("bake", help="bake fatigue of a .blend's armature; write CSV/JSON/PNG")
    p.add_argument("scene", metavar="SCENE.blend")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the reports")
    p.add_argument("--frames", metavar="A:B", help="frame range (default: the scene's)")
    p.add_argument("--guards", choices=("on", "off"), help="fatigue guards (default: scene's)")
    p.add_argument("--time-scale", type=float, metavar="X", help="simulated s per animation s")
    p.add_argument("--armature", help="armature object (default: the scene's or the only one)")
    p.add_argument("--save", metavar="BAKED.blend", help="save the baked scene there")
    return p


def parse_frames(text):
    if text is None:
        return None
    parts = text.split(":")
    try:
        a, b = (int(parts[0]), int(parts[1])) if len(parts) == 2 else (None, None)
    except ValueError:
        a = b = None
    if a is None:
        raise UsageError(f"--frames must be A:B with integers, got {text!r}")
    if b < a:
        raise UsageError(f"--frames {text}: the end comes before the start")
    return [a, b]


def run(args) -> int:
    scene = os.path.abspath(args.scene)
    if not os.path.isfile(scene) or not os.access(scene, os.R_OK):
        raise UsageError(f"cannot read {args.scene!r}: no such readable file")
    frames = parse_frames(args.frames)
    if args.time_scale is not None and not args.time_scale > 0:
        raise UsageError("--time-scale must be positive")
    job = {
        "scene": scene,
        "out": os.path.abspath(args.out),
        "frames": frames,
        "guards": None if args.guards is None else args.guards == "on",
        "time_scale": args.time_scale,
        "armature": args.armature,
        "save": os.path.abspath(args.save) if args.save else None,
    }
    try:
        ensure_module()
    except RuntimeError as exc:
        raise UsageError(str(exc)) from exc
    script = os.path.join(ROOT, "addon", "halfjoint_cli", "blender_bake.py")
    return run_in_blender(script, [json.dumps(job)])
