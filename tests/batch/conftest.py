"""Shared by the batch tests: the checkout, the command, the shots of the 4-shot batch.

Run them with the interpreter the module was built for (Debian's /usr/bin/python3, which
also has Debian's python3-distributed) and ``-rs``, so every skip prints its reason.
"""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HALFJOINT = os.path.join(ROOT, "scripts", "halfjoint")
SCENES = os.path.join(ROOT, "sample_scenes")
BVH = "/usr/share/assimp/models/BVH"
sys.path.insert(0, os.path.join(ROOT, "addon"))

# The 4-shot batch: the three sample scenes (short ranges where they load the body) and a
# CMU clip (1 s at 120 Hz, every 2nd frame). Cheap: ~10-20 s of Blender per shot here.
MANIFEST = """input,task,frames,time_scale,step
{scenes}/arm_lift.blend,bake,40:70,,
{scenes}/box_lift.blend,bake,26:40,,
{scenes}/overhead_hold.blend,bake,60:90,2000,
{bvh}/01_01.bvh,analyze,1:120,,2
"""
SHOT_NAMES = ["01_01", "arm_lift", "box_lift", "overhead_hold"]


def write_manifest(folder, text=None):
    path = os.path.join(folder, "shots.csv")
    with open(path, "w") as fh:
        fh.write(text if text is not None else MANIFEST.format(scenes=SCENES, bvh=BVH))
    return path


def halfjoint(*args, timeout=900, **kw):
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    return subprocess.run(
        [sys.executable, HALFJOINT, *args], capture_output=True, text=True, env=env,
        timeout=timeout, **kw,
    )  # fmt: skip


def module_built() -> bool:
    import glob

    build = os.environ.get("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    return bool(glob.glob(os.path.join(build, "python", "halfjoint*.so")))
