"""Inside ``blender --background``: import a clip, analyse it, write the reports.

Run by halfjoint_cli/analyze.py with one JSON argument after ``--``. Exit codes: 0 done,
2 bad input (not motion, no action, NaNs, no humanoid, ...), 1 unexpected failure. The
reports are written to a temporary folder next to ``--out`` and moved into place only when
everything succeeded (analysis_report.write_reports); the clip file is only read.
"""

import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
T_START = time.perf_counter()


def fail(msg, code=2):
    print(f"halfjoint analyze: error: {msg}", file=sys.stderr)
    sys.stderr.flush()
    sys.stdout.flush()
    os._exit(code)  # Blender's own exit path would turn every code into 0 or 1


def log(msg):
    print(f"halfjoint analyze: {msg}", flush=True)


def main():
    job = json.loads(sys.argv[sys.argv.index("--") + 1])
    for p in (
        os.path.join(ROOT, "addon"),
        os.path.join(os.environ.get("HALFJOINT_BUILD", os.path.join(ROOT, "build")), "python"),
    ):
        if p not in sys.path:
            sys.path.insert(0, p)
    import addon_utils
    import bpy

    def raise_(exc):
        raise exc

    addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=raise_)
    from halfjoint_fatigue import analysis, analysis_report, motion_import, native

    if native.load() is None:
        fail(native.error, 1)
    t0 = time.perf_counter()
    try:
        obj, info = motion_import.load_clip(job["clip"], job.get("armature"), job.get("bvh_scale"))
    except motion_import.MotionError as exc:
        fail(str(exc))
    # A .blend's add-on settings survive reading a file only if the add-on is enabled:
    # enabling happened before, so the scene's own settings are there; CLI flags win.
    scene = bpy.context.scene
    for k, v in job["settings"].items():
        setattr(scene.halfjoint, k, v)
    t_import = time.perf_counter() - t0
    a, b = job["frames"] or (info.frame_start, info.frame_end)
    if a < info.frame_start or b > info.frame_end:
        fail(f"--frames {a}:{b} is outside the clip's frames {info.frame_start}:{info.frame_end}")
    log(f"{info.kind} {os.path.basename(info.path)}: armature {obj.name!r}, "
        f"{info.fps:g} fps, frames {info.frame_start}:{info.frame_end}"
        + (f", unit {info.unit}" if info.unit else ""))  # fmt: skip
    dynamics = bool(job.get("dynamics"))
    window = job.get("dynamics_window") or analysis.default_dynamics_window(info.fps)
    if dynamics and window > b - a + 1:
        fail(f"--dynamics-window {window} is longer than the {b - a + 1} frames analysed ({a}:{b})")
    log(f"analysing frames {a}:{b} every {job['step']} frame(s)"
        + (f", dynamics (window {window} frames)" if dynamics else ", statics"))  # fmt: skip
    try:
        aj = analysis.AnalysisJob(
            scene, obj, a, b, job["step"], fps=info.fps,
            time_offset_s=info.time_offset_s + (a - info.frame_start) / info.fps,
            dynamics=dynamics, dynamics_window=window,
        )  # fmt: skip
        aj.run(report=lambda line: print(line, flush=True))
    except (analysis.AnalysisError, ValueError) as exc:
        fail(str(exc))
    aj.timings["import_s"] = t_import
    aj.timings["process_s_before_write"] = time.perf_counter() - T_START
    t_write = time.perf_counter()
    try:
        paths = analysis_report.write_reports(aj, info, job["out"], video=job.get("video") and job)
    except analysis_report.ReportError as exc:
        fail(str(exc))
    for p in paths:
        log(f"wrote {p}")
    log(f"reports written in {time.perf_counter() - t_write:.2f} s; "
        f"{time.perf_counter() - T_START:.2f} s since this script started")  # fmt: skip
    n = len(aj.frames)
    loop = aj.timings["loop_s"]
    log(
        f"{n} frames: import {t_import:.2f} s, poses {aj.timings['read_poses_s']:.2f} s, "
        f"contacts {aj.timings['contacts_s']:.2f} s, core loop {loop:.2f} s "
        f"({n / loop if loop > 0 else float('inf'):.0f} frames/s)"
    )
    sys.stdout.flush()


try:
    main()
except SystemExit:
    raise
except BaseException as exc:  # noqa: BLE001 - a clear one-line message, then exit 1
    import traceback

    traceback.print_exc()
    fail(f"{type(exc).__name__}: {exc}", 1)
sys.stdout.flush()
os._exit(0)
