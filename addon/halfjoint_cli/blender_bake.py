"""Inside ``blender --background``: open the scene, set the rig up, bake, write reports.

Run by halfjoint_cli/bake.py with one JSON argument after ``--``. Exit codes: 0 done,
2 bad input (unreadable file, no or several armatures, bad range, a bad scene input, a bake
too large), 130 interrupted (Ctrl-C), 1 unexpected failure. Everything that can be checked
is checked before the first frame; the reports are written atomically (core/reports.py),
so a failure or a Ctrl-C leaves the output folder as it was.
"""

import json
import os
import signal
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
INTERRUPTED = 130


def fail(msg, code=2):
    print(f"halfjoint bake: error: {msg}", file=sys.stderr)
    sys.stderr.flush()
    sys.stdout.flush()
    os._exit(code)  # Blender's own exit path would turn every code into 0 or 1


def interrupted():
    print(
        "halfjoint bake: interrupted: no reports written, the scene is unchanged", file=sys.stderr
    )
    sys.stderr.flush()
    sys.stdout.flush()
    os._exit(INTERRUPTED)


_STOP_REQUESTS = []


def _on_sigint(signum, _frame):
    # Python runs this at the next bytecode of the main thread, which can be inside one of
    # Blender's own callbacks (a frame-change handler during frame_set): an exception raised
    # there is printed and dropped by Blender. So the request is noted here and acted on
    # between frames (stop_if_asked).
    _STOP_REQUESTS.append(signum)


def stop_if_asked():
    if _STOP_REQUESTS:
        raise KeyboardInterrupt


def pick_armature(scene, name):
    """``--armature``, else the scene's Fatigue armature, else the only one: never a guess."""
    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    names = sorted(o.name for o in arms)
    if name:
        for o in arms:
            if o.name == name:
                return o
        fail(f"no armature named {name!r} in the scene (armatures: {names})")
    chosen = scene.halfjoint.armature
    if chosen is not None:
        if scene.objects.get(chosen.name) is not chosen:
            fail(f"the scene's Fatigue armature {chosen.name!r} is not in the scene")
        return chosen
    if not arms:
        fail("the scene has no armature object")
    if len(arms) > 1:
        fail(f"the scene has {len(arms)} armatures {names}: choose one with --armature NAME")
    return arms[0]


def main():
    # Blender's own SIGINT handler in --background only sets a break flag (and kills Blender
    # at a second Ctrl-C, "Blender killed", exit 2): ours notes the request, and the bake
    # loop stops at the next progress line, cancels the bake and ends with one line (130).
    signal.signal(signal.SIGINT, _on_sigint)
    job = json.loads(sys.argv[sys.argv.index("--") + 1])
    for p in (
        os.path.join(ROOT, "addon"),
        os.path.join(os.environ.get("HALFJOINT_BUILD", os.path.join(ROOT, "build")), "python"),
    ):
        if p not in sys.path:
            sys.path.insert(0, p)
    import addon_utils
    import bpy

    try:
        bpy.ops.wm.open_mainfile(filepath=job["scene"], load_ui=False)
    except RuntimeError as exc:
        fail(f"cannot open {job['scene']}: {str(exc).strip()}")

    def raise_(exc):
        raise exc

    addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=raise_)
    from halfjoint_fatigue import bake, native, scene_inputs
    from halfjoint_fatigue.core import body_map_messages, frame_range, reports

    scene = bpy.context.scene
    obj = pick_armature(scene, job.get("armature"))
    if native.load() is None:
        fail(native.error, 1)
    s = scene.halfjoint
    if job.get("guards") is not None:
        s.guards = job["guards"]
    if job.get("time_scale") is not None:
        s.time_scale = job["time_scale"]
    a, b = job["frames"] or (scene.frame_start, scene.frame_end)
    try:
        scene_inputs.check_settings(s, scene)
        scene_inputs.require_rotational_dofs(obj)
        frame_range.check_limits(a, b)
        n_hj = 2 * scene_inputs.rotational_dof_count(obj)
        frame_range.check_size(a, b, n_hj)
        loads = [o for o in scene.objects if o.parent is obj and o.parent_type == "BONE"]
        scene_inputs.check_keyed_loads(loads, a, b)
        # The folder again, now (the launcher checked it before Blender started).
        reports.check_out_dir(job["out"], reports.REPORT_NAMES, job.get("force", False))
    except (ValueError, reports.ReportError) as exc:
        fail(str(exc))
    print(f"halfjoint bake: {obj.name}, frames {a}:{b}, time scale {s.time_scale}")
    try:
        bj = bake.BakeJob(scene, obj, a, b)
        stop_if_asked()
        bj.run(report=lambda line: (stop_if_asked(), print(line, flush=True)))
    except ValueError as exc:
        fail(str(exc))
    stop_if_asked()
    for line in body_map_messages.lines(bj.rig):  # what the body map lacks (summary.json too)
        print(f"halfjoint bake: {line}")
    rec = bj.record()
    rec.settings["guards"] = bool(s.guards)
    rec.settings["scene"] = job["scene"]
    rec.settings["timings_s"] = bj.timings
    try:
        paths = reports.write_all(rec, job["out"], force=job.get("force", False))
    except (OSError, reports.ReportError) as exc:
        fail(f"writing the reports into {job['out']} failed: {exc}; nothing was written")
    for p in paths.values():
        print(f"halfjoint bake: wrote {p}")
    if job.get("save"):
        bpy.ops.wm.save_as_mainfile(filepath=job["save"])
        print(f"halfjoint bake: saved {job['save']}")
    sys.stdout.flush()


try:
    main()
except SystemExit:
    raise
except KeyboardInterrupt:
    interrupted()
except BaseException as exc:  # noqa: BLE001 - a clear one-line message, then exit 1
    import traceback

    traceback.print_exc()
    fail(f"{type(exc).__name__}: {exc}", 1)
sys.stdout.flush()
os._exit(0)
