"""``scripts/halfjoint analyze --dynamics`` end to end (docs/DYNAMICS.md 6).

Physics, not labels:
- a clip held still: the dynamic torques are the static ones (q-dot = q-ddot = 0);
- a forearm swung at a constant angular acceleration alpha (everything else still): the
  elbow torque is the closed form of a rigid body about a fixed axis,
  tau = I_O alpha - a . sum_b m_b (r_b x g), to a tolerance derived from the
  differentiator's error on the float32 keys;
- CMU 01_01 (forward jumps): the vertical ground reaction integrates to the body's weight
  times the time (impulse = change of momentum, start and end standing still), peaks well
  above the weight at take-off and landing, and the dynamic leg torques differ from the
  static ones there;
- bad --dynamics-window values are named before any work.
"""

import csv
import json
import os
import subprocess

import bpy
import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.path.join(ROOT, "scripts", "halfjoint")
CLIP_01 = "/usr/share/assimp/models/BVH/01_01.bvh"
FLOAT32_EPS = float(np.finfo(np.float32).eps)


def _cli(*args):
    env = dict(os.environ)
    env.setdefault("HALFJOINT_BUILD", os.path.join(ROOT, "build"))
    return subprocess.run(
        ["/usr/bin/python3", CLI, *args], capture_output=True, text=True, env=env, timeout=900
    )


def _analyze(clip, out, *extra):
    r = _cli("analyze", clip, "--out", str(out), *extra)
    assert r.returncode == 0, r.stderr + r.stdout
    with open(os.path.join(out, "summary.json")) as fh:
        summary = json.load(fh)
    with open(os.path.join(out, "contacts.csv")) as fh:
        contacts = list(csv.DictReader(fh))
    with open(os.path.join(out, "fatigue.csv")) as fh:
        fatigue = list(csv.DictReader(fh))
    return summary, contacts, fatigue


def _dof_torques(fatigue, column="torque_nm"):
    """{(bone, dof): (frames,) muscle torque tau = tau(d+) - tau(d-)} from fatigue.csv."""
    out = {}
    for r in fatigue:
        v = float(r[column]) * (1.0 if r["side"] == "+" else -1.0)
        out.setdefault((r["bone"], r["dof"]), {}).setdefault(int(r["frame"]), 0.0)
        out[(r["bone"], r["dof"])][int(r["frame"])] += v
    return {k: np.array([v[f] for f in sorted(v)]) for k, v in out.items()}


def _half_joint_column(fatigue, column):
    return np.array([float(r[column]) for r in fatigue])


# --------------------------------------------------------------- synthetic clips (.blend)


def _held_clip(tmp_path, n_frames, swing=None):
    """CMU 01_01's first pose held for n_frames at 120 fps, saved as a .blend; with
    ``swing`` = (bone, axis letter, theta(t)), that bone's rotation channels are zeroed and
    the one about ``axis`` follows theta(t) (radians, t in s from the first frame): a
    rotation about a fixed axis through the bone's head, the rest of the body still."""
    from halfjoint_fatigue import compat, motion_import

    bpy.ops.wm.read_homefile(use_empty=True)
    obj, info = motion_import.load_clip(CLIP_01)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 120, 1.0
    first = info.frame_start
    frames = np.arange(first, first + n_frames, dtype=float)
    bone, axis, theta = swing if swing else (None, None, None)
    prefix = f'pose.bones["{bone}"].rotation_euler' if bone else None
    old = [
        (fc.data_path, fc.array_index, fc.evaluate(float(first)))
        for fc in compat.fcurves_read(obj.animation_data.action)
    ]
    action = compat.new_action("held", obj)  # a new action: the clip's keys are replaced
    for path, index, value in old:
        values = np.full(n_frames, value)
        if path == prefix:
            values = theta((frames - first) / 120.0) if "XYZ"[index] == axis else 0.0 * values
        fc = compat.new_fcurve(action, path, index)
        kp = fc.keyframe_points
        kp.add(n_frames)
        co = np.empty(2 * n_frames)
        co[0::2], co[1::2] = frames, values
        kp.foreach_set("co", co)
        kp.foreach_set("interpolation", np.ones(n_frames, dtype=np.int32))  # LINEAR
        fc.update()
    compat.assign_action(obj, action)
    if bone:
        pb = obj.pose.bones[bone]
        assert pb.rotation_mode not in ("QUATERNION", "AXIS_ANGLE")
    scene.frame_start, scene.frame_end = first, first + n_frames - 1
    path = str(tmp_path / "held.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return obj, path, first


def test_dynamics_equal_statics_on_a_clip_held_still(tmp_path):
    _, clip, first = _held_clip(tmp_path, 40)
    s_stat, c_stat, f_stat = _analyze(clip, tmp_path / "static")
    s_dyn, c_dyn, f_dyn = _analyze(clip, tmp_path / "dynamic", "--dynamics")
    assert [r["support"] for r in c_dyn] == [r["support"] for r in c_stat]
    assert {r["support"] for r in c_dyn} == {"double"}  # standing on both feet
    tau_s, tau_d = _half_joint_column(f_stat, "torque_nm"), _half_joint_column(f_dyn, "torque_nm")
    assert tau_s.max() > 10.0  # standing loads the legs
    # RNEA with q-dot = q-ddot = 0 is the statics to round-off (DYNAMICS.md 2); the CSV
    # keeps 9 digits.
    assert tau_d == pytest.approx(tau_s, rel=1e-7, abs=1e-7 * tau_s.max())
    fat_s, fat_d = _half_joint_column(f_stat, "fatigue"), _half_joint_column(f_dyn, "fatigue")
    assert fat_d == pytest.approx(fat_s, rel=1e-6, abs=1e-12)
    assert fat_s.max() > 0.0
    dyn = s_dyn["settings"]["dynamics"]
    assert dyn["window_frames"] == 13  # the odd frame count nearest 0.1 s at 120 Hz
    # Still: the floor carries the weight, and nothing else.
    fz = np.array([float(r["ground_fz_n"]) for r in c_dyn])
    assert fz == pytest.approx(dyn["body_weight_n"], rel=1e-6)
    share = np.array([[float(r["left_share"]), float(r["right_share"])] for r in c_dyn])
    assert share.sum(axis=1) == pytest.approx(1.0, abs=1e-9)
    assert "ground_fz_n" not in c_stat[0] and "dynamics" not in s_stat["settings"]


def _smoothing_gain(window, dt):
    """sum |c_i| of the Savitzky-Golay second-derivative kernel (per s^2): the largest
    error of q-ddot per unit error of the samples, over all the fits (ends included)."""
    import halfjoint

    n = 2 * window + 1
    gain = 0.0
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        gain = max(
            gain,
            float(np.abs(halfjoint.smooth_derivatives(e, dt, window, 3)["acceleration"]).max()),
        )
    return gain * n  # every sample at its largest weight: a bound on sum |c|


def test_forearm_swing_matches_the_closed_form(tmp_path):
    """LeftForeArm turned about one of its rotation channels' axes at alpha = 12 rad/s^2
    from rest (theta = alpha t^2 / 2, 0.5 s, 61 frames), the body still on both feet."""
    from halfjoint_fatigue import analysis, rig_mapping, simulation_builder

    alpha, n = 12.0, 61
    bone = "LeftForeArm"
    obj, _, _ = _held_clip(tmp_path, n)  # to choose the axis from the rig
    scene = bpy.context.scene
    scene.frame_set(scene.frame_start)
    pb = obj.pose.bones[bone]
    rest = np.array(pb.matrix.to_3x3(), dtype=float)  # channel axes, armature space
    u = np.array(pb.tail - pb.head, dtype=float)
    u /= np.linalg.norm(u)
    # The channel axis most across the forearm (the arm hangs: it swings against gravity).
    axis = min("XYZ", key=lambda a: abs(rest[:, "XYZ".index(a)] @ u))
    # A rotation about a bone's own channel axis leaves that axis fixed: c is the swing's
    # axis at every frame (the rest of the body is still).
    c = rest[:, "XYZ".index(axis)] / np.linalg.norm(rest[:, "XYZ".index(axis)])
    obj, clip, first = _held_clip(tmp_path, n, swing=(bone, axis, lambda t: 0.5 * alpha * t * t))
    summary, contacts, fatigue = _analyze(clip, tmp_path / "swing", "--dynamics")
    _, _, fatigue_static = _analyze(clip, tmp_path / "swing_static")
    assert {r["support"] for r in contacts} == {"double"}

    # Closed form, from the rig's inputs (masses, centres of mass, rest geometry; default
    # slender-rod inertia m L^2 / 12 across each bone, DYNAMICS.md 1) and the pose of
    # every frame by forward kinematics: a rigid subtree about a fixed axis c through the
    # elbow o, tau = alpha sum_b [m_b L_b^2 / 12 (1 - (c.u_b)^2) + m_b (|r_b|^2 - (c.r_b)^2)]
    # - c . sum_b m_b (r_b x g), r_b = c_b - o (the gyroscopic c.(w x I w) is 0 for w || c).
    # The model's dofs are the joint's anatomical axes a_i (through the same origin), whose
    # torques are tau_i = a_i . M: the joint moment M = A^-T tau, and c . M is compared.
    rig = rig_mapping.read_rig(obj, bpy.context.scene, 75.0, "male")
    hj = __import__("halfjoint")
    sk = simulation_builder.build_skeleton(hj, rig)
    q_all = analysis.PoseSampler(obj, rig).angles(list(range(first, first + n)))
    idx = next(i for i, x in enumerate(rig.bones) if x.name == bone)
    sub = [idx]
    for i, x in enumerate(rig.bones):
        if x.parent in sub:
            sub.append(i)
    labels = rig.bones[idx].axis_labels
    dofs = [rig.dof_labels.index((bone, a)) for a in labels]
    dyn_t, stat_t = _dof_torques(fatigue), _dof_torques(fatigue_static)
    tau_dyn = np.stack([dyn_t[(bone, a)] for a in labels], axis=1)
    tau_stat = np.stack([stat_t[(bone, a)] for a in labels], axis=1)
    g = np.asarray(rig_mapping.gravity(obj), dtype=float)
    want, got, static = np.zeros(n), np.zeros(n), np.zeros(n)
    inertia, cond = 0.0, 1.0
    for k in range(n):
        sk.set_angles(q_all[k])
        axes, origins = sk.dof_axes(), sk.dof_origins()
        A = np.stack([axes[d] for d in dofs], axis=1)
        o = origins[dofs[0]]
        cond = max(cond, float(np.linalg.cond(A)))
        got[k] = c @ np.linalg.solve(A.T, tau_dyn[k])
        static[k] = c @ np.linalg.solve(A.T, tau_stat[k])
        heads, tails, coms = sk.heads(), sk.tails(), sk.centers_of_mass()
        inertia = 0.0
        grav = np.zeros(3)
        for i in sub:
            m = rig.bones[i].mass
            seg = tails[i] - heads[i]
            L = np.linalg.norm(seg)
            r = coms[i] - o
            inertia += m * L * L / 12.0 * (1.0 - (c @ seg / L) ** 2) + m * (r @ r - (c @ r) ** 2)
            grav += m * np.cross(r, g)
        want[k] = inertia * alpha - c @ grav
    gravity_part = want - inertia * alpha
    assert np.ptp(gravity_part) > 0.5  # the swing really works against gravity
    assert inertia * alpha > 0.1  # and the inertial part is not negligible

    # Tolerance: theta(t) is quadratic, which the cubic fit differentiates exactly (ends
    # included), so the error is the keys' float32 rounding (<= eps |theta|) times the
    # kernel's gain, times I_O; plus the CSV's 9 digits and the float32 rest geometry
    # (eps relative on every term).
    theta_max = 0.5 * alpha * ((n - 1) / 120.0) ** 2
    window = summary["settings"]["dynamics"]["window_frames"]
    alpha_err = _smoothing_gain(window, 1 / 120.0) * FLOAT32_EPS * theta_max
    # The moment's reconstruction from the dofs' torques scales errors by cond(A) at most.
    tol = cond * (inertia * alpha_err + 1e-6 * np.abs(want).max())
    assert np.abs(got - want).max() < tol, (np.abs(got - want).max(), tol)
    # The statics miss I alpha: the test can tell the two apart.
    assert np.abs(static - want).max() > 10 * tol
    assert static == pytest.approx(gravity_part, abs=tol + 1e-6 * np.abs(want).max())


# ---------------------------------------------------------------------- CMU 01_01 jumps


@pytest.fixture(scope="module")
def jumps(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("jumps")
    frames = "1:900"
    dyn = _analyze(CLIP_01, tmp / "dynamic", "--frames", frames, "--dynamics")
    stat = _analyze(CLIP_01, tmp / "static", "--frames", frames)
    return dyn, stat


def test_01_01_ground_reaction_carries_the_weight_over_the_jumps(jumps):
    (summary, contacts, _), _ = jumps
    dyn = summary["settings"]["dynamics"]
    weight = dyn["body_weight_n"]
    assert weight == pytest.approx(75.0 * 9.81, rel=0.01)
    fz = np.array([float(r["ground_fz_n"]) for r in contacts])
    phases = [r["support"] for r in contacts]
    assert "flight" in phases
    flight = np.array([p == "flight" for p in phases])
    assert np.all(fz[flight] == 0.0)  # no foot down: no ground reaction
    # Quiet stance before the first jump (frames 31-120): the floor carries the weight.
    assert fz[30:120].mean() == pytest.approx(weight, rel=0.02)
    # Impulse = change of momentum: from quiet stance (frame 31) to quiet stance (750)
    # over four jumps, the floor's vertical impulse is the weight times the time. Measured
    # 0.92-0.93 W T (any window): the frames at take-off and landing that the contact
    # detector calls flight (a foot moving while it still pushes) get no ground force,
    # though the centre of mass is not yet falling freely there; the centre of mass's own
    # momentum balance closes to 0.7 % (docs/DYNAMICS.md 5).
    dt = summary["settings"]["dt_s"]
    impulse = fz[30:750].sum() * dt
    assert 0.88 * weight * 720 * dt < impulse < 1.02 * weight * 720 * dt
    # Take-off and landing of a forward jump: well above body weight.
    assert fz.max() > 1.5 * weight


def test_01_01_dynamic_torques_differ_from_static_where_the_body_accelerates(jumps):
    (_, contacts, fat_d), (_, _, fat_s) = jumps
    tau_d, tau_s = _dof_torques(fat_d), _dof_torques(fat_s)
    fz = np.array([float(r["ground_fz_n"]) for r in contacts])
    phases = np.array([r["support"] for r in contacts])
    standing = phases != "flight"
    knees = [k for k in tau_d if k[0] in ("LeftLeg", "RightLeg")]
    assert knees
    # At the hardest push (largest floor force) the knees' torques differ from the
    # statics by more than half the statics' own size there (measured: ~1.3x).
    diff = sum(np.abs(tau_d[k] - tau_s[k]) for k in knees)
    size = sum(np.abs(tau_s[k]) for k in knees)
    peak = int(np.argmax(np.where(standing, fz, -np.inf)))
    assert diff[peak] > 0.5 * size[peak]
    # On the quiet stance the segments' accelerations average out (a bounded velocity):
    # the mean dynamic torques are the static ones (measured: 6 % of their size).
    quiet = slice(30, 120)
    mean_diff = sum(abs((tau_d[k] - tau_s[k])[quiet].mean()) for k in knees)
    mean_size = sum(np.abs(tau_s[k][quiet]).mean() for k in knees)
    assert mean_diff < 0.12 * mean_size


# --------------------------------------------------------------------------- bad input


def _short_bvh(tmp_path, n=40):
    with open(CLIP_01) as fh:
        lines = fh.read().splitlines()
    i = lines.index("MOTION")
    text = "\n".join(
        lines[: i + 1] + [f"Frames: {n}", "Frame Time: .0083333"] + lines[i + 3 : i + 3 + n]
    )
    path = tmp_path / "short.bvh"
    path.write_text(text + "\n")
    return str(path)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--dynamics", "--dynamics-window", "8"], "--dynamics-window 8 is even"),
        (["--dynamics", "--dynamics-window", "3"], "--dynamics-window 3 is too small"),
        (["--dynamics", "--dynamics-window", "41", "--frames", "1:40"], "longer than --frames"),
        (["--dynamics", "--dynamics-window", "61"], "longer than the 40 frames"),
        (["--dynamics-window", "9"], "--dynamics-window needs --dynamics"),
        (["--dynamics", "--dynamics-window", "x"], "invalid int value"),
    ],
)
def test_bad_dynamics_window_is_named_before_any_work(tmp_path, extra, message):
    clip = _short_bvh(tmp_path)
    out = tmp_path / "out"
    r = _cli("analyze", clip, "--out", str(out), *extra)
    assert r.returncode != 0
    assert message in r.stderr, r.stderr
    assert "analysing frames" not in r.stdout  # refused before the analysis
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if ".tmp-" in p]


def test_operator_dynamics_option(tmp_path):
    """The Analyse Animation operator's Dynamics option: the same numbers as the job, the
    pose untouched, a bad window reported and nothing analysed."""
    from halfjoint_fatigue import analysis, analysis_operator

    obj, _, first = _held_clip(
        tmp_path, 30, swing=("LeftForeArm", "X", lambda t: 0.5 * 12.0 * t * t)
    )
    bpy.context.view_layer.objects.active = obj
    before = [tuple(pb.rotation_euler) for pb in obj.pose.bones]
    assert bpy.ops.halfjoint.analyse_animation(dynamics=True, dynamics_window=7) == {"FINISHED"}
    job = analysis_operator.last_jobs[obj.name]
    assert job.dynamics and job.dynamics_window == 7
    assert job.record().arrays["torque"].shape == (30, job.rig.n_dofs * 2)
    assert [tuple(pb.rotation_euler) for pb in obj.pose.bones] == before
    with pytest.raises(RuntimeError, match="dynamics window 31 is longer than the 30"):
        bpy.ops.halfjoint.analyse_animation(dynamics=True, dynamics_window=31)
    with pytest.raises(analysis.AnalysisError, match="is even"):
        analysis.AnalysisJob(bpy.context.scene, obj, first, first + 29, dynamics=True,
                             dynamics_window=8)  # fmt: skip
