"""The add-on side of motion analysis: the Analyse Animation operator (synchronous in
--background), the support override by keys, the sidebar's contacts and the viewport marks."""

import bpy
import numpy as np
import pytest

CLIP = "/usr/share/assimp/models/BVH/01_01.bvh"


def _clip(tmp_path, first=0, n=360):
    """Rows first..first+n of CMU 01_01 (it stands there, then jumps forward)."""
    with open(CLIP) as fh:
        lines = fh.read().splitlines()
    i = lines.index("MOTION")
    rows = lines[i + 3 + first : i + 3 + first + n]
    path = str(tmp_path / "clip.bvh")
    with open(path, "w") as fh:
        fh.write("\n".join(lines[: i + 1] + [f"Frames: {n}", "Frame Time: .0083333"] + rows) + "\n")
    from halfjoint_fatigue import motion_import

    obj, info = motion_import.load_clip(path)
    bpy.context.view_layer.objects.active = obj
    return obj


def _pose(obj):
    return [
        (
            pb.name,
            tuple(pb.location),
            tuple(pb.rotation_euler),
            tuple(pb.rotation_quaternion),
            tuple(pb.scale),
        )
        for pb in obj.pose.bones
    ]


def test_operator_analyses_the_active_armature_without_changing_it(tmp_path):
    from halfjoint_fatigue import analysis, analysis_operator

    obj = _clip(tmp_path)
    scene = bpy.context.scene
    scene.frame_set(100)
    before = _pose(obj)
    assert bpy.ops.halfjoint.analyse_animation() == {"FINISHED"}
    res = analysis.last_results[obj.name]
    assert res.frames == list(range(scene.frame_start, scene.frame_end + 1))
    assert len(res.phases) == scene.frame_end - scene.frame_start + 1
    assert analysis_operator.last_jobs[obj.name].n_done == len(res.frames)
    assert _pose(obj) == before and scene.frame_current == 100


def test_operator_names_an_armature_without_action():
    arm = bpy.data.armatures.new("Still")
    obj = bpy.data.objects.new("Still", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    with pytest.raises(RuntimeError, match="'Still' has no action"):
        bpy.ops.halfjoint.analyse_animation()


def _key_support(obj, bone, values_by_frame):
    pb = obj.pose.bones[bone]
    pb["halfjoint_support"] = 0
    for f, v in values_by_frame:
        pb["halfjoint_support"] = v
        pb.keyframe_insert('["halfjoint_support"]', frame=f)


def test_keyed_support_overrides_the_detection(tmp_path):
    from halfjoint_fatigue import analysis

    obj = _clip(tmp_path)
    scene = bpy.context.scene
    job = analysis.AnalysisJob(scene, obj, 1, 300, 1)
    job.run(report=None)
    detected_left = job.result.touching[("L", "heel")] | job.result.touching[("L", "ball")]
    assert detected_left[20:200].all()  # standing at the start of the clip
    # The user says: the left foot is up from frame 100 to 150 (constant keys).
    _key_support(obj, "LeftFoot", [(1, 1), (100, 0), (151, 1)])
    from halfjoint_fatigue import compat

    for fc in compat.all_fcurves(obj.animation_data.action):
        if "halfjoint_support" in fc.data_path:
            for kp in fc.keyframe_points:
                kp.interpolation = "CONSTANT"
    job = analysis.AnalysisJob(scene, obj, 1, 300, 1)
    job.run(report=None)
    left = job.result.touching[("L", "heel")] | job.result.touching[("L", "ball")]
    frames = np.array(job.result.frames)
    assert not left[(frames >= 100) & (frames < 151)].any()
    assert left[(frames < 100) | (frames >= 151)].all()
    assert job.result.overridden == {"L": "keyed", "R": ""}
    # Single support on the right while the left is lifted: the right foot takes it all.
    phases = np.array(job.result.phases)
    assert set(phases[(frames >= 100) & (frames < 151)]) <= {"single_R", "flight"}


def test_viewport_marks_sit_under_the_feet_in_contact(tmp_path):
    from halfjoint_fatigue import analysis, contacts_overlay

    obj = _clip(tmp_path)
    scene = bpy.context.scene
    res = analysis.AnalysisJob(scene, obj, 1, 360, 1).run(report=None)
    standing = next(f for f, p in zip(res.frames, res.phases, strict=True) if p == "double")
    scene.frame_set(standing)
    marks = contacts_overlay.marks(scene)
    assert 2 <= len(marks) <= 4
    for centre, _r in marks:
        # Each mark is on a foot point: within a few cm of the floor the clip stands on.
        assert abs(centre[2] - res.floor_z) < 0.08
    feet = [np.array(obj.matrix_world @ obj.pose.bones[n].head) for n in ("LeftFoot", "RightFoot")]
    for centre, _r in marks:
        assert min(np.linalg.norm(centre[:2] - f[:2]) for f in feet) < 0.25
    flights = [f for f, p in zip(res.frames, res.phases, strict=True) if p == "flight" and f > 10]
    if flights:
        scene.frame_set(flights[len(flights) // 2])
        assert contacts_overlay.marks(scene) == []
    lines = contacts_overlay.ring_lines(np.zeros(3), 0.1)
    assert len(lines) == 2 * contacts_overlay.RING_SEGMENTS
    assert max(abs(np.linalg.norm(p[:2]) - 0.1) for p in lines) < 1e-9


def test_panel_is_registered():
    assert hasattr(bpy.types, "HALFJOINT_PT_contacts")
    assert hasattr(bpy.types, "HALFJOINT_OT_analyse_animation")


def test_fast_bvh_keys_are_blenders_importer_keys(tmp_path):
    # motion_import keys the motion itself (the importer's per-key loop is slow); the keys
    # must be the importer's own: same curves, values to float32 round-off, same rest.
    from halfjoint_fatigue import compat, motion_import

    def keys(o):
        out = {}
        for fc in compat.all_fcurves(o.animation_data.action):
            co = np.empty(2 * len(fc.keyframe_points))
            fc.keyframe_points.foreach_get("co", co)
            out[(fc.data_path, fc.array_index)] = co
        return out

    with open(CLIP) as fh:
        lines = fh.read().splitlines()
    i = lines.index("MOTION")
    path = str(tmp_path / "clip.bvh")
    with open(path, "w") as fh:
        rows = lines[i + 3 + 500 : i + 3 + 800]  # a jump: large and fast rotations
        fh.write("\n".join(lines[: i + 1] + ["Frames: 300", "Frame Time: .0083333"] + rows) + "\n")
    slow, _ = motion_import.load_clip(path, fast_bvh=False)
    a = keys(slow)
    rest = {b.name: np.array(b.matrix_local) for b in slow.data.bones}
    fast, _ = motion_import.load_clip(path, fast_bvh=True)
    b = keys(fast)
    assert set(a) == set(b) and len(a) == 96
    assert max(np.abs(a[k] - b[k]).max() for k in a) < 1e-5
    assert (
        max(np.abs(rest[n] - np.array(fast.data.bones[n].matrix_local)).max() for n in rest) == 0.0
    )
