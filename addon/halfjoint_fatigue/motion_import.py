"""Motion clips into the scene with Blender's own importers: BVH, FBX, or a .blend.

What the file says is taken from the file: the frame rate and the number of frames (BVH's
``Frame Time`` and ``Frames``; the FBX importer's scene rate), the length unit of a BVH
(BVH has no unit field: ``bvh_unit`` picks the unit in which the skeleton's rest height
is a human's). Each failure raises ``MotionError`` naming the file and the problem.

Blender 3.4's BVH importer opens its file with mode ``'rU'``, which Python 3.11 refuses:
``_open_without_u`` drops the ``U`` for the duration of the call (BLENDER.md).
"""

import builtins
import contextlib
import math
import os
import re
import tempfile
from dataclasses import dataclass, field

import bpy
import numpy as np
from mathutils import Euler, Matrix

from . import compat

EXTENSIONS = (".bvh", ".fbx", ".blend")

# Length units a BVH may be written in (m per unit). CMU's ASF-converted BVH files use the
# ASF "length 0.45" unit: 1/0.45 inch.
BVH_UNITS = (
    ("m", 1.0),
    ("cm", 0.01),
    ("mm", 0.001),
    ("inch", 0.0254),
    ("CMU ASF unit (1/0.45 inch)", 0.0254 / 0.45),
    ("dm", 0.1),
)
STATURE_M = (1.0, 2.3)  # rest heights (m) taken as a human's; the middle is preferred
TYPICAL_STATURE_M = 1.7


class MotionError(ValueError):
    """A clip that cannot be analysed: the message names the file and the problem."""


@dataclass
class ClipInfo:
    path: str
    kind: str  # "bvh", "fbx", "blend"
    armature: str = ""
    fps: float = 0.0  # frames per second of the clip (the scene's after import)
    frame_start: int = 1
    frame_end: int = 1
    time_offset_s: float = 0.0  # clip time of frame_start
    unit: str = ""  # BVH: the length unit chosen, and why
    metres_per_unit: float = 1.0
    notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


# ------------------------------------------------------------------------------- BVH


@dataclass
class BvhJoint:
    name: str
    parent: int
    offset: tuple
    end_offsets: list = field(default_factory=list)  # End Site offsets under this joint
    channels: list = field(default_factory=list)  # e.g. ["Zrotation", "Yrotation", ...]


def read_bvh_header(path: str) -> tuple:
    """(joints, frames, frame_time) from a BVH file's hierarchy and motion header.

    Reads only the text before the motion data; raises MotionError when the file is not a
    BVH hierarchy (that is also how a file that is not motion is told apart early).
    """
    joints: list = []
    stack: list = []
    frames = frame_time = None
    pending_end = False
    try:
        with open(path, errors="replace") as fh:
            first = fh.readline().strip()
            if first.upper() != "HIERARCHY":
                raise MotionError(
                    f"{path}: not a BVH file (first line {first[:40]!r}, expected HIERARCHY)"
                )
            for lineno, line in enumerate(fh, start=2):
                w = line.split()
                if not w:
                    continue
                key = w[0].upper()
                if key in ("ROOT", "JOINT"):
                    name = " ".join(w[1:]) or f"joint{len(joints)}"
                    joints.append(BvhJoint(name, stack[-1] if stack else -1, (0.0, 0.0, 0.0)))
                    stack.append(len(joints) - 1)
                    pending_end = False
                elif key == "END":
                    pending_end = True
                elif key == "OFFSET":
                    try:
                        off = tuple(float(v) for v in w[1:4])
                    except ValueError:
                        raise MotionError(
                            f"{path}:{lineno}: OFFSET is not three numbers: {line.strip()!r}"
                        ) from None
                    if len(off) != 3 or not all(math.isfinite(v) for v in off):
                        raise MotionError(
                            f"{path}:{lineno}: OFFSET must be three finite numbers, got {line.strip()!r}"
                        )
                    if not joints:
                        raise MotionError(f"{path}:{lineno}: OFFSET before any ROOT/JOINT")
                    if pending_end:
                        joints[stack[-1]].end_offsets.append(off)
                    else:
                        joints[stack[-1]].offset = off
                elif key == "CHANNELS":
                    if not joints or pending_end:
                        raise MotionError(f"{path}:{lineno}: CHANNELS outside a joint")
                    joints[stack[-1]].channels = w[2:]
                elif key == "}":
                    if pending_end:
                        pending_end = False
                    elif stack:
                        stack.pop()
                elif key == "MOTION":
                    break
            for line in fh:
                w = line.replace(":", " : ").split()
                if not w:
                    continue
                if w[0].upper() == "FRAMES":
                    frames = int(w[-1])
                elif w[0].upper() == "FRAME" and len(w) > 1 and w[1].upper() == "TIME":
                    frame_time = float(w[-1])
                    break
    except (OSError, UnicodeError) as exc:
        raise MotionError(f"{path}: cannot read: {exc}") from None
    except ValueError as exc:
        if isinstance(exc, MotionError):
            raise
        raise MotionError(f"{path}: bad MOTION header: {exc}") from None
    if not joints:
        raise MotionError(f"{path}: no ROOT joint: not a BVH skeleton")
    if frames is None or frame_time is None:
        raise MotionError(f"{path}: no 'Frames:' / 'Frame Time:' lines: the file holds no motion")
    if frames < 2:
        raise MotionError(f"{path}: {frames} frame(s): not a motion")
    if not (frame_time > 0.0 and math.isfinite(frame_time)):
        raise MotionError(
            f"{path}: Frame Time must be a positive number of seconds, got {frame_time}"
        )
    return joints, frames, frame_time


def bvh_rest_points(joints: list) -> list:
    """Rest positions (file units) of every joint and end site."""
    pos = []
    for j in joints:
        p = pos[j.parent] if j.parent >= 0 else (0.0, 0.0, 0.0)
        pos.append(tuple(a + b for a, b in zip(p, j.offset, strict=True)))
    ends = [
        tuple(a + b for a, b in zip(pos[i], e, strict=True))
        for i, j in enumerate(joints)
        for e in j.end_offsets
    ]
    return pos + ends


def zero_length_joints(joints: list, tol: float = 1e-9) -> list:
    """Joints whose bone would have no length: every child and end site at the joint."""
    children = {i: [] for i in range(len(joints))}
    for j in joints:
        if j.parent >= 0:
            children[j.parent].append(j.offset)
    out = []
    for i, j in enumerate(joints):
        offs = children[i] + j.end_offsets
        if offs and all(math.sqrt(sum(v * v for v in o)) <= tol for o in offs):
            out.append(j.name)
    return out


def bvh_unit(joints: list) -> tuple:
    """(name, m per unit, rest height in file units): the unit making the skeleton's rest
    height (extent along BVH's up axis, Y) closest to a typical human's within STATURE_M."""
    pts = bvh_rest_points(joints)
    ys = [p[1] for p in pts]
    height = max(ys) - min(ys)
    if not height > 0.0:
        raise MotionError("the BVH skeleton has no height along Y (its up axis)")
    best = None
    for name, m in BVH_UNITS:
        h = height * m
        if STATURE_M[0] <= h <= STATURE_M[1]:
            score = abs(math.log(h / TYPICAL_STATURE_M))
            if best is None or score < best[0]:
                best = (score, name, m)
    if best is None:
        raise MotionError(
            f"the BVH skeleton is {height:g} units tall: no length unit ({', '.join(n for n, _ in BVH_UNITS)}) "
            f"makes that {STATURE_M[0]}-{STATURE_M[1]} m; give the scale with --bvh-scale M_PER_UNIT"
        )
    return best[1], best[2], height


@contextlib.contextmanager
def _open_without_u():
    """builtins.open with 'U' dropped from the mode (Blender 3.4's BVH importer uses 'rU')."""
    real = builtins.open

    def patched(file, mode="r", *args, **kwargs):
        if isinstance(mode, str) and "U" in mode:
            mode = mode.replace("U", "") or "r"
        return real(file, mode, *args, **kwargs)

    builtins.open = patched
    try:
        yield
    finally:
        builtins.open = real


def _new_armatures(before: set) -> list:
    return [o for o in bpy.data.objects if o.type == "ARMATURE" and o.name not in before]


def read_bvh_motion(path: str, joints: list, frames: int) -> np.ndarray:
    """(frames, channels) numbers of the MOTION section (NaN stays NaN: checked later)."""
    n_ch = sum(len(j.channels) for j in joints)
    with open(path, errors="replace") as fh:
        text = fh.read()
    at = re.search(r"^\s*Frame\s+Time\s*:.*$", text, flags=re.IGNORECASE | re.MULTILINE)
    if at is None:
        raise MotionError(f"{path}: no 'Frame Time:' line")
    try:
        values = np.array(text[at.end() :].split(), dtype=float)
    except ValueError as exc:
        raise MotionError(
            f"{path}: the MOTION data holds something that is not a number ({exc})"
        ) from None
    if values.size != frames * n_ch:
        raise MotionError(
            f"{path}: MOTION has {values.size} numbers; {frames} frames x {n_ch} channels "
            f"= {frames * n_ch} expected"
        )
    data = values.reshape(frames, n_ch)
    bad = ~np.isfinite(data)
    if bad.any():
        # Checked here: mathutils turns a NaN rotation into 0 without a word.
        row, col = (int(v) for v in np.argwhere(bad)[0])
        names = [(j.name, c) for j in joints for c in j.channels]
        joint, channel = names[col]
        raise MotionError(
            f"{path}: joint {joint!r} channel {channel} is not a number at frame {row + 1} "
            f"(the file's frame {row}: {data[row, col]}); {int(bad.sum())} such value(s)"
        )
    return data


def _axis_matrix(axis: str, degrees: np.ndarray) -> np.ndarray:
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    r = np.zeros((len(a), 3, 3))
    i = "XYZ".index(axis.upper())
    j, k = (i + 1) % 3, (i + 2) % 3
    r[:, i, i] = 1.0
    r[:, j, j] = r[:, k, k] = c
    r[:, j, k], r[:, k, j] = -s, s
    return r


def _set_keys(fc, x: np.ndarray, y: np.ndarray) -> None:
    kp = fc.keyframe_points
    if len(kp) < len(x):
        kp.add(len(x) - len(kp))
    co = np.empty(2 * len(x))
    co[0::2], co[1::2] = x, y
    kp.foreach_set("co", co)
    kp.foreach_set("interpolation", np.full(len(x), 1, dtype=np.int32))  # LINEAR
    fc.update()


def _key_motion(obj, joints: list, data: np.ndarray, metres_per_unit: float) -> None:
    """The importer's keys (import_bvh.py: rest-frame rotations, Euler continuity from 0)
    from the whole motion at once: rotations as matrices in numpy, the Euler conversion by
    mathutils so that values and branch choices are Blender's own."""
    from bpy_extras.io_utils import axis_conversion

    g = np.array(axis_conversion(from_forward="-Z", from_up="Y").to_3x3())  # BVH -> Blender
    curves = {
        (fc.data_path, fc.array_index): fc for fc in compat.fcurves_read(obj.animation_data.action)
    }
    n = len(data)
    x = np.arange(1, n + 1, dtype=float)
    col = 0
    for j in joints:
        idx = {c.lower(): col + k for k, c in enumerate(j.channels)}
        col += len(j.channels)
        bone = obj.data.bones[j.name]
        pb = obj.pose.bones[j.name]
        ml = np.array(bone.matrix_local)
        r0, head = ml[:3, :3], ml[:3, 3]
        esc = bpy.utils.escape_identifier(j.name)
        if all(f"{a}position" in idx for a in "xyz"):
            p = metres_per_unit * data[:, [idx["xposition"], idx["yposition"], idx["zposition"]]]
            loc = (p @ g.T - head) @ r0  # r0^T (G p - head) per frame
            for k in range(3):
                fc = curves.get((f'pose.bones["{esc}"].location', k))
                if fc is not None:
                    _set_keys(fc, x, loc[:, k])
        rot = [c for c in j.channels if c.lower().endswith("rotation")]
        if not rot:
            continue
        r = np.tile(np.eye(3), (n, 1, 1))
        for c in rot:
            r = r @ _axis_matrix(c[0], data[:, idx[c.lower()]])
        m = (r0.T @ g) @ r @ (g.T @ r0)  # the rotation in the bone's rest frame
        mode = pb.rotation_mode
        if mode == "QUATERNION":
            vals = np.array([tuple(Matrix(mk.tolist()).to_quaternion()) for mk in m])
            path = f'pose.bones["{esc}"].rotation_quaternion'
        else:
            vals = np.empty((n, 3))
            prev = Euler((0.0, 0.0, 0.0))
            for i, mk in enumerate(m):
                prev = Matrix(mk.tolist()).to_euler(mode, prev)
                vals[i] = tuple(prev)
            path = f'pose.bones["{esc}"].rotation_euler'
        for k in range(vals.shape[1]):
            fc = curves.get((path, k))
            if fc is not None:
                _set_keys(fc, x, vals[:, k])


def import_bvh(path: str, metres_per_unit: float | None = None, fast: bool = True) -> ClipInfo:
    """BVH through Blender's importer. ``fast``: the importer builds the armature from a
    one-frame copy of the file and the motion is keyed at once (``_key_motion``, the same
    numbers as the importer's per-key loop, which costs seconds on a long clip)."""
    joints, frames, frame_time = read_bvh_header(path)
    zero = zero_length_joints(joints)
    pts = bvh_rest_points(joints)
    if len(joints) > 1 and all(max(abs(c) for c in p) <= 1e-9 for p in pts):
        raise MotionError(
            f"{path}: zero-length bones: all {len(joints)} joints and end sites at one point"
        )
    info = ClipInfo(path=path, kind="bvh")
    if zero:
        # Common in converted mocap (CMU's Hips, Spine1, hands): Blender's importer gives
        # such a bone 0.1 unit along +Y; its segment's mass sits on that short bone.
        info.notes.append(
            f"zero-length joints in the file, lengthened by Blender's importer: {zero}"
        )
    if metres_per_unit is None:
        unit, m, height = bvh_unit(joints)
        info.unit = f"{unit}: rest height {height:g} units = {height * m:.2f} m"
    else:
        m = float(metres_per_unit)
        info.unit = f"given: {m:g} m per unit"
    info.metres_per_unit = m
    data = read_bvh_motion(path, joints, frames)  # also checks every number
    before = {o.name for o in bpy.data.objects}
    with tempfile.TemporaryDirectory(prefix="halfjoint-bvh-") as tmp:
        source = path
        if fast:
            source = os.path.join(tmp, os.path.basename(path))
            with open(path, errors="replace") as fh, open(source, "w") as out:
                for line in fh:
                    out.write(line)
                    if line.strip().upper() == "MOTION":
                        break
                row = " ".join(f"{v:.9g}" for v in data[0])
                out.write(f"Frames: 1\nFrame Time: {frame_time!r}\n{row}\n")
        try:
            with _open_without_u():
                bpy.ops.import_anim.bvh(
                    filepath=source,
                    global_scale=m,
                    frame_start=1,
                    use_fps_scale=False,
                    update_scene_fps=True,
                    update_scene_duration=True,
                    rotate_mode="NATIVE",
                )
        except (RuntimeError, ValueError, IndexError, KeyError) as exc:
            raise MotionError(
                f"{path}: Blender's BVH importer failed: {str(exc).strip()}"
            ) from None
    arms = _new_armatures(before)
    if not arms:
        raise MotionError(f"{path}: the BVH importer made no armature")
    obj = arms[0]
    scene = bpy.context.scene
    if obj.name not in scene.objects:  # a context without a collection (a UI timer)
        scene.collection.objects.link(obj)
    if fast:
        missing = [j.name for j in joints if j.name not in obj.data.bones]
        if missing:
            raise MotionError(
                f"{path}: the importer renamed joints {missing[:5]}; cannot key the motion"
            )
        _key_motion(obj, joints, data, m)
    scene = bpy.context.scene
    info.armature = obj.name
    info.fps = scene.render.fps / scene.render.fps_base
    # The importer keys the file's frames 0..n-1 on Blender frames 1..n (its own rest
    # frame 0 is skipped): Blender frame f is at the clip's time (f - 1) x Frame Time.
    info.frame_start, info.frame_end = 1, frames
    info.time_offset_s = 0.0
    info.notes.append(
        f"BVH: {frames} frames, Frame Time {frame_time:g} s ({1.0 / frame_time:g} Hz)"
    )
    return info


# ------------------------------------------------------------------------------- FBX


def import_fbx(path: str) -> ClipInfo:
    before = {o.name for o in bpy.data.objects}
    try:
        bpy.ops.import_scene.fbx(filepath=path, use_anim=True)
    except (RuntimeError, ValueError, IndexError, KeyError, TypeError) as exc:
        raise MotionError(f"{path}: Blender's FBX importer failed: {str(exc).strip()}") from None
    arms = _new_armatures(before)
    if not arms:
        raise MotionError(f"{path}: the FBX file holds no armature (skeleton)")
    obj = _with_action(arms, path)
    info = ClipInfo(path=path, kind="fbx", armature=obj.name)
    _frames_from_action(info, obj)
    return info


# ------------------------------------------------------------------------------- .blend


def open_blend(path: str, armature: str | None = None) -> ClipInfo:
    try:
        bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    except RuntimeError as exc:
        raise MotionError(f"{path}: cannot open: {str(exc).strip()}") from None
    scene = bpy.context.scene
    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    if armature:
        arms = [o for o in arms if o.name == armature]
        if not arms:
            raise MotionError(f"{path}: no armature named {armature!r} in the scene")
    if not arms:
        raise MotionError(f"{path}: the scene has no armature")
    obj = _with_action(arms, path)
    info = ClipInfo(path=path, kind="blend", armature=obj.name)
    _frames_from_action(info, obj)
    return info


# ---------------------------------------------------------------------------- shared


def action_of(obj):
    adt = obj.animation_data
    return adt.action if adt is not None else None


def _with_action(arms: list, path: str):
    animated = [o for o in arms if action_of(o) is not None and compat.fcurves_read(action_of(o))]
    if not animated:
        names = ", ".join(repr(o.name) for o in arms)
        raise MotionError(f"{path}: armature {names} has no action: nothing moves")
    return max(animated, key=lambda o: len(o.data.bones))


def _frames_from_action(info: ClipInfo, obj) -> None:
    scene = bpy.context.scene
    info.fps = scene.render.fps / scene.render.fps_base
    # The clip is the action's keys: the FBX importer puts the first at frame 2 (and the
    # last a hair off an integer, the rate being 120.0005 Hz): the nearest frames.
    a, b = action_of(obj).frame_range
    info.frame_start, info.frame_end = int(math.floor(a + 0.5)), int(math.floor(b + 0.5))
    info.time_offset_s = 0.0


def load_clip(
    path: str, armature: str | None = None, bvh_scale: float | None = None, fast_bvh: bool = True
) -> tuple:
    """(armature object, ClipInfo) of a clip file, in a fresh scene (or the .blend's)."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in EXTENSIONS:
        raise MotionError(f"{path}: unknown clip type {ext!r} (expected {', '.join(EXTENSIONS)})")
    if not os.path.isfile(path):
        raise MotionError(f"{path}: no such file")
    if ext == ".blend":
        info = open_blend(path, armature)
    else:
        bpy.ops.wm.read_homefile(use_empty=True)
        info = import_bvh(path, bvh_scale, fast_bvh) if ext == ".bvh" else import_fbx(path)
    obj = bpy.data.objects[info.armature]
    scene = bpy.context.scene
    if not info.fps > 0.0:
        raise MotionError(f"{path}: frame rate {info.fps} is not positive")
    scene.frame_start, scene.frame_end = info.frame_start, info.frame_end
    return obj, info
