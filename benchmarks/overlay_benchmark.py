"""Overlay cost per redraw for a 50-bone rig with 200 half-joints (goal: <= 1 ms of Python).

    xvfb-run -a -s "-screen 0 1280x720x24" blender --factory-startup \
        --python benchmarks/overlay_benchmark.py [-- --json out.json]

Needs a window (the draw callback only runs there). Builds a 50-bone tree, each bone with
two Euler dofs, publishes a synthetic evaluation result (the add-on's FrameResult) and
times, in Python: the per-frame batch rebuild (native arcs + GPU batch), its array part
alone, and the POST_VIEW draw callback over real redraws (wm.redraw_timer).

``-- --scene sample_scenes/box_lift.blend --frame 60`` times the same on a real scene
instead: the 55-bone box_lift humanoid evaluated live up to that frame, with the reading
defaults (arcs above the threshold, rings for the selected bones, labels and the legend:
the draw time is both callbacks, POST_VIEW and POST_PIXEL).
"""

import json
import math
import os
import sys
import threading
import time
import traceback

import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
N_BONES = 50
REPEATS = 300
REDRAWS = 200


def _exit(code):
    sys.stdout.flush()
    os._exit(code)


def setup():
    build = os.environ.get("HALFJOINT_BUILD", "build")
    build = build if os.path.isabs(build) else os.path.join(ROOT, build)
    for p in (os.path.join(ROOT, "addon"), os.path.join(build, "python")):
        if p not in sys.path:
            sys.path.insert(0, p)
    bpy.context.preferences.view.show_splash = False
    import addon_utils

    def _raise(exc):
        raise exc

    addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=_raise)


def build_rig():
    """A fan of 5 chains of 10 bones, XZ dofs on every bone: 100 dofs, 200 half-joints."""
    bpy.ops.object.armature_add(enter_editmode=True)
    obj = bpy.context.object
    arm = obj.data
    for b in list(arm.edit_bones):
        arm.edit_bones.remove(b)
    names = []
    for c in range(5):
        parent = None
        x = 0.3 * (c - 2)
        for i in range(N_BONES // 5):
            b = arm.edit_bones.new(f"c{c}.b{i}")
            b.head = (x, 0.0, 0.2 * i)
            b.tail = (x + 0.03 * math.sin(i), 0.0, 0.2 * (i + 1))
            if parent is not None:
                b.parent = parent
                b.use_connect = True
            parent = b
            names.append(b.name)
    bpy.ops.object.mode_set(mode="POSE")
    for pb in obj.pose.bones:
        pb.rotation_mode = "XYZ"
        pb.rotation_euler = (0.1, 0.0, 0.05)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj, names


def publish(obj, names):
    import numpy as np
    from halfjoint_fatigue import evaluation, session

    dof_names = [n for n in names for _ in "XZ"]
    n = len(dof_names)
    world = obj.matrix_world
    origins = np.array([tuple(world @ obj.pose.bones[b].head) for b in dof_names])
    axes = np.array([(1.0, 0.0, 0.0) if i % 2 == 0 else (0.0, 0.0, 1.0) for i in range(n)])
    rng = np.random.default_rng(7)
    fatigue = rng.uniform(0.0, 1.0, 2 * n)
    outputs = {
        "fatigue": fatigue,
        "torque": rng.uniform(0, 40, 2 * n),
        "strength": np.full(2 * n, 60.0),
        "normalized_torque": rng.uniform(0, 1.2, 2 * n),
        "mht": rng.uniform(10, 900, 2 * n),
        "overloaded": rng.uniform(0, 1, 2 * n) > 0.9,
        "exhausted": fatigue > 0.95,
    }
    res = evaluation.FrameResult(
        armature=obj.name,
        frame=bpy.context.scene.frame_current,
        time_s=0.0,
        outputs=outputs,
        bone_names=list(names),
        dof_bone=np.repeat(np.arange(len(names)), 2),
        dof_bone_names=dof_names,
        dof_axis_labels=["X", "Z"] * len(names),
        dof_axes_world=axes,
        dof_origins_world=origins,
    )
    session.get().publish(res)
    return res


def stats(samples):
    s = sorted(samples)
    return {
        "mean_ms": 1e3 * sum(s) / len(s),
        "median_ms": 1e3 * s[len(s) // 2],
        "p95_ms": 1e3 * s[int(0.95 * (len(s) - 1))],
    }


def _argv():
    return sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []


def open_scene(path, frame):
    """A real scene evaluated live up to ``frame``; the armature and its bone names."""
    from halfjoint_fatigue import evaluation

    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    obj = next(o for o in scene.objects if o.type == "ARMATURE")
    scene.halfjoint.live = True
    scene.frame_set(frame)
    assert evaluation.last_result(obj) is not None, "no live result"
    return obj, [b.name for b in obj.data.bones]


def run():
    from halfjoint_fatigue import overlay

    argv = _argv()
    if "--scene" in argv:
        frame = int(argv[argv.index("--frame") + 1]) if "--frame" in argv else 60
        obj, names = open_scene(os.path.abspath(argv[argv.index("--scene") + 1]), frame)
    else:
        obj, names = build_rig()
        publish(obj, names)
    scene = bpy.context.scene
    overlay.request_rebuild(scene)
    n_vertices = len(overlay._state.positions)

    arrays = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        overlay.build_arrays(scene)
        arrays.append(time.perf_counter() - t0)
    rebuild = []
    for _ in range(REPEATS):
        overlay.rebuild(scene)
        rebuild.append(overlay._state.rebuild_seconds)
    frame_change = []
    for i in range(0 if "--scene" in argv else REPEATS // 3):  # live: a frame re-evaluates
        t0 = time.perf_counter()
        scene.frame_set(1 + i % 10)  # the overlay's handler rebuilds (the result is stale)
        frame_change.append(time.perf_counter() - t0)

    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width)
    region = next(r for r in area.regions if r.type == "WINDOW")
    overlay.rebuild(scene)
    overlay._state.draw_calls, overlay._state.draw_total = 0, 0.0
    draws = []
    with bpy.context.temp_override(window=window, area=area, region=region):
        for _ in range(REDRAWS):
            before = overlay._state.draw_calls
            bpy.ops.wm.redraw_timer(type="DRAW", iterations=1)
            if overlay._state.draw_calls > before:
                draws.append(overlay._state.draw_seconds)
    # The same redraws with batch.draw timed apart: what the GL driver takes (llvmpipe
    # rasterizes on the CPU inside that call) versus the callback's own Python.
    inner = []

    class TimedBatch:
        def __init__(self, batch):
            self.batch = batch

        def draw(self, shader):
            t0 = time.perf_counter()
            self.batch.draw(shader)
            inner.append(time.perf_counter() - t0)

    overlay._state.batch = TimedBatch(overlay._state.batch)
    outer = []
    with bpy.context.temp_override(window=window, area=area, region=region):
        for _ in range(REDRAWS // 2):
            before = overlay._state.draw_calls
            bpy.ops.wm.redraw_timer(type="DRAW", iterations=1)
            if overlay._state.draw_calls > before:
                outer.append(overlay._state.draw_seconds)
    own = [o - i for o, i in zip(outer, inner, strict=False)]
    overlay.rebuild(scene)
    out = {
        "blender": bpy.app.version_string,
        "bones": len(names),
        "half_joints": len(overlay.result_for(obj).fatigue),
        "labels": len(overlay._state.labels),
        "vertices": n_vertices,
        "build_arrays": stats(arrays),
        "rebuild": stats(rebuild),
        "frame_set_with_rebuild": stats(frame_change) if frame_change else None,
        "draw_callback": stats(draws) if draws else None,
        "draw_calls": len(draws),
        "draw_callback_without_batch_draw": stats(own) if own else None,
        "batch_draw_call": stats(inner) if inner else None,
    }
    print("overlay_benchmark:", json.dumps(out, indent=2))
    if "--json" in argv:
        with open(argv[argv.index("--json") + 1], "w") as fh:
            json.dump(out, fh, indent=2)
    return out


def main():
    if bpy.app.background:
        print("overlay_benchmark: needs a window (xvfb-run, no --background)")
        _exit(2)
    threading.Timer(600, _exit, (3,)).start()
    setup()

    def tick():
        try:
            run()
            _exit(0)
        except Exception:
            traceback.print_exc()
            _exit(1)

    bpy.app.timers.register(tick, first_interval=1.0)


main()
