"""Sample scenes, renderable arcs and the render CLI.

- the scene scripts rebuild the committed scenes (same bones, dofs, loads, supports, goals,
  goal keys, frame range, time scale: structure, not bytes);
- arcs come from the add-on's bake (its property names) and follow the baked keys;
- a Workbench frame with arcs differs from one without exactly in arc-coloured pixels near
  the joints (flat lighting, no anti-aliasing, 160x120);
- ``scripts/halfjoint render``: the MP4 has the requested frame count (read back by
  Blender's movie clip loader); a scene without a bake is baked first, or with --no-bake the
  error says how; a broken scene path exits non-zero with a clear message.
"""

import glob
import math
import os
import shutil
import signal
import subprocess
import sys

import bpy
import numpy as np
import pytest
from bpy_extras.object_utils import world_to_camera_view

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SCENES_DIR = os.path.join(ROOT, "sample_scenes")
CLI = os.path.join(ROOT, "scripts", "halfjoint")
if SCENES_DIR not in sys.path:
    sys.path.insert(0, SCENES_DIR)

import make_scenes  # noqa: E402, I001 - found through SCENES_DIR, put on sys.path above
from halfjoint_fatigue import bake, compat, render_arcs  # noqa: E402


# --------------------------------------------------------------------------- helpers


def _r(v, nd=4):
    return tuple(round(float(x), nd) for x in v)


def _structure(scene):
    """Everything the add-on reads from a scene, rounded, in a comparable form."""
    out = {"frames": (scene.frame_start, scene.frame_end, scene.render.fps)}
    out["time_scale"] = round(float(scene.get("halfjoint_time_scale", 0.0)), 6)
    props = getattr(scene, "halfjoint", None)
    if props is not None:
        out["time_scale_rna"] = round(float(props.time_scale), 6)
        out["armature"] = props.armature.name if props.armature else None
        out["balance"] = (bool(props.com_task), int(props.com_priority))
    out["camera"] = scene.camera.name if scene.camera else None
    out["lights"] = sorted(o.name for o in scene.objects if o.type == "LIGHT")
    for arm in (o for o in scene.objects if o.type == "ARMATURE"):
        bones = []
        for b in arm.data.bones:
            pb = arm.pose.bones[b.name]
            ik_limits = tuple(
                (getattr(pb, f"use_ik_limit_{a}"), round(getattr(pb, f"ik_min_{a}"), 4),
                 round(getattr(pb, f"ik_max_{a}"), 4))
                for a in "xyz"
            )  # fmt: skip
            cons = tuple(
                (c.type, c.name, c.target.name if c.target else None, c.chain_count)
                for c in pb.constraints
                if c.type == "IK"
            )
            bones.append(
                (
                    b.name,
                    b.parent.name if b.parent else None,
                    _r(b.head_local),
                    _r(b.tail_local),
                    _r(b.matrix_local.to_3x3().col[0]),  # roll: local X direction
                    pb.rotation_mode,
                    tuple(pb.lock_rotation),
                    ik_limits,
                    int(pb.get("halfjoint_support", 0)),
                    cons,
                )
            )
        out[("bones", arm.name)] = bones
        act = arm.animation_data.action if arm.animation_data else None
        out[("fk_keys", arm.name)] = sorted(
            (fc.data_path, fc.array_index, [_r(k.co) for k in fc.keyframe_points])
            for fc in compat.all_fcurves(act)
        )
    loads = []
    for ob in scene.objects:
        if "halfjoint_load_kg" in ob.keys():
            act = ob.animation_data.action if ob.animation_data else None
            keys = sorted(
                (
                    fc.data_path,
                    [_r(k.co) for k in fc.keyframe_points],
                    fc.keyframe_points[0].interpolation,
                )
                for fc in compat.all_fcurves(act)
            )
            # Keyed: the keys (the value of the moment depends on the frame last evaluated).
            value = keys if keys else float(ob["halfjoint_load_kg"])
            loads.append((ob.name, ob.parent_type, ob.parent_bone, value))
    out["loads"] = sorted(loads)
    goals = []
    for ob in scene.objects:
        if ob.name.startswith("Goal.") and ob.animation_data and ob.animation_data.action:
            keys = []
            for fc in compat.all_fcurves(ob.animation_data.action):
                keys.append((fc.data_path, fc.array_index, [_r(k.co) for k in fc.keyframe_points]))
            goals.append((ob.name, sorted(keys)))
    out["goals"] = sorted(goals)
    return out


def _fake_bake(arm, values):
    """Keys ``hj_fatigue_<axis><side>`` like the add-on's bake: constant value per arc."""
    adt = arm.animation_data or arm.animation_data_create()
    act = adt.action or compat.new_action("fake_bake", arm)
    compat.assign_action(arm, act)
    prefix = next(p for key, p, _ in bake.PROPERTY_KEYS if key == "fatigue")
    for (bone, axis, side), v in values.items():
        prop = bake.property_name(prefix, axis, side)
        arm.pose.bones[bone][prop] = 0.0
        fc = compat.new_fcurve(act, f'pose.bones["{bone}"]["{prop}"]')
        fc.keyframe_points.insert(1, v)
        fc.keyframe_points.insert(300, v)


def _srgb(c):
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def _render(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    w, h = img.size
    px = np.array(img.pixels[:], dtype=np.float32).reshape(h, w, 4)[:, :, :3]
    bpy.data.images.remove(img)
    return px


def _python():
    return shutil.which("python3") or "/usr/bin/python3"


def _cli(*args, timeout=300):
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    return subprocess.run(
        [_python(), CLI, *args], capture_output=True, text=True, timeout=timeout, env=env
    )


ARM_FATIGUE = {
    ("DEF-upper_arm.R", "X", "+"): 0.9,
    ("DEF-upper_arm.R", "X", "-"): 0.35,
    ("DEF-forearm.R", "X", "+"): 0.6,
    ("DEF-forearm.R", "X", "-"): 0.15,
}


# --------------------------------------------------------------------------- scenes


@pytest.mark.parametrize("name", sorted(make_scenes.SCENES))
def test_scene_script_rebuilds_committed_scene(name):
    make_scenes.SCENES[name]()
    built = _structure(bpy.context.scene)
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, name + ".blend"))
    committed = _structure(bpy.context.scene)
    assert built == committed
    arms = [k for k in committed if isinstance(k, tuple) and k[0] == "bones"]
    assert len(arms) == 1 and committed["loads"]
    # Reach goals drive the humanoids; arm_lift is keyed FK (two dofs, as in the paper).
    fk = [k for k in committed if isinstance(k, tuple) and k[0] == "fk_keys"]
    assert committed["goals"] or committed[fk[0]]
    assert committed["camera"] and committed["lights"]


def test_box_lift_is_a_standing_humanoid():
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, "box_lift.blend"))
    scene = bpy.context.scene
    arm = scene.objects["Humanoid"]
    names = {b.name for b in arm.data.bones}
    assert 45 <= len(names) <= 60
    for n in ("DEF-spine", "DEF-spine.006", "DEF-upper_arm.L", "DEF-forearm.R", "DEF-hand.L",
              "DEF-thigh.L", "DEF-shin.R", "DEF-foot.L"):  # fmt: skip
        assert n in names
    assert [pb.name for pb in arm.pose.bones if pb.get("halfjoint_support")] == [
        "DEF-foot.L",
        "DEF-foot.R",
    ]

    # The box (5 kg at each palm) weighs on the hands from the grasp on, not before.
    def held(frame):
        scene.frame_set(frame)
        return sum(o["halfjoint_load_kg"] for o in scene.objects if "halfjoint_load_kg" in o)

    grasp = make_scenes.BOX_KEYS["grasp"]
    assert held(1) == held(grasp - 1) == 0
    assert held(grasp) == held(scene.frame_end) == 10
    top = max(b.tail_local.z for b in arm.data.bones)
    assert 1.70 <= top <= 1.80
    iks = [c for pb in arm.pose.bones for c in pb.constraints if c.type == "IK"]
    assert len(iks) == 2 and all(c.target is not None for c in iks)


# --------------------------------------------------------------------------- arcs


def test_arcs_follow_the_add_on_bake():
    """The real bake path (the compiled module; conftest fails the run without it)."""
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, "arm_lift.blend"))
    scene = bpy.context.scene
    arm = scene.objects["ArmRig"]
    assert render_arcs.FATIGUE_PREFIX == next(p for k, p, _ in bake.PROPERTY_KEYS if k == "fatigue")
    bake.BakeJob(scene, arm, 1, 72).run(report=None)
    curves = render_arcs.fatigue_curves(arm)
    assert set(curves) == {(b, "X", s) for b in ("DEF-upper_arm.R", "DEF-forearm.R") for s in "+-"}
    assert bpy.ops.halfjoint.make_render_arcs(guide=False) == {"FINISHED"}
    col = bpy.data.collections[render_arcs.COLLECTION]
    arcs = [ob for ob in col.objects if "hj_half_joint" in ob]
    assert len(arcs) == 4
    outlines = [ob for ob in col.objects if "hj_outline_of" in ob]
    assert sorted(ob["hj_outline_of"] for ob in outlines) == sorted(ob.name for ob in arcs)
    for ob in arcs:
        bone, axis, side = ob["hj_half_joint"].split("|")
        assert ob.parent is arm and ob.parent_type == "BONE" and ob.parent_bone == bone
        src = curves[(bone, axis, side)]
        fc = compat.all_fcurves(ob.data.animation_data.action)[0]
        assert fc.data_path == "bevel_factor_end"
        for f in (1, 30, 72):
            assert fc.evaluate(f) == pytest.approx(min(max(src.evaluate(f), 0), 1), abs=1e-6)
    assert bpy.ops.halfjoint.remove_render_arcs() == {"FINISHED"}
    assert render_arcs.COLLECTION not in bpy.data.collections
    assert not [o for o in bpy.data.objects if o.get(render_arcs.ARC_TAG)]
    assert not [m for m in bpy.data.materials if m.get(render_arcs.ARC_TAG)]


def test_arc_pixels_are_arc_coloured_and_near_the_joints(tmp_path):
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, "arm_lift.blend"))
    scene = bpy.context.scene
    arm = scene.objects["ArmRig"]
    _fake_bake(arm, ARM_FATIGUE)
    r = scene.render
    r.engine = "BLENDER_WORKBENCH"
    r.resolution_x, r.resolution_y, r.resolution_percentage = 160, 120, 100
    r.image_settings.file_format = "PNG"
    r.image_settings.color_mode = "RGB"
    r.use_stamp = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    sh = scene.display.shading
    sh.light = "FLAT"  # exact material colours
    sh.color_type = "MATERIAL"
    sh.show_object_outline = False
    sh.show_cavity = False
    sh.show_shadows = False
    scene.display.render_aa = "OFF"  # no pixel blends two colours
    scene.frame_set(150)  # holding: the arm is raised
    before = _render(scene, str(tmp_path / "without.png"))
    arcs = render_arcs.make_arcs(scene, arm, guide=False)  # no outline: colours only
    assert len(arcs) == 4
    scene.frame_set(150)
    after = _render(scene, str(tmp_path / "with.png"))

    diff = np.abs(after - before).max(axis=2) > 1.5 / 255
    ys, xs = np.nonzero(diff)
    assert len(xs) > 40, "the arcs should cover some pixels"
    palette = np.array(
        [[_srgb(c) for c in render_arcs.fatigue_color(v)] for v in ARM_FATIGUE.values()]
    )
    got = after[ys, xs]
    dist = np.abs(got[:, None, :] - palette[None, :, :]).max(axis=2).min(axis=1)
    assert dist.max() < 0.02, "every changed pixel has an arc colour"
    # Near the joints: inside the projected extent of the arcs around each joint.
    dg = bpy.context.evaluated_depsgraph_get()
    w, h = r.resolution_x, r.resolution_y
    centres, radii = [], []
    for ob in arcs:
        ev = ob.evaluated_get(dg)
        joint = ev.matrix_world.translation
        pts = [ev.matrix_world @ v.co for v in ev.to_mesh().vertices]
        ev.to_mesh_clear()
        c = world_to_camera_view(scene, scene.camera, joint)
        cx, cy = c.x * w, c.y * h  # image rows count from the bottom, as camera-view y does
        rad = max(
            math.hypot(p.x * w - cx, p.y * h - cy)
            for p in (world_to_camera_view(scene, scene.camera, q) for q in pts)
        )
        centres.append((cx, cy))
        radii.append(rad)
    near = np.zeros(len(xs), dtype=bool)
    for (cx, cy), rad in zip(centres, radii, strict=True):
        near |= np.hypot(xs + 0.5 - cx, ys + 0.5 - cy) <= rad + 1.5
    assert near.all(), f"{(~near).sum()} changed pixels far from every joint"
    # Every arc colour shows up: the two half-joints of both pairs are visible.
    seen = np.abs(got[:, None, :] - palette[None, :, :]).max(axis=2).argmin(axis=1)
    assert set(seen.tolist()) == set(range(len(palette)))


# --------------------------------------------------------------------------- CLI


def _fake_baked_file(tmp_path):
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, "arm_lift.blend"))
    _fake_bake(bpy.context.scene.objects["ArmRig"], ARM_FATIGUE)
    path = str(tmp_path / "arm_baked.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def test_render_turntable_mp4_has_the_requested_frames(tmp_path):
    scene_path = _fake_baked_file(tmp_path)
    out = tmp_path / "review"
    res = _cli("render", scene_path, "--out", str(out), "--turntable", "--frames", "140:151",
               "--resolution", "160x120")  # fmt: skip
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    pngs = sorted(glob.glob(str(out / "frames" / "arm_baked_*.png")))
    assert len(pngs) == 12
    mp4 = out / "arm_baked.mp4"
    assert mp4.is_file() and mp4.stat().st_size > 1000
    clip = bpy.data.movieclips.load(str(mp4))
    assert clip.frame_duration == 12
    assert tuple(clip.size) == (160, 120)


def test_render_caption_names_the_most_fatigued_half_joint():
    # (blender_render.py runs as a script; its caption takes the worst from this helper.)
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, "arm_lift.blend"))
    arm = bpy.context.scene.objects["ArmRig"]
    _fake_bake(arm, ARM_FATIGUE)
    key, f = render_arcs.most_fatigued(arm, 100)
    assert key == ("DEF-upper_arm.R", "X", "+") and f == pytest.approx(0.9)


def test_render_without_bake_says_how():
    scene = os.path.join(SCENES_DIR, "arm_lift.blend")
    res = _cli("render", scene, "--out", "/tmp/hj_unused", "--no-bake", "--frame", "1")
    assert res.returncode == 2
    assert "no baked fatigue" in res.stderr and "scripts/halfjoint bake" in res.stderr


def _short_scene(tmp_path, name="arm_lift", frames=(1, 72)):
    """A committed scene cut to a few frames: a fast bake for the CLI tests."""
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, name + ".blend"))
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = frames
    path = str(tmp_path / f"{name}_short.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def test_render_without_bake_bakes_first(tmp_path):
    # The real compiled module only (conftest fails the run without it): no skip here.
    import halfjoint

    assert hasattr(halfjoint, "Simulation"), (
        f"{halfjoint.__file__} lacks Simulation: rebuild it with `bash scripts/build.sh`"
    )
    scene = _short_scene(tmp_path)
    out = tmp_path / "review"
    res = _cli("render", scene, "--out", str(out), "--frame", "70", "--resolution", "160x120")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "baking" in res.stdout
    assert (out / "bake" / "fatigue.csv").is_file()
    assert len(glob.glob(str(out / "frames" / "*.png"))) == 1


def test_render_broken_scene_path_fails_clearly(tmp_path):
    res = _cli("render", str(tmp_path / "missing.blend"), "--out", str(tmp_path))
    assert res.returncode != 0
    assert "cannot read" in res.stderr and "missing.blend" in res.stderr
    junk = tmp_path / "junk.blend"
    junk.write_bytes(b"not a blend file at all")
    res = _cli("render", str(junk), "--out", str(tmp_path))
    assert res.returncode != 0
    assert "cannot open" in res.stderr and "junk.blend" in res.stderr


# --------------------------------------------------------------------------- legibility


@pytest.fixture(scope="module")
def baked_box_lift(tmp_path_factory):
    """box_lift baked by the add-on over its whole shot (the end of the hold is frame 240)."""
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, "box_lift.blend"))
    scene = bpy.context.scene
    arm = scene.objects["Humanoid"]
    bake.BakeJob(scene, arm, scene.frame_start, scene.frame_end).run(report=None)
    path = str(tmp_path_factory.mktemp("box") / "box_lift_baked.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def _review_render_settings(scene, w=640, h=360):
    r = scene.render
    r.engine = "BLENDER_WORKBENCH"
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.image_settings.file_format = "PNG"
    r.image_settings.color_mode = "RGB"
    r.use_stamp = False
    scene.view_settings.view_transform = "Standard"


def test_box_lift_three_most_fatigued_arcs_cover_1500_pixels(baked_box_lift, tmp_path):
    bpy.ops.wm.open_mainfile(filepath=baked_box_lift)
    scene = bpy.context.scene
    arm = scene.objects["Humanoid"]
    end = scene.frame_end
    vals = render_arcs.fatigue_at(arm, end)
    top3 = sorted(vals, key=lambda k: -vals[k])[:3]
    assert vals[top3[2]] > 0.05, f"the hold should tire three half-joints: {vals}"
    _review_render_settings(scene)
    render_arcs.show_arc_colours(scene)
    scene.frame_set(end)
    before = _render(scene, str(tmp_path / "without.png"))
    arcs = render_arcs.make_arcs(scene, arm, guide=False, min_peak=0.01, outline=True)
    names = {f"Arc.{b}.{a}{s}" for b, a, s in top3}
    for ob in arcs:  # only the three most fatigued arcs (and their outlines) stay
        ob.hide_render = ob.name not in names and ob.get("hj_outline_of") not in names
    scene.frame_set(end)
    after = _render(scene, str(tmp_path / "with.png"))
    covered = int((np.abs(after - before).max(axis=2) > 4 / 255).sum())
    print(f"three most fatigued arcs {top3}: {covered} px at 640x360")
    assert covered >= 1500


def _artifacts():
    """Where the review images are kept for a look ($HALFJOINT_ARTIFACTS/render)."""
    base = os.environ.get("HALFJOINT_ARTIFACTS") or os.path.join(ROOT, "tests", "artifacts")
    path = os.path.join(base, "render")
    os.makedirs(path, exist_ok=True)
    return path


def _box(img, box):
    """Pixels of frame-fraction box (u0, v0, u1, v1) (v up) of an image (row 0 at the top)."""
    h, w = img.shape[:2]
    u0, v0, u1, v1 = box
    return img[int((1 - v1) * h) : int((1 - v0) * h), int(u0 * w) : int(u1 * w)]


def test_review_frame_has_legend_and_ranked_bars(baked_box_lift, tmp_path):
    from halfjoint_fatigue import image_io, render_hud

    out = tmp_path / "review"
    end = 240
    res = _cli("render", baked_box_lift, "--out", str(out), "--frame", str(end),
               "--resolution", "640x360", "--engine", "WORKBENCH")  # fmt: skip
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    png = glob.glob(str(out / "frames" / "*.png"))
    assert len(png) == 1
    img = image_io.read_png(png[0])
    artifacts = _artifacts()
    shutil.copy(png[0], os.path.join(artifacts, "box_lift_review_frame.png"))
    # Legend: dark panel; the ramp runs green (left) to red (right).
    legend = _box(img, render_hud.LEGEND_BOX)
    ramp_row = legend[int(legend.shape[0] * 0.55)]
    left, right = ramp_row[int(len(ramp_row) * 0.08)], ramp_row[int(len(ramp_row) * 0.92)]
    assert left[1] > left[0] + 0.1 and right[0] > right[1] + 0.1, (left, right)
    # Ranking: bars longest first, the first one f x the track's length.
    bpy.ops.wm.open_mainfile(filepath=baked_box_lift)
    arm = bpy.context.scene.objects["Humanoid"]
    vals = sorted(render_arcs.fatigue_at(arm, end).values(), reverse=True)[:5]
    rank = _box(img, render_hud.RANKING_BOX)
    coloured = (rank.max(axis=2) - rank.min(axis=2)) > 0.25  # bars: saturated colours
    rows = np.flatnonzero(coloured.sum(axis=1) >= 2)
    assert len(rows) > 0, "no bars in the ranking"
    bands = np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)
    assert len(bands) == len(vals), f"{len(bands)} bars for {len(vals)} half-joints"
    lengths = [int(coloured[b].sum(axis=1).max()) for b in bands]
    assert lengths == sorted(lengths, reverse=True)
    track = (render_hud.RANKING_BOX[2] - render_hud.RANKING_BOX[0] - 0.02) * img.shape[1]
    assert lengths[0] == pytest.approx(vals[0] * track, abs=4)
    # Text: light grey pixels (lit white text) above every bar, on the dark panel.
    light = rank.min(axis=2) > 0.45
    for b in bands:
        above = light[max(b[0] - int(0.06 * img.shape[0]), 0) : b[0]]
        assert above.sum() > 30, "no label above a bar"


def test_render_sheet_writes_one_png_with_frames_and_plot(baked_box_lift, tmp_path):
    from halfjoint_fatigue import image_io

    out = tmp_path / "sheet"
    res = _cli("render", baked_box_lift, "--out", str(out), "--sheet",
               "--resolution", "320x180")  # fmt: skip
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    sheet = out / "box_lift_baked_sheet.png"
    assert sheet.is_file()
    assert not glob.glob(str(out / ".halfjoint-render-*")), "scratch folder left behind"
    img = image_io.read_png(str(sheet))
    assert img.shape[1] >= 960 and img.shape[0] > img.shape[1] / 2
    shutil.copy(str(sheet), os.path.join(_artifacts(), "box_lift_sheet.png"))
    assert "rendered 6 frames" in res.stdout


def test_sheet_frames_are_the_peak_and_the_fastest_changes():
    from halfjoint_fatigue import contact_sheet

    frames = np.arange(1, 101)
    values = np.zeros((100, 2))
    values[:, 0] = np.clip((frames - 20) / 10.0, 0, 1) * 0.5  # rises on 21..30
    values[60:, 1] = 0.9  # jumps at frame 61, peaks there on
    picked = contact_sheet.pick_frames(frames, values, 4)
    assert len(picked) == 4 and picked == sorted(picked)
    assert 61 in picked  # the jump, also where the most fatigued peaks first
    assert any(21 <= f <= 30 for f in picked)  # the rise


def test_half_joints_in_words_come_from_the_rig_model():
    from halfjoint_fatigue import rig_mapping
    from halfjoint_fatigue.core import half_joint_words

    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES_DIR, "box_lift.blend"))
    scene = bpy.context.scene
    rig = rig_mapping.read_rig(scene.objects["Humanoid"], scene)
    words = half_joint_words.words_for_rig(rig)
    fore = next(b for b in rig.bones if b.name == "DEF-forearm.L")
    axis, (plus, minus) = next(
        (a, p) for a, p in zip(fore.axis_labels, fore.actions, strict=True)
        if "elbow_flexion" in p
    )  # fmt: skip
    side = "+" if plus == "elbow_flexion" else "-"
    assert fore.side == "L"
    assert words[("DEF-forearm.L", axis, side)] == "L elbow flexors"
    assert half_joint_words.muscle_group("ankle_plantarflexion") == "ankle plantarflexors"
    assert half_joint_words.muscle_group("generic") is None


def test_render_ctrl_c_ends_with_one_line_and_leaves_no_frames(tmp_path):
    scene_path = _fake_baked_file(tmp_path)
    out = tmp_path / "review"
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    proc = subprocess.Popen(
        [_python(), CLI, "render", scene_path, "--out", str(out), "--frames", "1:300",
         "--resolution", "64x36", "--no-mp4"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group: Ctrl-C reaches launcher and Blender
    )  # fmt: skip
    for line in proc.stdout:
        if "12/300 frames" in line:  # rendering
            break
    os.killpg(proc.pid, signal.SIGINT)
    rest, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = [line for line in err.splitlines() if line.startswith("halfjoint ")]
    assert len(lines) == 1 and "interrupted: nothing written" in lines[0], err
    assert "Traceback" not in err
    assert not glob.glob(str(out / "frames" / "*.png")), "frames of an interrupted run"
    assert not glob.glob(str(out / ".halfjoint-render-*")), "scratch folder left behind"
