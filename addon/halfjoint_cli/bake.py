"""``halfjoint bake SCENE.blend --out DIR ...``: bake fatigue headless, write the reports.

Every option is checked here, before Blender starts (checks.py): the frame range against
Blender's limits, the time scale, the output folder (writable, no earlier reports unless
``--force``). The Blender side (blender_bake.py) checks what needs the scene: the armature,
the rig's inputs (scene_inputs), the size of the bake (frames x half-joints).
"""

import json
import os

from . import checks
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
    p.add_argument("--force", action="store_true", help="overwrite earlier reports in --out")
    return p


def parse_frames(text):
    """--frames A:B -> [A, B] (core/frame_range.py's grammar and limits), None -> None."""
    return checks.frames(text)


def run(args) -> int:
    scene = os.path.abspath(args.scene)
    if not os.path.isfile(scene) or not os.access(scene, os.R_OK):
        raise UsageError(f"cannot read {args.scene!r}: no such readable file")
    frames = parse_frames(args.frames)
    checks.finite("--time-scale", args.time_scale, 0.0, checks.MAX_TIME_SCALE, lo_open=True)
    out = checks.out_dir(args.out, force=args.force)
    save = checks.save_path(args.save, out=out)
    if save is not None and os.path.abspath(save) == scene:
        raise UsageError(f"--save {args.save}: that is the input scene (it is never modified)")
    job = {
        "scene": scene,
        "out": out,
        "frames": frames,
        "guards": None if args.guards is None else args.guards == "on",
        "time_scale": args.time_scale,
        "armature": args.armature,
        "save": save,
        "force": bool(args.force),
    }
    try:
        ensure_module()
    except RuntimeError as exc:
        raise UsageError(str(exc)) from exc
    script = os.path.join(ROOT, "addon", "halfjoint_cli", "blender_bake.py")
    return run_in_blender(script, [json.dumps(job)], "bake")
