"""Motion analysis benchmark: ``halfjoint analyze`` vs today's bake of the same clip.

    /usr/bin/python3 benchmarks/analyze_benchmark.py [--clip 01_03.bvh] [--frames 1:3600]
                                                     [--skip-bake] [--skip-dynamics]
                                                     [--json OUT.json]

Whole processes, as a user runs them (static analysis, ``--dynamics``, the bake): wall time and the CPU time of the process and its
children (Blender included: start, import, analysis, reports). The analysis's own split
(import, pose reading, contacts, the core loop in frames/s) comes from summary.json.

The bake's way (before the analysis command): the clip imported (scripts' fast BVH path, untimed),
both feet marked as supports for the whole clip, saved as a .blend, then
``halfjoint bake SCENE --frames A:B`` — every frame through ``frame_set``.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = os.path.join(ROOT, "scripts", "halfjoint")

MAKE_SCENE = """
import sys
sys.path.insert(0, {addon!r})
import bpy
from halfjoint_fatigue import motion_import
obj, info = motion_import.load_clip({clip!r})
for name in ("LeftFoot", "RightFoot"):
    obj.pose.bones[name]["halfjoint_support"] = True
bpy.ops.wm.save_as_mainfile(filepath={out!r})
"""


def timed(cmd, env=None):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{p.stderr[-2000:]}")
    return wall, cpu, p.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--clip", default="/usr/share/assimp/models/BVH/01_03.bvh")
    ap.add_argument("--frames", default="1:3600")
    ap.add_argument("--skip-bake", action="store_true")
    ap.add_argument("--skip-dynamics", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    a, b = (int(v) for v in args.frames.split(":"))
    n = b - a + 1
    res = {"clip": args.clip, "frames": n, "load_average": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("static", "dynamics"):
            if mode == "dynamics" and args.skip_dynamics:
                continue
            out = os.path.join(tmp, f"analysis_{mode}")
            extra = ["--dynamics"] if mode == "dynamics" else []
            wall, cpu, _ = timed(["/usr/bin/python3", CLI, "analyze", args.clip, "--out", out,
                                  "--frames", args.frames, *extra])  # fmt: skip
            with open(os.path.join(out, "summary.json")) as fh:
                t = json.load(fh)["settings"]["timings_s"]
            loop = t["loop_s"]
            res[f"analyze_{mode}"] = {"wall_s": wall, "cpu_s": cpu, "timings_s": t,
                                      "core_loop_fps": n / loop,
                                      "core_loop_fps_cpu": n / max(t["loop_cpu_s"], 1e-9)}  # fmt: skip
            print(f"analyze {mode} {n} frames: wall {wall:.2f} s, CPU {cpu:.2f} s; "
                  f"import {t['import_s']:.2f} s, poses {t['read_poses_s']:.2f} s, "
                  f"contacts {t['contacts_s']:.2f} s, core {t['native_s']:.3f} s = "
                  f"{n / max(t['native_s'], 1e-9):.0f} frames/s wall")  # fmt: skip
        if not args.skip_bake:
            scene = os.path.join(tmp, "clip.blend")
            script = os.path.join(tmp, "make_scene.py")
            with open(script, "w") as fh:
                fh.write(
                    MAKE_SCENE.format(addon=os.path.join(ROOT, "addon"), clip=args.clip, out=scene)
                )
            subprocess.run(["blender", "--background", "--factory-startup", "--python-exit-code", "1",
                            "--python", script], check=True, capture_output=True)  # fmt: skip
            wall_b, cpu_b, _ = timed(["/usr/bin/python3", CLI, "bake", scene, "--out", os.path.join(tmp, "bake"),
                                      "--frames", args.frames])  # fmt: skip
            res["bake"] = {"wall_s": wall_b, "cpu_s": cpu_b, "fps_wall": n / wall_b}
            print(
                f"bake    {n} frames: wall {wall_b:.2f} s, CPU {cpu_b:.2f} s ({n / wall_b:.0f} frames/s wall)"
            )
    res["load_average_after"] = os.getloadavg()
    print(f"load average before/after: {res['load_average']} / {res['load_average_after']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)


if __name__ == "__main__":
    main()
