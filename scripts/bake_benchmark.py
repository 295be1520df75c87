"""Bake benchmark: halfjoint's bake vs Blender's IK constraints + Bake Action, same run.

    blender --background --factory-startup --python scripts/bake_benchmark.py -- \
        [--frames 2000] [--json OUT.json] [--no-blender] [--live]

A 50-bone humanoid with 4 goals (IK on both hands and feet, targets moving in circles).
Blender's way: the IK constraints evaluated per frame and ``bpy.ops.nla.bake`` with visual
keying. halfjoint: the same constraints read as prioritized tasks, solved by the native
Simulation with fatigue, keys written to a new action. Prints fps and the native/Python
time split. ``--live`` also measures live evaluation on the same rig: the simulation
state's save and restore through the add-on's evaluator (bytes, as its checkpoints keep
them), and a scrub jump of 100 frames ahead. ``--no-blender`` skips Blender's own bake; ``--profile`` prints
a cProfile of the jump, ``--profile-bake`` one of the whole halfjoint bake (then its time is
the profiled one).
"""

import argparse
import json
import math
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "addon"))
from halfjoint_fatigue.core import paths  # noqa: E402 (bpy-free: the build folder rule)

sys.path.insert(0, paths.module_dir())

import addon_utils  # noqa: E402
import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402


def humanoid():
    arm = bpy.data.armatures.new("Humanoid")
    obj = bpy.data.objects.new("Humanoid", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    bones = [("spine", None, (0, 0, 0.95), (0, 0, 1.05))]
    z = [1.05, 1.2, 1.35, 1.45, 1.58, 1.8]
    names = ["spine.001", "spine.002", "spine.003", "neck", "head"]
    prev = "spine"
    for i, n in enumerate(names):
        bones.append((n, prev, (0, 0, z[i]), (0, 0, z[i + 1])))
        prev = n
    for side, sx in (("L", 1), ("R", -1)):
        x = 0.18 * sx
        bones += [
            (f"shoulder.{side}", "spine.003", (0.02 * sx, 0, 1.42), (x, 0, 1.42)),
            (f"upper_arm.{side}", f"shoulder.{side}", (x, 0, 1.42), (x + 0.28 * sx, 0, 1.42)),
            (
                f"forearm.{side}",
                f"upper_arm.{side}",
                (x + 0.28 * sx, 0, 1.42),
                (x + 0.55 * sx, 0, 1.42),
            ),
            (f"hand.{side}", f"forearm.{side}", (x + 0.55 * sx, 0, 1.42), (x + 0.64 * sx, 0, 1.42)),
        ]
        for k, f in enumerate(("thumb", "f_index", "f_middle", "f_ring", "f_pinky")):
            y = -0.04 + 0.02 * k
            h0 = (x + 0.64 * sx, y, 1.42)
            h1 = (x + 0.68 * sx, y, 1.42)
            h2 = (x + 0.71 * sx, y, 1.42)
            bones.append((f"{f}.01.{side}", f"hand.{side}", h0, h1))
            bones.append((f"{f}.02.{side}", f"{f}.01.{side}", h1, h2))
        bones += [
            (f"thigh.{side}", "spine", (0.1 * sx, 0, 0.95), (0.1 * sx, 0.01, 0.52)),
            (f"shin.{side}", f"thigh.{side}", (0.1 * sx, 0.01, 0.52), (0.1 * sx, 0, 0.1)),
            (f"foot.{side}", f"shin.{side}", (0.1 * sx, 0, 0.1), (0.1 * sx, -0.15, 0.02)),
            (f"toe.{side}", f"foot.{side}", (0.1 * sx, -0.15, 0.02), (0.1 * sx, -0.22, 0.02)),
            (f"heel.{side}", f"foot.{side}", (0.08 * sx, 0.03, 0.0), (0.12 * sx, 0.03, 0.0)),
            (f"pelvis.{side}", "spine", (0, 0, 0.95), (0.12 * sx, 0, 1.05)),
            (f"breast.{side}", "spine.003", (0.1 * sx, -0.1, 1.35), (0.1 * sx, -0.18, 1.35)),
        ]
    bones.append(("eye.L", "head", (0.03, -0.08, 1.7), (0.03, -0.1, 1.7)))
    bones.append(("eye.R", "head", (-0.03, -0.08, 1.7), (-0.03, -0.1, 1.7)))
    bones = bones[:50]
    bpy.ops.object.mode_set(mode="EDIT")
    eb = arm.edit_bones
    for name, parent, head, tail in bones:
        b = eb.new(name)
        b.head, b.tail = Vector(head), Vector(tail)
        if parent:
            b.parent = eb[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = "XYZ"
    return obj, len(bones)


def goals(obj, frames):
    scene = bpy.context.scene
    for k, (bone, chain) in enumerate((("hand.L", 3), ("hand.R", 3), ("foot.L", 2), ("foot.R", 2))):
        t = bpy.data.objects.new(f"goal.{bone}", None)
        scene.collection.objects.link(t)
        tail = obj.data.bones[bone].tail_local
        for f in range(1, frames + 1, 24):
            a = 2 * math.pi * f / 96 + k
            r = 0.12 if bone.startswith("hand") else 0.05
            t.location = tail + Vector((0, r * math.cos(a) - r, r * math.sin(a)))
            t.keyframe_insert("location", frame=f)
        c = obj.pose.bones[bone].constraints.new("IK")
        c.target, c.chain_count = t, chain


def median_ms(fn, runs=21):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * sorted(times)[len(times) // 2]


def measure_live(scene, obj, result, profile=False):
    """Save/restore of the state and a 100-frame scrub jump in live evaluation."""
    from halfjoint_fatigue import evaluation

    scene.frame_current = scene.frame_start
    ev = evaluation.RigEvaluator(obj, scene, scene.halfjoint, scene.frame_start)
    # A few seconds of history first, as after some playback.
    first = scene.frame_start + 47
    ev.compute(first, obj, scene)
    state = ev.sim.save_state()
    save_ms = median_ms(ev.sim.save_state)
    restore_ms = median_ms(lambda: ev.sim.restore_state(state))
    # The jump: 100 frames ahead of the last computed one, as the user drags the playhead.
    profiler = None
    if profile:
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    t0 = time.perf_counter()
    ev.compute(first + 100, obj, scene)
    jump_s = time.perf_counter() - t0
    if profiler is not None:
        import pstats

        profiler.disable()
        pstats.Stats(profiler).sort_stats("tottime").print_stats(15)
    # Back to a frame before the jump's end: the last checkpoint is restored, the frames
    # after it are computed again.
    ev.drop_from(first + 90)
    t0 = time.perf_counter()
    ev.compute(first + 100, obj, scene)
    back_s = time.perf_counter() - t0
    result.update(
        n_half_joints=int(len(ev.sim.fatigue)),
        state_bytes=len(state),
        save_state_ms=save_ms,
        restore_state_ms=restore_ms,
        scrub_jump_100_s=jump_s,
        recompute_after_edit_s=back_s,
        checkpoint_every=evaluation.CHECKPOINT,
    )
    print(
        f"live: state {len(state) / 1e6:.2f} MB, save {save_ms:.2f} ms, restore "
        f"{restore_ms:.2f} ms (medians of 21); jump 100 frames ahead {jump_s:.3f} s; "
        f"recompute the last 11 frames after an edit {back_s:.3f} s"
    )


def main():
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--json")
    ap.add_argument("--no-blender", action="store_true", help="skip Blender's own bake")
    ap.add_argument("--live", action="store_true", help="measure live evaluation too")
    ap.add_argument("--profile", action="store_true", help="cProfile the live scrub jump")
    ap.add_argument("--profile-bake", action="store_true", help="cProfile the halfjoint bake")
    args = ap.parse_args(argv)
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, args.frames
    obj, n_bones = humanoid()
    goals(obj, args.frames)
    result = {
        "bones": n_bones,
        "goals": 4,
        "frames": args.frames,
        "blender": bpy.app.version_string,
    }

    # Blender's way: IK constraints + Bake Action with visual keying.
    t_blender = None
    baked_by_blender = None
    if not args.no_blender:
        bpy.context.view_layer.objects.active = obj
        bpy.ops.object.mode_set(mode="POSE")
        bpy.ops.pose.select_all(action="SELECT")
        t0 = time.perf_counter()
        bpy.ops.nla.bake(
            frame_start=1,
            frame_end=args.frames,
            only_selected=False,
            visual_keying=True,
            clear_constraints=False,
            use_current_action=False,
            bake_types={"POSE"},
        )
        t_blender = time.perf_counter() - t0
        bpy.ops.object.mode_set(mode="OBJECT")
        baked_by_blender = obj.animation_data.action
        obj.animation_data.action = None
        result["blender_bake_s"] = t_blender
        result["blender_fps"] = args.frames / t_blender
        print(f"Blender IK + Bake Action: {t_blender:.2f} s, {args.frames / t_blender:.0f} fps")

    addon_utils.enable(
        "halfjoint_fatigue", default_set=True, handle_error=lambda e: (_ for _ in ()).throw(e)
    )
    from halfjoint_fatigue import bake, native

    if native.load() is None:
        print(f"halfjoint bake skipped: {native.error}")
        result["halfjoint"] = None
    else:
        scene.halfjoint.armature = obj
        job = bake.BakeJob(scene, obj, 1, args.frames)
        profiler = None
        if args.profile_bake:
            import cProfile

            profiler = cProfile.Profile()
            profiler.enable()
        t0 = time.perf_counter()
        job.run(report=None)
        t_hj = time.perf_counter() - t0
        if profiler is not None:
            import pstats

            profiler.disable()
            pstats.Stats(profiler).sort_stats("tottime").print_stats(25)
        native_s = job.timings["native_s"]
        result.update(
            halfjoint_bake_s=t_hj,
            halfjoint_fps=args.frames / t_hj,
            native_s=native_s,
            python_s=t_hj - native_s,
            write_s=job.timings["write_s"],
            n_dofs=job.rig.n_dofs,
            speedup=t_blender / t_hj if t_blender else None,
            final_task_errors=[float(e) for e in job.outputs[-1].get("task_errors", [])],
        )
        print(
            f"halfjoint bake: {t_hj:.2f} s, {args.frames / t_hj:.0f} fps, native {native_s:.2f} s, "
            f"Python {t_hj - native_s:.2f} s (keys {job.timings['write_s']:.2f} s)"
            + (f"; {t_blender / t_hj:.1f}x Blender's" if t_blender else "")
        )
        if args.live:
            measure_live(scene, obj, result, profile=args.profile)
    del baked_by_blender
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    print(json.dumps(result))


main()
