"""A short review video of an analysis (``halfjoint analyze --video``): review.mp4.

The render command's machinery: the fatigue keyed as ``hj_fatigue_*`` pose-bone
properties (bake.PROPERTY_KEYS' names), render_arcs.make_arcs for the arcs, Workbench at a
low resolution, Blender's own FFmpeg through a sequencer scene. A mocap armature has no
mesh, so each bone gets a thin box parented to it, and each foot in contact a green disc
on the floor (keyed visibility). Only the CLI calls this, on its throw-away scene: the clip
file is never saved.
"""

import math
import os

import bpy
import numpy as np
from rna_prop_ui import rna_idprop_ui_create

from . import bake, compat, render_arcs

RESOLUTION = (426, 240)
VIDEO_FPS = 12.0  # images per second of clip time (played back at that rate: real time)


def _key_fatigue(job, frames_idx) -> None:
    obj, rig = job.obj, job.rig
    frames = np.array([job.frames[i] for i in frames_idx], dtype=float)
    fatigue = job.half_joint_series("fatigue")[frames_idx]
    action = obj.animation_data.action
    for h, (bone, axis, side) in enumerate(rig.half_joint_labels()):
        prop = bake.property_name("hj_fatigue_", axis, side)
        pb = obj.pose.bones[bone]
        if prop not in pb.keys():
            rna_idprop_ui_create(pb, prop, default=0.0, description="halfjoint fatigue")
        path = f'pose.bones["{bpy.utils.escape_identifier(bone)}"]["{prop}"]'
        bake._keys(compat.new_fcurve(action, path, 0, bone), frames, fatigue[:, h])


def _bone_boxes(scene, obj) -> None:
    mat = bpy.data.materials.new("HJ_Body")
    mat.diffuse_color = (0.75, 0.75, 0.78, 1.0)
    for b in obj.data.bones:
        w = max(0.015, 0.12 * b.length)
        half = w / 2
        verts = [(x, y, z) for y in (0.0, b.length) for x in (-half, half) for z in (-half, half)]
        faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        me = bpy.data.meshes.new(f"HJ_Box.{b.name}")
        me.from_pydata(verts, [], faces)
        me.materials.append(mat)
        ob = bpy.data.objects.new(f"HJ_Box.{b.name}", me)
        scene.collection.objects.link(ob)
        ob.parent = obj
        ob.parent_type = "BONE"
        ob.parent_bone = b.name
        ob.location = (0.0, -b.length, 0.0)  # bone parenting puts the origin at the tail


def _contact_discs(scene, job, frames_idx) -> None:
    res = job.result
    mat = bpy.data.materials.new("HJ_Contact")
    mat.diffuse_color = (0.1, 0.85, 0.3, 1.0)
    for side in ("L", "R"):
        bpy.ops.mesh.primitive_cylinder_add(radius=0.09, depth=0.004)
        ob = bpy.context.active_object
        ob.name = f"HJ_Contact.{side}"
        ob.data.materials.append(mat)
        for i in frames_idx:
            heel = res.touching[(side, "heel")][i]
            ball = res.touching[(side, "ball")][i]
            p = (res.foot_points[(side, "heel")][i] + res.foot_points[(side, "ball")][i]) / 2
            ob.location = (p[0], p[1], res.floor_z / job._unit)
            ob.hide_render = not (heel or ball)
            f = job.frames[i]
            ob.keyframe_insert("location", frame=f)
            ob.keyframe_insert("hide_render", frame=f)


def _camera(scene, job, frames_idx) -> None:
    pts = np.concatenate([job.result.foot_points[k][frames_idx] for k in job.result.foot_points])
    centre = pts.mean(axis=0)
    centre[2] += 0.8
    span = float(np.ptp(pts[:, :2], axis=0).max()) + 2.0
    cam = bpy.data.objects.new("HJ_Camera", bpy.data.cameras.new("HJ_Camera"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    d = np.array([0.55, -1.0, 0.25])  # front-right of a figure facing -Y, a little above
    cam.location = tuple(centre + d / np.linalg.norm(d) * (1.6 * span))
    from mathutils import Vector

    direction = Vector(tuple(centre)) - cam.location
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    cam.data.lens = 35


def render(job, folder: str, options: dict) -> str:
    """Renders review.mp4 (and review.png, its middle image) into ``folder``; returns the MP4."""
    scene = job.scene
    fps = job.fps
    seconds = float(options.get("video_seconds", 4.0))
    every = max(1, int(round(fps / VIDEO_FPS / job.frame_step)))
    last = min(len(job.frames), int(math.ceil(seconds * fps / job.frame_step)))
    frames_idx = list(range(0, last, every))
    if len(frames_idx) < 2:
        raise ValueError("the review video needs at least two analysed frames")
    _key_fatigue(job, frames_idx)
    _bone_boxes(scene, job.obj)
    _contact_discs(scene, job, frames_idx)
    _camera(scene, job, frames_idx)
    render_arcs.make_arcs(
        scene, job.obj, radius_scale=1.0, thickness=0.01, guide=False, min_peak=0.02
    )
    r = scene.render
    r.engine = "BLENDER_WORKBENCH"
    r.resolution_x, r.resolution_y = RESOLUTION
    r.resolution_percentage = 100
    compat.set_file_format(r.image_settings, "PNG")
    r.image_settings.color_mode = "RGB"
    scene.display.shading.color_type = "MATERIAL"
    scene.view_settings.view_transform = "Standard"
    r.use_stamp = True
    for attr in ("use_stamp_date", "use_stamp_time", "use_stamp_render_time", "use_stamp_frame",
                 "use_stamp_camera", "use_stamp_lens", "use_stamp_scene", "use_stamp_filename",
                 "use_stamp_memory", "use_stamp_hostname", "use_stamp_frame_range"):  # fmt: skip
        if hasattr(r, attr):
            setattr(r, attr, False)
    r.use_stamp_note = True
    r.stamp_font_size = 10
    frames_dir = os.path.join(folder, ".review_frames")
    os.makedirs(frames_dir, exist_ok=True)
    curves = render_arcs.fatigue_curves(job.obj)
    pngs = []
    for n, i in enumerate(frames_idx):
        f = job.frames[i]
        scene.frame_set(f)
        key, val = render_arcs.most_fatigued(job.obj, f, curves)
        worst = f"{key[0]} {key[1]}{key[2]} {val:.2f}" if key else "none"
        r.stamp_note_text = (
            f"t={job.result.time_s[i]:.2f} s  {job.result.phases[i]}  most fatigued: {worst}"
        )
        r.filepath = os.path.join(frames_dir, f"f{n + 1:04d}.png")
        bpy.ops.render.render(write_still=True)
        pngs.append(r.filepath)
    path = os.path.join(folder, "review.mp4")
    _encode(pngs, path, fps / (every * job.frame_step))
    os.replace(pngs[len(pngs) // 2], os.path.join(folder, "review.png"))  # a still to glance at
    for p in pngs[: len(pngs) // 2] + pngs[len(pngs) // 2 + 1 :]:
        os.remove(p)
    os.rmdir(frames_dir)
    return path


def _encode(pngs, path, fps) -> None:
    """H.264 from the PNGs by Blender's own FFmpeg (blender_render.encode_mp4's way)."""
    enc = bpy.data.scenes.new("HJ_Encode")
    se = enc.sequence_editor_create()
    strip = compat.sequencer_strips(se).new_image("frames", pngs[0], channel=1, frame_start=1)
    for p in pngs[1:]:
        strip.elements.append(os.path.basename(p))
    r = enc.render
    r.resolution_x, r.resolution_y = RESOLUTION
    r.resolution_percentage = 100
    r.fps = max(1, int(round(fps)))
    r.fps_base = r.fps / fps
    enc.frame_start, enc.frame_end = 1, len(pngs)
    compat.set_file_format(r.image_settings, "FFMPEG")
    r.ffmpeg.format = "MPEG4"
    r.ffmpeg.codec = "H264"
    r.ffmpeg.constant_rate_factor = "MEDIUM"
    r.use_file_extension = False
    r.use_stamp = False
    enc.view_settings.view_transform = "Standard"
    r.filepath = path
    bpy.ops.render.render(animation=True, scene=enc.name)
    bpy.data.scenes.remove(enc)
