"""Inside ``blender --background``: review renders of a baked scene (halfjoint render).

Run by halfjoint_cli/render.py with one JSON argument after ``--``. Exit codes: 0 done,
2 bad input (unreadable scene, no armature, no bake with --no-bake), 1 unexpected failure,
130 interrupted (Ctrl-C: one line, and nothing of this run is left in the output folder).

``main`` reads as its steps: open the scene, find (or make) the bake, add the review
geometry (fatigue arcs, render_arcs.py; HUD, render_hud.py), set up the render, then either
render the shot (frames, MP4) or a contact sheet (contact_sheet.py), and save if asked.
Frames are rendered one by one from this (main) thread: the caption (render stamp note) is
set before each frame, so no frame-change handler has to touch data during a render. The
MP4 is then encoded by Blender's own FFmpeg from the PNGs through a sequencer scene. Frames
go to a scratch folder first and are moved into ``frames/`` once all are done.
"""

import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PIVOT = "HJ_TurntablePivot"
INTERRUPTED = 130
SHEET_FRAMES = 6
_STOP_REQUESTS = []
_SCRATCH = []  # this run's scratch folders: removed on every way out


def _on_sigint(signum, _frame):
    # As blender_bake: Python runs this at the next bytecode of the main thread, which can
    # be inside one of Blender's callbacks, where an exception is printed and dropped; so
    # the request is noted here and acted on between steps and frames (stop_if_asked).
    _STOP_REQUESTS.append(signum)


def stop_if_asked():
    if _STOP_REQUESTS:
        raise KeyboardInterrupt


def interrupted():
    for d in _SCRATCH:
        shutil.rmtree(d, ignore_errors=True)
    print("halfjoint render: interrupted: nothing written", file=sys.stderr)
    sys.stderr.flush()
    sys.stdout.flush()
    os._exit(INTERRUPTED)


def fail(msg, code=2):
    for d in _SCRATCH:
        shutil.rmtree(d, ignore_errors=True)
    print(f"halfjoint render: error: {msg}", file=sys.stderr)
    sys.stderr.flush()
    sys.stdout.flush()
    os._exit(code)  # Blender's own exit path would turn every code into 0 or 1


def log(msg):
    print(f"halfjoint render: {msg}", flush=True)


def _paths():
    build = os.environ.get("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    for p in (os.path.join(ROOT, "addon"), os.path.join(build, "python")):
        if p not in sys.path:
            sys.path.insert(0, p)


def _enable_addon():
    """The add-on (for bake and arcs); None when it cannot be enabled (arcs still work)."""
    import addon_utils

    def raise_(exc):
        raise exc

    try:
        addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=raise_)
        return True
    except Exception as exc:  # noqa: BLE001 - reported, the render can go on without it
        log(f"warning: add-on not enabled ({type(exc).__name__}: {exc})")
        return False


def pick_armature(scene):
    """The scene's Fatigue armature, else the only one: with several, an error listing them."""
    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    props = getattr(scene, "halfjoint", None)
    if props is not None and getattr(props, "armature", None) is not None:
        return props.armature
    if not arms:
        fail("the scene has no armature object")
    if len(arms) > 1:
        names = sorted(o.name for o in arms)
        fail(
            f"the scene has no bake and {len(arms)} armatures {names}: bake the one you mean "
            "first (scripts/halfjoint bake SCENE --armature NAME --out DIR --save BAKED.blend)"
        )
    return arms[0]


def bake_first(scene, job):
    """Bakes the scene's armature over its frame range; reports go to OUT/bake/."""
    from halfjoint_fatigue import bake, native
    from halfjoint_fatigue.core import reports

    if native.load() is None:
        fail(f"the scene has no bake and the compiled module is missing ({native.error})", 1)
    obj = pick_armature(scene)
    a, b = scene.frame_start, scene.frame_end
    log(f"the scene has no bake: baking {obj.name} frames {a}:{b} first")
    try:
        bj = bake.BakeJob(scene, obj, a, b)
        bj.run(report=lambda line: print(line, flush=True))
    except ValueError as exc:
        fail(str(exc))
    paths = reports.write_all(bj.record(), os.path.join(job["out"], "bake"), force=True)
    for p in paths.values():
        log(f"wrote {p}")
    return obj


def _engine_id(scene, name):
    from halfjoint_fatigue import compat

    if name == "WORKBENCH":
        return "BLENDER_WORKBENCH"
    if name == "CYCLES":
        return "CYCLES"
    return compat.eevee_engine_id(scene)


def setup_render(scene, job):
    from halfjoint_fatigue import compat

    r = scene.render
    r.engine = _engine_id(scene, job["engine"])
    r.resolution_x, r.resolution_y = job["resolution"]
    r.resolution_percentage = 100
    compat.set_file_format(r.image_settings, "PNG")
    r.image_settings.color_mode = "RGB"
    r.use_file_extension = True
    # Standard view: the arcs' keyed colours come out as keyed (Filmic would desaturate).
    scene.view_settings.view_transform = "Standard"
    if job["engine"] == "CYCLES":
        scene.cycles.samples = job["samples"]
        scene.cycles.device = "CPU"
        scene.cycles.use_denoising = False
    elif job["engine"] == "EEVEE":
        scene.eevee.taa_render_samples = job["samples"]
    else:
        scene.display.shading.color_type = "MATERIAL"


def setup_caption(scene, job):
    r = scene.render
    r.use_stamp = bool(job["caption"])
    if not job["caption"]:
        return
    for attr in (
        "use_stamp_date", "use_stamp_time", "use_stamp_render_time", "use_stamp_frame",
        "use_stamp_frame_range", "use_stamp_memory", "use_stamp_hostname", "use_stamp_camera",
        "use_stamp_lens", "use_stamp_scene", "use_stamp_marker", "use_stamp_filename",
        "use_stamp_sequencer_strip", "use_stamp_labels",
    ):  # fmt: skip
        if hasattr(r, attr):
            setattr(r, attr, False)
    r.use_stamp_note = True
    r.stamp_font_size = max(8, job["resolution"][1] // 32)
    r.stamp_foreground = (1.0, 1.0, 1.0, 1.0)
    r.stamp_background = (0.0, 0.0, 0.0, 0.6)


def _focus(scene, arm):
    """Orbit centre: the scene's CameraFocus empty, else the armature's bone centre."""
    from mathutils import Vector

    foc = scene.objects.get("CameraFocus")
    if foc is not None:
        return foc.matrix_world.translation.copy()
    pts = [arm.matrix_world @ pb.head for pb in arm.pose.bones]
    pts += [arm.matrix_world @ pb.tail for pb in arm.pose.bones]
    lo = Vector([min(p[i] for p in pts) for i in range(3)])
    hi = Vector([max(p[i] for p in pts) for i in range(3)])
    return (lo + hi) / 2.0


def setup_turntable(scene, arm, frames, playing):
    """Camera parented to a pivot empty whose Z rotation goes 0 -> 2 pi (LINEAR keys)."""
    import bpy
    from mathutils import Vector

    cam = scene.camera
    if cam is None:
        data = bpy.data.cameras.new("HJ_ReviewCamera")
        cam = bpy.data.objects.new("HJ_ReviewCamera", data)
        scene.collection.objects.link(cam)
        scene.camera = cam
        c = _focus(scene, arm)
        cam.location = c + Vector((3.0, -3.0, 0.6))
    center = _focus(scene, arm)
    pivot = bpy.data.objects.new(PIVOT, None)
    pivot.location = center
    scene.collection.objects.link(pivot)
    cam.constraints.clear()  # a Track To would fight the orbit; re-aim once instead
    cam.parent = None
    direction = center - cam.matrix_world.translation
    cam.rotation_mode = "XYZ"
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    scene.view_layers[0].update()
    cam.parent = pivot
    cam.matrix_parent_inverse = pivot.matrix_world.inverted()
    if playing:
        a, b = frames[0], frames[-1]
        n = len(frames)
        # One full turn over the rendered frames; the key past the end keeps b != a.
        end = b + (b - a) / max(n - 1, 1)
        pivot.rotation_euler = (0, 0, 0)
        pivot.keyframe_insert("rotation_euler", index=2, frame=a)
        pivot.rotation_euler = (0, 0, 2 * math.pi)
        pivot.keyframe_insert("rotation_euler", index=2, frame=end)
        from halfjoint_fatigue import compat

        for fc in compat.all_fcurves(pivot.animation_data.action):
            for kp in fc.keyframe_points:
                kp.interpolation = "LINEAR"
    return pivot


def caption(scene_name, frame, start, dt_sim):
    """The stamp line: scene, frame and simulated time (the HUD ranks the half-joints)."""
    t = max(frame - start + 1, 0) * dt_sim
    return f"{scene_name}   frame {frame}   t = {t:.1f} s"


def encode_mp4(pngs, path, fps, size):
    """FFmpeg H.264 from the PNG sequence, by Blender's sequencer (no external ffmpeg)."""
    import bpy
    from halfjoint_fatigue import compat

    enc = bpy.data.scenes.new("HJ_Encode")
    se = enc.sequence_editor_create()
    coll = compat.sequencer_strips(se)
    strip = coll.new_image("frames", pngs[0], channel=1, frame_start=1)
    for p in pngs[1:]:
        strip.elements.append(os.path.basename(p))
    r = enc.render
    r.resolution_x, r.resolution_y = size
    r.resolution_percentage = 100
    r.fps = int(round(fps))
    r.fps_base = 1.0
    enc.frame_start, enc.frame_end = 1, len(pngs)
    compat.set_file_format(r.image_settings, "FFMPEG")
    r.ffmpeg.format = "MPEG4"
    r.ffmpeg.codec = "H264"
    r.ffmpeg.constant_rate_factor = "MEDIUM"
    r.ffmpeg.gopsize = 12
    r.use_file_extension = False
    r.use_stamp = False
    enc.view_settings.view_transform = "Standard"
    r.filepath = path
    if os.path.exists(path):
        os.remove(path)
    bpy.ops.render.render(animation=True, scene=enc.name)
    bpy.data.scenes.remove(enc)
    return path


@dataclass
class Shot:
    """What the steps share: the scene, its baked armature and the shot's timing."""

    scene: object
    arm: object
    stem: str
    curves: dict
    start: int
    dt_sim: float  # simulated seconds per frame
    fps: float
    words: dict = field(default_factory=dict)  # (bone, axis, side) -> name in words
    scratch: str = ""  # frames of this run until they are all done


def read_job():
    return json.loads(sys.argv[sys.argv.index("--") + 1])


def open_scene(job):
    import bpy

    try:
        bpy.ops.wm.open_mainfile(filepath=job["scene"], load_ui=False)
    except RuntimeError as exc:
        fail(f"cannot open {job['scene']}: {str(exc).strip()}")
    return bpy.context.scene


def baked_armature(scene, job, have_addon):
    """The armature with baked fatigue; a scene without a bake is baked first (or, with
    --no-bake, an error that says how)."""
    from halfjoint_fatigue import render_arcs

    arm = render_arcs.find_baked_armature(scene)
    if arm is not None:
        return arm
    how = (
        f"bake it first: scripts/halfjoint bake {job['scene']} --out DIR "
        f"--save BAKED.blend, then render BAKED.blend (or drop --no-bake)"
    )
    if not job["bake"]:
        fail(f"the scene has no baked fatigue; {how}")
    if not have_addon:
        fail(f"the scene has no baked fatigue and the add-on cannot be enabled; {how}", 1)
    return bake_first(scene, job)


def half_joint_words(scene, arm):
    """Names in words from the rig model (rig_mapping); {} when the rig cannot be read."""
    try:
        from halfjoint_fatigue import rig_mapping
        from halfjoint_fatigue.core import half_joint_words as hjw

        return hjw.words_for_rig(rig_mapping.read_rig(arm, scene))
    except Exception as exc:  # noqa: BLE001 - the HUD falls back to bone/axis labels
        log(f"warning: half-joints named by bone and axis ({type(exc).__name__}: {exc})")
        return {}


def shot_of(scene, arm, job):
    from halfjoint_fatigue import render_arcs

    curves = render_arcs.fatigue_curves(arm)
    start = int(min(kp.co[0] for fc in curves.values() for kp in fc.keyframe_points))
    props = getattr(scene, "halfjoint", None)
    time_scale = float(getattr(props, "time_scale", scene.get("halfjoint_time_scale", 1.0)))
    fps = scene.render.fps / scene.render.fps_base
    stem = os.path.splitext(os.path.basename(job["scene"]))[0]
    return Shot(scene, arm, stem, curves, start, time_scale / fps, fps)


def add_review_geometry(shot, job):
    """Fatigue arcs (render_arcs) and the HUD (render_hud): plain keyed scene data."""
    from halfjoint_fatigue import render_arcs, render_hud

    if job["arcs"]:
        objs = render_arcs.make_arcs(
            shot.scene,
            shot.arm,
            radius_scale=job.get("arc_radius_scale", 1.0),
            thickness=job.get("arc_thickness"),
            guide=job.get("guide", False),
            min_peak=job.get("arc_min_peak", 0.01),
            outline=True,
        )
        render_arcs.show_arc_colours(shot.scene)
        log(f"{len(objs)} arc objects in '{render_arcs.COLLECTION}'")
    if job.get("hud", True) and shot.scene.camera is not None:
        render_hud.make_hud(shot.scene, shot.arm, shot.words, n_rows=job.get("hud_rows", 5),
                            curves=shot.curves)  # fmt: skip


def frames_to_render(scene, job):
    if job["frame"] is not None:
        return [job["frame"]] * (job["orbit_frames"] if job["turntable"] else 1)
    a, b = job["frames"] or (scene.frame_start, scene.frame_end)
    return list(range(a, b + 1, job["step"]))


def sheet_frames(shot, job):
    """The frames of the contact sheet: where fatigue peaks and changes most."""
    from halfjoint_fatigue import contact_sheet, render_hud

    frames, _keys, values = render_hud.fatigue_table(shot.arm, shot.curves)
    a, b = job["frames"] or (shot.scene.frame_start, shot.scene.frame_end)
    keep = (frames >= a) & (frames <= b)
    return contact_sheet.pick_frames(frames[keep], values[keep], SHEET_FRAMES)


def render_frames(shot, job, anim, pivot):
    """Renders ``anim`` into the scratch folder; returns the PNG paths (in order)."""
    import bpy

    scene = shot.scene
    pngs = []
    t0 = time.perf_counter()
    n = len(anim)
    for i, f in enumerate(anim):
        stop_if_asked()
        if pivot is not None and job["frame"] is not None:
            pivot.rotation_euler[2] = 2 * math.pi * i / n  # frozen pose, orbiting camera
        scene.frame_set(f)
        if job["caption"]:
            scene.render.stamp_note_text = caption(shot.stem, f, shot.start, shot.dt_sim)
        path = os.path.join(shot.scratch, f"{shot.stem}_{i + 1:04d}.png")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        pngs.append(path)
        if (i + 1) % 12 == 0 or i + 1 == n:
            log(f"{i + 1}/{n} frames")
    stop_if_asked()
    log(f"rendered {n} frames in {time.perf_counter() - t0:.1f} s ({job['engine']})")
    return pngs


def publish_frames(shot, job, pngs):
    """Moves this run's frames into OUT/frames (earlier frames of the scene replaced)."""
    frames_dir = os.path.join(job["out"], "frames")
    os.makedirs(frames_dir, exist_ok=True)
    for old in os.listdir(frames_dir):
        if old.startswith(shot.stem + "_") and old.endswith(".png"):
            os.remove(os.path.join(frames_dir, old))
    out = []
    for p in pngs:
        dst = os.path.join(frames_dir, os.path.basename(p))
        os.replace(p, dst)
        out.append(dst)
    log(f"wrote {frames_dir}/{os.path.basename(out[0])} .. {os.path.basename(out[-1])}")
    return out


def write_sheet(shot, job, picked, pngs):
    """OUT/STEM_sheet.png: the picked frames over the fatigue plot (contact_sheet.py)."""
    from halfjoint_fatigue import contact_sheet, image_io, render_hud
    from halfjoint_fatigue.core import half_joint_words as hjw

    frames, keys, values = render_hud.fatigue_table(shot.arm, shot.curves)
    times = (frames - shot.start + 1) * shot.dt_sim
    names = [hjw.name_of(shot.words, k) for k in keys]
    images = [image_io.read_png(p) for p in pngs]
    path = os.path.join(job["out"], f"{shot.stem}_sheet.png")
    tmp = os.path.join(shot.scratch, "sheet.png")
    contact_sheet.compose(tmp, images, picked, list(frames), times, values, names,
                          title=f"{shot.stem}: most fatigued half-joints")  # fmt: skip
    stop_if_asked()
    os.replace(tmp, path)
    log(f"wrote {path}")
    return path


def main():
    signal.signal(signal.SIGINT, _on_sigint)
    job = read_job()
    _paths()
    import bpy

    scene = open_scene(job)
    have_addon = _enable_addon()
    arm = baked_armature(scene, job, have_addon)
    stop_if_asked()
    os.makedirs(job["out"], exist_ok=True)
    shot = shot_of(scene, arm, job)
    shot.words = half_joint_words(scene, arm) if have_addon else {}
    shot.scratch = tempfile.mkdtemp(prefix=".halfjoint-render-", dir=job["out"])
    _SCRATCH.append(shot.scratch)
    try:
        add_review_geometry(shot, job)
        setup_render(scene, job)
        setup_caption(scene, job)
        if job.get("sheet"):
            picked = sheet_frames(shot, job)
            pngs = render_frames(shot, job, picked, None)
            write_sheet(shot, job, picked, pngs)
        else:
            anim = frames_to_render(scene, job)
            pivot = None
            if job["turntable"]:
                pivot = setup_turntable(scene, arm, anim, playing=job["frame"] is None)
            pngs = publish_frames(shot, job, render_frames(shot, job, anim, pivot))
            if job["mp4"] and len(pngs) > 1:
                mp4 = os.path.join(job["out"], f"{shot.stem}.mp4")
                tmp = os.path.join(shot.scratch, "encode.mp4")
                encode_mp4(pngs, tmp, shot.fps, job["resolution"])
                stop_if_asked()
                os.replace(tmp, mp4)
                log(f"wrote {mp4}")
        if job.get("save"):
            stop_if_asked()
            bpy.ops.wm.save_as_mainfile(filepath=job["save"], compress=True)
            log(f"saved {job['save']}")
    except KeyboardInterrupt:
        interrupted()
    finally:
        shutil.rmtree(shot.scratch, ignore_errors=True)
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
