"""scripts/halfjoint analyze on real mocap (CMU clips of Debian's assimp-testmodels).

Checked against things we did not make: the clips' own foot heights from an independent
BVH reader (bvh_reference.py), the file's Frame Time, anthropometric totals. Frame subsets
keep the runs short; the CLI runs are shared by the tests through a module cache.
"""

import csv
import hashlib
import json
import os
import subprocess

import bpy
import numpy as np
import pytest
from bvh_reference import Bvh

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.path.join(ROOT, "scripts", "halfjoint")
BVH_DIR = "/usr/share/assimp/models/BVH"
CLIP_01 = os.path.join(BVH_DIR, "01_01.bvh")
CLIP_03 = os.path.join(BVH_DIR, "01_03.bvh")
CMU_UNIT = 0.0254 / 0.45  # m per unit of CMU's ASF-converted BVH (ASF "length 0.45")
RUNS = {
    "01_01": (CLIP_01, "1:900", 1),  # stands, then forward jumps
    "01_03": (CLIP_03, "1:1200", 2),  # every other frame: --step
}
_cache: dict = {}


def _cli(*args):
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    return subprocess.run(
        ["/usr/bin/python3", CLI, *args], capture_output=True, text=True, env=env, timeout=900
    )


def _sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _run(key, tmp_path_factory):
    if key not in _cache:
        clip, frames, step = RUNS[key]
        out = str(tmp_path_factory.mktemp(key) / "out")
        before = _sha(clip)
        r = _cli("analyze", clip, "--out", out, "--frames", frames, "--step", str(step))
        assert r.returncode == 0, r.stderr + r.stdout
        assert _sha(clip) == before  # the clip is only read
        with open(os.path.join(out, "summary.json")) as fh:
            summary = json.load(fh)
        with open(os.path.join(out, "contacts.csv")) as fh:
            contacts = list(csv.DictReader(fh))
        with open(os.path.join(out, "fatigue.csv")) as fh:
            fatigue = list(csv.DictReader(fh))
        _cache[key] = (out, summary, contacts, fatigue, r.stdout)
    return _cache[key]


@pytest.fixture(scope="module")
def run01(tmp_path_factory):
    return _run("01_01", tmp_path_factory)


@pytest.fixture(scope="module")
def run03(tmp_path_factory):
    return _run("01_03", tmp_path_factory)


def test_reports_are_all_there(run01):
    out, summary, contacts, fatigue, _ = run01
    for name in ("fatigue.csv", "summary.json", "fatigue.png", "contacts.csv"):
        assert os.path.getsize(os.path.join(out, name)) > 0, name
    assert summary["n_frames"] == 900 == len(contacts)
    assert summary["clip"]["unit"].startswith("CMU ASF unit")
    assert summary["clip"]["metres_per_unit"] == pytest.approx(CMU_UNIT)
    assert not [n for n in os.listdir(os.path.dirname(out)) if ".tmp-" in n]


@pytest.mark.parametrize("key", ["01_01", "01_03"])
def test_time_follows_the_clips_120_hz(key, tmp_path_factory):
    _, summary, contacts, fatigue, _ = _run(key, tmp_path_factory)
    step = RUNS[key][2]
    frame_time = Bvh(RUNS[key][0]).frame_time  # .0083333 s in the file
    t = np.array([float(r["time_s"]) for r in contacts])
    frames = np.array([int(r["frame"]) for r in contacts])
    # Blender frame f holds the file's frame f - 1 (0-based): the clip's time (f-1) dt.
    assert t == pytest.approx((frames - 1) * frame_time, abs=2e-6)
    assert np.diff(frames) == pytest.approx(step)
    assert summary["settings"]["dt_s"] == pytest.approx(step * frame_time, rel=1e-5)
    assert summary["settings"]["fps"] == pytest.approx(120.0, abs=1e-3)
    t_csv = sorted({float(r["time_s"]) for r in fatigue})  # the bake's 6 digits
    assert t_csv == pytest.approx(sorted(set(t.tolist())), rel=1e-5, abs=1e-9)


@pytest.mark.parametrize("key", ["01_01", "01_03"])
def test_contacts_where_the_clips_feet_are_down(key, tmp_path_factory):
    _, summary, contacts, _, _ = _run(key, tmp_path_factory)
    bvh = Bvh(RUNS[key][0])
    frames = np.array([int(r["frame"]) for r in contacts])
    ref = bvh.positions(frames - 1)  # BVH is Y up; Blender's import puts Y on +Z
    dt = bvh.frame_time * RUNS[key][2]
    for side, foot, toe in (
        ("left", "LeftFoot", "LeftToeBase"),
        ("right", "RightFoot", "RightToeBase"),
    ):
        heel_ref = ref[foot] * CMU_UNIT
        ball_ref = ref[toe] * CMU_UNIT
        # The analysis's foot points are the clip's own joints (to 0.5 mm).
        heel_z = np.array([float(r[f"{side}_heel_z_m"]) for r in contacts])
        ball_z = np.array([float(r[f"{side}_ball_z_m"]) for r in contacts])
        assert heel_z == pytest.approx(heel_ref[:, 1], abs=5e-4)
        assert ball_z == pytest.approx(ball_ref[:, 1], abs=5e-4)
        # Independent truth: a foot is down when a point is within 3 cm of the lowest
        # heights the clip reaches and moves < 0.2 m/s; up when both are > 12 cm above.
        got = np.array([r[f"{side}_contact"] == "1" for r in contacts])
        down = np.zeros(len(frames), dtype=bool)
        up = np.ones(len(frames), dtype=bool)
        for p in (heel_ref, ball_ref):
            h = p[:, 1] - np.percentile(p[:, 1], 2)
            v = np.linalg.norm(np.gradient(p, dt, axis=0), axis=1)
            down |= (h < 0.03) & (v < 0.2)
            up &= h > 0.12
        assert down.sum() > 50, "the clip stands somewhere in the range"
        assert got[down].mean() > 0.9, side
        assert not got[up].any(), side


def test_flight_frames_are_reported_and_carry_no_static_load(run01):
    _, summary, contacts, fatigue, _ = run01
    phases = [r["support"] for r in contacts]
    counts = summary["contacts"]["frames_by_support"]
    kinds = ("double", "single_L", "single_R", "flight", "unsupported")
    assert counts == {p: phases.count(p) for p in kinds}
    assert summary["flight_frames"] == phases.count("flight")
    assert summary["contacts"]["per_frame"] == phases
    # A free-falling body: gravity loads no joint (the static torques are zero).
    flight = {int(r["frame"]) for r in contacts if r["support"] == "flight"}
    rows = [r for r in fatigue if int(r["frame"]) in flight]
    assert all(abs(float(r["torque_nm"])) < 1e-9 for r in rows)
    first_down = next(r["frame"] for r in contacts if r["support"] == "double")
    standing = [r for r in fatigue if r["frame"] == first_down]
    assert max(abs(float(r["torque_nm"])) for r in standing) > 5.0


def test_01_01_jumps_leave_the_floor(run01):
    # CMU 01_01 is "playground - forward jumps": the reference heights show both feet off
    # the floor together; the analysis must call those frames flight.
    _, _, contacts, _, _ = run01
    bvh = Bvh(CLIP_01)
    frames = np.array([int(r["frame"]) for r in contacts])
    ref = bvh.positions(frames - 1)
    lowest = {}
    for j in ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"):
        y = ref[j][:, 1] * CMU_UNIT
        lowest[j] = y - np.percentile(y, 2)
    airborne = np.all([lowest[j] > 0.10 for j in lowest], axis=0)
    phases = np.array([r["support"] for r in contacts])
    if airborne.any():
        assert (phases[airborne] == "flight").all()
    else:
        assert "flight" not in phases


def test_every_segment_has_mass(run01):
    _, summary, _, _, _ = run01
    s = summary["settings"]
    assert s["unmapped_bones"] == []
    assert s["missing_segments"] == []
    total = sum(s["segment_masses_kg"].values())
    assert total == pytest.approx(s["body_mass_kg"], rel=0.01)


def test_standing_frames_load_the_plantarflexors(run01):
    # Standing loads the plantarflexors (~10 % of their strength), not the
    # dorsiflexors. The most loaded ankle half-joint at the standing frames must be one.
    _, summary, contacts, fatigue, _ = run01
    standing = {r["frame"] for r in contacts[:120] if r["support"] == "double"}
    assert len(standing) > 60
    actions = summary["settings"]["strength_actions"]
    ankle = {}
    for r in fatigue:
        if r["frame"] in standing and r["bone"] in ("LeftFoot", "RightFoot"):
            key = f"{r['bone']}:{r['dof']}{r['side']}"
            ankle.setdefault(key, []).append(float(r["normalized_torque"]))
    for bone in ("LeftFoot", "RightFoot"):
        med = {k: np.median(v) for k, v in ankle.items() if k.startswith(bone)}
        top = max(med, key=med.get)
        assert actions[top] == "ankle_plantarflexion", (top, actions[top], med[top])
        assert 0.02 < med[top] < 0.4


def test_analysis_leaves_every_pose_channel_bit_identical():
    from halfjoint_fatigue import analysis, motion_import

    obj, info = motion_import.load_clip(CLIP_01)
    scene = bpy.context.scene
    scene.frame_set(37)

    def snapshot():
        chans = []
        for pb in obj.pose.bones:
            for attr in (
                "location",
                "rotation_quaternion",
                "rotation_euler",
                "rotation_axis_angle",
                "scale",
            ):
                chans.append(
                    (pb.name, attr, np.array(getattr(pb, attr), dtype=np.float32).tobytes())
                )
        keys = []
        from halfjoint_fatigue import compat

        for fc in compat.all_fcurves(obj.animation_data.action):
            co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
            fc.keyframe_points.foreach_get("co", co)
            keys.append((fc.data_path, fc.array_index, co.tobytes()))
        return (
            chans,
            keys,
            scene.frame_current,
            obj.rotation_mode,
            tuple(map(tuple, obj.matrix_world)),
        )

    before = snapshot()
    job = analysis.AnalysisJob(scene, obj, 1, 240, 1, fps=info.fps)
    job.run(report=None)
    assert job.n_done == 240 and job.half_joint_series("fatigue").shape[0] == 240
    assert snapshot() == before


def test_pose_reader_matches_blenders_own_pose():
    # The F-curve reader and the model's forward kinematics against frame_set + pb.head.
    from halfjoint_fatigue import analysis, motion_import

    obj, info = motion_import.load_clip(CLIP_01)
    scene = bpy.context.scene
    job = analysis.AnalysisJob(scene, obj, 1, 900, 1, fps=info.fps)
    job.start()
    for f in (1, 300, 655, 900):
        scene.frame_set(f)
        k = f - 1
        for foot in job.feet:
            pb = obj.pose.bones[foot.name]
            want = np.array(obj.matrix_world @ pb.head)
            got = job.foot_points[(foot.side, "heel")][k]
            assert got == pytest.approx(want, abs=1e-4), (foot.name, f)


# ------------------------------------------------------------------------- bad input


def _bad(tmp_path, clip, *extra, message):
    out = os.path.join(tmp_path, "out")
    before = _sha(clip) if os.path.isfile(clip) else None
    r = _cli("analyze", clip, "--out", out, *extra)
    assert r.returncode != 0, r.stdout
    assert message in r.stderr, r.stderr
    assert not os.path.exists(out)
    assert not [n for n in os.listdir(tmp_path) if ".tmp-" in n]
    if before is not None:
        assert _sha(clip) == before
    return r


def _write(path, text):
    with open(path, "w") as fh:
        fh.write(text)
    return str(path)


def _short_bvh(tmp_path, n=40, edit=None):
    """The first n frames of CMU 01_01, optionally with a value replaced."""
    with open(CLIP_01) as fh:
        lines = fh.read().splitlines()
    i = lines.index("MOTION")
    head = lines[: i + 1]
    rows = lines[i + 3 : i + 3 + n]
    if edit:
        rows = edit(rows)
    text = "\n".join(head + [f"Frames: {n}", "Frame Time: .0083333"] + rows) + "\n"
    return _write(tmp_path / "short.bvh", text)


def test_a_file_that_is_not_motion(tmp_path):
    clip = _write(tmp_path / "notes.bvh", "these are my notes\n1 2 3\n")
    _bad(tmp_path, clip, message="not a BVH file")


def test_a_clip_with_nans(tmp_path):
    def edit(rows):
        vals = rows[20].split()
        vals[40] = "nan"
        rows[20] = " ".join(vals)
        return rows

    clip = _short_bvh(tmp_path, edit=edit)
    _bad(tmp_path, clip, message="is not a number at frame 21")


def test_a_clip_with_zero_length_bones(tmp_path):
    text = (
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Yrotation Xrotation\n JOINT Leg\n {\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation "
        "Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 0 0\n  }\n }\n}\nMOTION\nFrames: 3\n"
        "Frame Time: 0.01\n" + "0 0 0 0 0 0 0 0 0\n" * 3
    )
    _bad(tmp_path, _write(tmp_path / "zero.bvh", text), message="zero-length bones")


def test_a_clip_with_no_humanoid(tmp_path):
    # A 1.6 m three-link chain (a pole): motion, but no feet.
    text = (
        "HIERARCHY\nROOT Base\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Yrotation Xrotation\n JOINT Mid\n {\n  OFFSET 0 80 0\n  CHANNELS 3 Zrotation "
        "Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 80 0\n  }\n }\n}\nMOTION\nFrames: 30\n"
        "Frame Time: 0.01\n" + "".join(f"0 0 0 {i} 0 0 0 0 {i}\n" for i in range(30))
    )
    _bad(tmp_path, _write(tmp_path / "pole.bvh", text), message="no humanoid")


def test_an_armature_with_no_action(tmp_path):
    arm = bpy.data.armatures.new("Rig")
    obj = bpy.data.objects.new("Rig", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    b = arm.edit_bones.new("Bone")
    b.tail = (0, 0, 1)
    bpy.ops.object.mode_set(mode="OBJECT")
    path = str(tmp_path / "still.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    _bad(tmp_path, path, message="'Rig' has no action")


def test_an_unwritable_out(tmp_path):
    clip = _short_bvh(tmp_path)
    r = _cli("analyze", clip, "--out", "/proc/halfjoint_out")
    assert r.returncode != 0
    assert "cannot write in '/proc'" in r.stderr, r.stderr
    blocker = _write(tmp_path / "a_file", "x")
    r = _cli("analyze", clip, "--out", blocker)
    assert r.returncode != 0 and "is not a folder" in r.stderr, r.stderr


def test_an_existing_out_is_replaced_whole(tmp_path):
    clip = _short_bvh(tmp_path, n=60)
    out = tmp_path / "out"
    out.mkdir()
    _write(out / "stale.txt", "old")
    r = _cli("analyze", clip, "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(out)) == ["contacts.csv", "fatigue.csv", "fatigue.png", "summary.json"]


def test_video_review_is_short_and_complete(tmp_path):
    out = str(tmp_path / "out")
    r = _cli(
        "analyze", CLIP_01, "--out", out, "--frames", "200:420", "--video", "--video-seconds", "1"
    )
    assert r.returncode == 0, r.stderr
    names = sorted(os.listdir(out))
    assert names == [
        "contacts.csv",
        "fatigue.csv",
        "fatigue.png",
        "review.mp4",
        "review.png",
        "summary.json",
    ]
    with open(os.path.join(out, "review.mp4"), "rb") as fh:
        head = fh.read(12)
    assert head[4:8] == b"ftyp"  # an MP4 container
    assert os.path.getsize(os.path.join(out, "review.mp4")) > 2000


def _contacts_of(out):
    with open(os.path.join(out, "contacts.csv")) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("kind", ["blend", "fbx"])
def test_blend_and_fbx_of_the_clip_give_the_same_contacts(kind, tmp_path):
    # The clip saved as a .blend, and exported by Blender's FBX exporter: the same motion
    # through the other importers must give the same foot heights and contacts.
    from halfjoint_fatigue import motion_import

    clip = _short_bvh(tmp_path, n=480)
    ref_out = str(tmp_path / "ref")
    r = _cli("analyze", clip, "--out", ref_out)
    assert r.returncode == 0, r.stderr
    obj, _ = motion_import.load_clip(clip)
    path = str(tmp_path / f"clip.{kind}")
    if kind == "blend":
        bpy.ops.wm.save_as_mainfile(filepath=path)
    else:
        bpy.ops.export_scene.fbx(filepath=path, object_types={"ARMATURE"}, bake_anim=True,
                                 add_leaf_bones=False, bake_anim_use_all_actions=False,
                                 bake_anim_use_nla_strips=False)  # fmt: skip
    out = str(tmp_path / "out")
    r = _cli("analyze", path, "--out", out)
    assert r.returncode == 0, r.stderr
    ref, got = _contacts_of(ref_out), _contacts_of(out)
    n = min(len(ref), len(got))
    assert n >= 470
    for col in ("left_heel_z_m", "left_ball_z_m", "right_heel_z_m", "right_ball_z_m"):
        a = np.array([float(x[col]) for x in ref[:n]])
        b = np.array([float(x[col]) for x in got[:n]])
        assert np.abs(a - b).max() < 0.01, col
    same = np.mean([x["support"] == y["support"] for x, y in zip(ref[:n], got[:n], strict=True)])
    assert same > 0.95


def test_population_options_reach_the_model(tmp_path):
    clip = _short_bvh(tmp_path, n=60)
    out = str(tmp_path / "out")
    r = _cli(
        "analyze", clip, "--out", out, "--body-mass", "60", "--sex", "female", "--percentile", "25"
    )
    assert r.returncode == 0, r.stderr
    with open(os.path.join(out, "summary.json")) as fh:
        s = json.load(fh)["settings"]
    assert (s["body_mass_kg"], s["sex"], s["percentile"]) == (60.0, "female", 25.0)
    # Mass fractions of the body (Dempster/de Leva): the mapped segments carry at most it.
    assert 0.8 * 60 < sum(s["segment_masses_kg"].values()) <= 60.0 + 1e-6


def test_bad_options_are_named(tmp_path):
    clip = _short_bvh(tmp_path, n=60)
    out = str(tmp_path / "out")
    for args, message in (
        (("--step", "0"), "--step must be >= 1"),
        (("--frames", "10:5"), "the end comes before the start"),
        (("--frames", "1:999"), "outside the clip's frames 1:60"),
        (("--body-mass", "-3"), "--body-mass must be positive"),
    ):
        r = _cli("analyze", clip, "--out", out, *args)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
        assert not os.path.exists(out)
    r = _cli("analyze", str(tmp_path / "missing.bvh"), "--out", out)
    assert r.returncode == 2 and "no such readable file" in r.stderr
    r = _cli("analyze", _write(tmp_path / "clip.txt", "x"), "--out", out)
    assert r.returncode == 2 and "unknown clip type '.txt'" in r.stderr


def test_01_01_jumps_fall_at_g(run01):
    # The clip's own physics: in each jump the centre of mass falls on a parabola whose
    # acceleration is g. That checks the length unit (cm would give g / 1.78) and the
    # clip's time (120 Hz) together; such runs are flight, no foot down and free fall.
    _, summary, _, _, _ = run01
    jumps = [r for r in summary["contacts"]["airborne_runs"] if r["duration_s"] > 0.2]
    assert len(jumps) >= 3
    for r in jumps:
        assert r["kind"] == "flight"
        assert r["g_fit"] == pytest.approx(9.81, rel=0.1), r


def test_01_03_hanging_is_not_flight(run03):
    # CMU 01_03 climbs and hangs on playground bars: seconds without a foot down, the centre
    # of mass not falling. That is "unsupported" (held by something else), computed with
    # gravity (held at the root), not a free fall with zero torque.
    _, summary, contacts, fatigue, _ = run03
    long_runs = [r for r in summary["contacts"]["airborne_runs"] if r["duration_s"] > 1.2]
    assert long_runs, "the range holds a hang"
    assert all(r["kind"] == "unsupported" and abs(r["g_fit"]) < 2.0 for r in long_runs)
    hang = {r["frame"] for r in contacts if r["support"] == "unsupported"}
    assert summary["contacts"]["unsupported_frames"] == len(hang) > 100
    loaded = [abs(float(r["torque_nm"])) for r in fatigue if r["frame"] in hang]
    assert max(loaded) > 5.0
