"""``halfjoint render SCENE.blend --out DIR ...``: turntable / animation review renders.

Renders PNG frames and an MP4 with a burnt-in caption (scene, frame, simulated time) and HUD
(colour legend, ranked bars of the most fatigued half-joints named in words, render_hud.py),
the fatigue shown by real arc geometry (render_arcs.py): all of it keyed scene data, so
render nodes need no add-on at render time. ``--sheet`` writes one contact sheet PNG instead
(contact_sheet.py). A scene without a bake is baked first (with
the reports written next to the frames); ``--no-bake`` turns that into an error that says how.
The Blender side is blender_render.py.
"""

import json
import os
import re

from . import checks
from .launch import ROOT, ensure_module, run_in_blender
from .main import UsageError

ENGINES = ("WORKBENCH", "EEVEE", "CYCLES")


def add_parser(sub):
    p = sub.add_parser("render", help="render a review (turntable) of a baked scene: PNG + MP4")
    p.add_argument("scene", metavar="SCENE.blend")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for frames and the MP4")
    p.add_argument("--turntable", action="store_true", help="orbit the camera once around")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--frame", type=int, metavar="N", help="freeze the animation at frame N")
    g.add_argument("--frames", metavar="A:B", help="play frames A..B (default: the scene's)")
    p.add_argument("--orbit-frames", type=int, default=48, metavar="K",
                   help="images of a frozen (--frame) turntable (default 48)")  # fmt: skip
    p.add_argument("--step", type=int, default=1, metavar="S", help="render every S-th frame")
    p.add_argument("--engine", type=str.upper, choices=ENGINES, default="WORKBENCH")
    p.add_argument("--resolution", default="640x360", metavar="WxH")
    p.add_argument("--samples", type=int, default=16, help="Cycles/Eevee samples")
    p.add_argument("--no-arcs", action="store_true", help="render without the fatigue arcs")
    p.add_argument("--guide", action="store_true", help="faint full-circle guide per dof")
    p.add_argument("--arc-min-peak", type=float, default=0.05, metavar="F",
                   help="no arcs for dofs whose fatigue never exceeds F (default 0.05)")  # fmt: skip
    p.add_argument("--arc-thickness", type=float, default=None, metavar="M",
                   help="arc tube radius in metres (default: from the arc radius, which "
                   "comes from the segment length)")  # fmt: skip
    p.add_argument("--arc-radius-scale", type=float, default=1.0, metavar="S",
                   help="arc radius relative to the default (default 1)")  # fmt: skip
    p.add_argument("--no-caption", action="store_true",
                   help="no burnt-in caption (scene, frame, simulated time)")  # fmt: skip
    p.add_argument("--no-hud", action="store_true",
                   help="no burnt-in legend and ranking of the most fatigued half-joints")  # fmt: skip
    p.add_argument("--hud-rows", type=int, default=5, metavar="N",
                   help="half-joints in the HUD's ranking (default 5)")  # fmt: skip
    p.add_argument("--sheet", action="store_true",
                   help="one PNG contact sheet instead of the shot: 6 frames where fatigue "
                   "peaks and changes most, and the fatigue plot (OUT/SCENE_sheet.png)")  # fmt: skip
    p.add_argument("--no-mp4", action="store_true", help="PNG frames only")
    p.add_argument("--no-bake", action="store_true",
                   help="fail on a scene without a bake instead of baking it first")  # fmt: skip
    p.add_argument("--save", metavar="REVIEW.blend", help="save the review scene there")
    return p


def parse_resolution(text):
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise UsageError(f"--resolution must be WxH, e.g. 640x360, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise UsageError(f"--resolution {text}: each side must be 16..8192 pixels")
    return [w, h]


def parse_frames(text):
    """--frames A:B -> [A, B] (core/frame_range.py's grammar and limits), None -> None."""
    return checks.frames(text)


MAX_IMAGES = 100_000  # rendered images of one run (frames / step, or orbit images)


def run(args) -> int:
    scene = os.path.abspath(args.scene)
    if not os.path.isfile(scene) or not os.access(scene, os.R_OK):
        raise UsageError(f"cannot read {args.scene!r}: no such readable file")
    checks.integer("--orbit-frames", args.orbit_frames, 2, MAX_IMAGES)
    checks.integer("--step", args.step, 1, 2 * checks.frame_range.MAX_FRAME)
    checks.integer("--samples", args.samples, 1, 1_000_000)
    checks.frame(args.frame)
    frames = parse_frames(args.frames)
    if frames is not None:
        n = (frames[1] - frames[0]) // args.step + 1
        if n > MAX_IMAGES:
            raise UsageError(
                f"--frames {args.frames} --step {args.step}: {n} images, more than the cap of "
                f"{MAX_IMAGES} (use a larger --step)"
            )
    # Arcs: a nan or 0 size draws nothing and the render would look fine without them.
    if args.arc_thickness is not None:
        checks.finite("--arc-thickness", args.arc_thickness, 0.0, 1.0, lo_open=True)
    checks.integer("--hud-rows", args.hud_rows, 1, 12)
    checks.finite("--arc-radius-scale", args.arc_radius_scale, 0.0, 100.0, lo_open=True)
    checks.finite("--arc-min-peak", args.arc_min_peak, 0.0, 1.0)
    # Frames are replaced on each run (render has no --force); the bake reports go to OUT/bake.
    out = checks.out_dir(args.out, names=(), force=True)
    save = checks.save_path(args.save)
    if save is not None and save == scene:
        raise UsageError(f"--save {args.save}: that is the input scene (it is never modified)")
    job = {
        "scene": scene,
        "out": out,
        "turntable": bool(args.turntable),
        "frame": args.frame,
        "frames": frames,
        "orbit_frames": args.orbit_frames,
        "step": args.step,
        "engine": args.engine,
        "resolution": parse_resolution(args.resolution),
        "samples": args.samples,
        "arcs": not args.no_arcs,
        "guide": bool(args.guide),
        "arc_min_peak": args.arc_min_peak,
        "arc_thickness": args.arc_thickness,
        "arc_radius_scale": args.arc_radius_scale,
        "caption": not args.no_caption,
        "hud": not args.no_hud,
        "hud_rows": args.hud_rows,
        "sheet": bool(args.sheet),
        "mp4": not args.no_mp4,
        "bake": not args.no_bake,
        "save": save,
    }
    try:
        ensure_module()
    except RuntimeError as exc:
        if job["bake"]:
            print(f"halfjoint render: warning: {exc}; a scene without a bake cannot be baked")
    script = os.path.join(ROOT, "addon", "halfjoint_cli", "blender_render.py")
    return run_in_blender(script, [json.dumps(job)], "render")
