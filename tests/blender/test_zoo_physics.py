"""Physics, not labels, on a zoo of humanoid rigs.

Every rig of tests/blender/zoo.py is the same body (1.75 m, 75 kg man) in another naming,
structure, facing, up axis, unit, bone roll or rotation mode; each is put in the same
physical poses by turning body segments about the figure's own axes, and read through the
add-on (zoo_readout.py). The assertions state what the muscles must do, from statics and
de Leva's segment masses (shared/data/anthropometry.md), never what the add-on printed:

(a) one thigh raised forward 45 deg, standing on the other foot: the hip flexors hold the
    leg's weight moment; the knee extensors hold the shank; the stance hip's abductors hold
    the pelvis;
(b) leaning forward 10 deg at the ankles, both feet down: plantarflexors, hip and back
    extensors; not the dorsiflexors;
(c) 10 kg held in front, both arms raised forward 90 deg with the elbows straight, or (arms
    hanging at rest) the upper arms down and the elbows flexed 90 deg: shoulder and elbow
    flexors;
(d) one arm held out sideways: the shoulder abductors;
(e) 20 kg held 0.3 m to one side: knee and elbow ab/adduction carry torque that no muscle
    group drives ("passive", no fatigue); the two feet share the load without inventing
    free moments (MODEL.md section 2, load-aware split);

and the same pose gives the same moments and actions (<= 2 %) on every rig of the zoo.
Rigs built once per (convention, arms, variant) and read for all poses; the numbers are kept
in Python (the scene is emptied between tests).
"""

import math
import os
import re

import bpy
import numpy as np
import pytest
import zoo
import zoo_readout

CMU = "/usr/share/assimp/models/BVH/01_01.bvh"
BOXING = "/usr/share/assimp/models/BVH/Boxing_Toes.bvh"
MOMENT_TOL = 0.05  # model vs de Leva statics on the canonical landmarks (rig bone ends differ
# from de Leva's landmarks at the foot (heel) and in how the trunk is split)
SAME_TOL = 0.02  # the same body in another rig: the 2 %
READ_JOINTS = [
    (j, s) for j in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist") for s in zoo.SIDES
]

# --------------------------------------------------------------------------- the poses
GRIP = 0.5  # a held load sits half-way from the wrist to the knuckles


def _grip(truth, s):
    p = truth.points
    return p[f"wrist.{s}"] + GRIP * (p[f"knuckle.{s}"] - p[f"wrist.{s}"])


def _side_point(truth):
    """0.3 m to the figure's left of the midline, at hand height of the hanging arm."""
    to_data = np.linalg.inv(truth.data_to_world)
    left = to_data @ truth.left / truth.unit
    up = to_data @ truth.up / truth.unit
    return truth.points["mid_hip"] + 0.30 * left + (0.86 - 0.92) * up


def pose_table(arms):
    """pose -> (operations, supported feet, loads [(segment, point fn, kg)], fatigue steps)."""
    hold = [(f"hand.{s}", lambda t, s=s: _grip(t, s), 5.0) for s in zoo.SIDES]
    out = {
        "rest": ([], zoo.SIDES, [], 0),
        "raise_thigh": ([("rotate", "thigh.L", "left", -45.0)], ("R",), [], 0),
        "lean": (
            [
                ("rotate", "trunk", "left", 10.0),
                ("rotate", "foot.L", "left", -10.0),
                ("rotate", "foot.R", "left", -10.0),
            ],
            zoo.SIDES,
            [],
            0,
        ),
        "front_load": (
            [("aim", f"upper_arm.{s}", "forward", "minus_left") for s in zoo.SIDES],
            zoo.SIDES,
            hold,
            0,
        ),
    }
    if arms == "T":
        out["arm_out"] = ([], zoo.SIDES, [("hand.L", lambda t: _grip(t, "L"), 2.0)], 0)
    else:
        # elbows at 90 deg: upper arms hanging, forearms flexed to the horizontal, forward
        out["front_load_bent"] = (
            [("flex", f"forearm.{s}", 90.0) for s in zoo.SIDES],
            zoo.SIDES,
            hold,
            0,
        )
        out["arm_out"] = ([("rotate", "upper_arm.L", "forward", 90.0)], zoo.SIDES, [], 0)
        out["side_load"] = ([], zoo.SIDES, [("hand.L", _side_point, 20.0)], 12)
    return out


def _ops(truth, ops):
    """Axis names the figure understands: "minus_left" is the figure's right."""
    out = []
    for op in ops:
        op = list(op)
        for k, v in enumerate(op):
            if isinstance(v, str) and v == "minus_left":
                op[k] = -truth.left
        out.append(tuple(op))
    return out


# --------------------------------------------------------------------------- one rig, read once
_CACHE: dict = {}


class RigResult:
    def __init__(self):
        self.masses = {}
        self.total_mass = 0.0
        self.body_mass = zoo.BODY_MASS
        self.labels = {}  # bone -> (segment, actions)
        self.poses = {}  # pose -> {(joint, side) | "lumbar": JointReading}
        self.expected = {}  # pose -> {key: expected moment in figure axes}
        self.dirs = {}  # pose -> segment -> direction of its first bone, figure axes
        self.error = None


def _expected(truth, motion, pose, loads_rest):
    b = truth.body
    e = {}
    e[("hip", "L")] = b(zoo.expected_free_moment(truth, motion, "thigh.L"))
    e[("knee", "L")] = b(zoo.expected_free_moment(truth, motion, "shank.L"))
    for s in zoo.SIDES:
        e[("shoulder", s)] = b(
            zoo.expected_free_moment(truth, motion, f"upper_arm.{s}", loads_rest)
        )
        e[("elbow", s)] = b(zoo.expected_free_moment(truth, motion, f"forearm.{s}", loads_rest))
    e["ankles_sagittal"] = zoo.expected_ankles_sagittal(truth, motion, loads_rest)
    return e


def _directions(obj, truth):
    """Blender's own evaluated pose: unit head -> tail of each segment's first bone."""
    mw = np.array(obj.matrix_world)
    out = {}
    for seg in set(v for v in truth.bones.values() if v):
        pb = obj.pose.bones[truth.first_bone(seg, obj)]
        d = mw[:3, :3] @ (np.array(pb.tail) - np.array(pb.head))
        out[seg] = truth.body(d / np.linalg.norm(d))
    return out


def rig_result(convention, arms, variant) -> RigResult:
    key = (convention, arms, variant)
    if key in _CACHE:
        return _CACHE[key]
    res = RigResult()
    _CACHE[key] = res
    bpy.ops.wm.read_homefile(use_empty=True)
    try:
        obj, truth = zoo.build(convention, arms, variant)
        _read_all(res, obj, truth, pose_table(arms))
    except Exception as exc:  # kept, re-raised by every test of this rig
        res.error = exc
    return res


def _read_all(res, obj, truth, poses):
    scene = bpy.context.scene
    for name, (ops, feet, loads, steps) in poses.items():
        for ob in [o for o in scene.objects if o.type == "EMPTY"]:
            bpy.data.objects.remove(ob)
        zoo.rest(obj)
        bpy.context.view_layer.update()
        loads_rest = []
        for k, (seg, point, kg) in enumerate(loads):
            p = point(truth)
            zoo.add_load(obj, truth, truth.first_bone(seg, obj), p, kg, name=f"Load{k}")
            loads_rest.append((seg, p, kg))
        zoo.set_supports(obj, truth, feet)
        motion = zoo.pose(obj, truth, _ops(truth, ops))
        r = zoo_readout.Reading(obj, truth, scene, steps=steps)
        got = {k: r.joint(*k) for k in READ_JOINTS}
        got["lumbar"] = r.lumbar()
        res.poses[name] = got
        res.expected[name] = _expected(truth, motion, name, loads_rest)
        res.dirs[name] = _directions(obj, truth)
        if name == "rest":
            res.masses = r.segment_masses()
            res.total_mass = float(sum(b.mass for b in r.rig.bones))
            res.labels = {
                b.name: (truth.bones.get(b.name), [tuple(a) for a in b.actions])
                for b in r.rig.bones
            }
            res.report = r.report_text()


KNOWN_FAILURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "zoo_known_failures.txt")


def _known_failures() -> dict:
    """{test id: reason} of the cases the body map does not get right yet (docs/BODY_MAP.md,
    "What this does not do"): strict expected failures, so a fix shows as a failure to
    remove from the list, and a new failure is a failure."""
    out, reason = {}, ""
    if not os.path.exists(KNOWN_FAILURES):
        return out
    with open(KNOWN_FAILURES, encoding="utf-8") as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("# reason:"):
                reason = line[len("# reason:") :].strip()
            elif line and not line.startswith("#"):
                out[line.strip()] = reason
    return out


_KNOWN = _known_failures()


@pytest.fixture(autouse=True)
def known_failure(request):
    name = request.node.name
    if name in _KNOWN:
        request.applymarker(pytest.mark.xfail(strict=True, reason=_KNOWN[name]))


@pytest.fixture(autouse=True)
def empty_scene():
    """Overrides conftest's: most tests here only read numbers cached in Python (each rig
    is built in an emptied file, rig_result); the tests that build call _fresh()."""
    from halfjoint_fatigue import evaluation

    evaluation.invalidate_all()
    yield
    evaluation.invalidate_all()


def _fresh():
    bpy.ops.wm.read_homefile(use_empty=True)


def _get(rig):
    res = rig_result(*rig)
    if res.error is not None:
        raise res.error
    return res


CONVENTIONS = list(zoo.CONVENTIONS)
T_RIGS = [(c, "T", v) for c in CONVENTIONS for v in zoo.VARIANTS]
DOWN_RIGS = [(c, "down", v) for c in CONVENTIONS for v in ("base", "mix")]


def _ids(rig):
    return "-".join(rig)


class Problems:
    """Collects every broken physical statement of one rig, then fails once with all."""

    def __init__(self, rig):
        self.rig, self.items = rig, []

    def check(self, ok, text):
        if not ok:
            self.items.append(text)

    def done(self):
        if self.items:
            msg = f"{_ids(self.rig)}:\n  " + "\n  ".join(self.items)
            if os.environ.get("HALFJOINT_ZOO_PRINT"):
                print("ZOO-FAIL", msg)
            pytest.fail(msg, pytrace=False)


def _fmt(v):
    return "(" + ", ".join(f"{x:+.1f}" for x in v) + ")"


def _acts(j):
    return "{" + ", ".join(f"{k}: {v:.1f}" for k, v in sorted(j.actions.items()) if v > 0.05) + "}"


def _check_moment(p, what, got, want, tol=MOMENT_TOL):
    err = np.linalg.norm(got - want)
    p.check(
        np.all(np.isfinite(got)) and err <= tol * np.linalg.norm(want) + 0.2,
        f"{what}: muscle moment {_fmt(got)} N m (left, forward, up), statics say {_fmt(want)}",
    )


def _check_action(p, what, j, action, magnitude=None, tol=MOMENT_TOL, off_axis=0.0):
    """``action`` carries the load (``magnitude``, from the statics); the other actions
    carry at most the statics' own moment off that action's axis (``off_axis``, N m: a load
    held a little outside the shoulder needs a little abduction too) plus the tolerance."""
    carried = j.actions.get(action, 0.0)
    p.check(
        j.top() == action,
        f"{what} ({j.bone}): {action} should carry the load; the half-joints carry {_acts(j)}",
    )
    if magnitude is not None:
        p.check(
            abs(carried - magnitude) <= tol * magnitude + 0.2,
            f"{what} ({j.bone}): {action} carries {carried:.1f} N m, statics say {magnitude:.1f}",
        )
    others = j.total() - carried
    p.check(
        others <= 0.05 * max(carried, magnitude or 0.0) + 0.3 + (1.0 + tol) * off_axis,
        f"{what} ({j.bone}): {others:.1f} N m on other actions than {action}: {_acts(j)}",
    )


# --------------------------------------------------------------------------- the zoo itself
def _deg(a, b):
    return math.degrees(math.acos(max(-1.0, min(1.0, float(np.dot(a, b))))))


@pytest.mark.parametrize("rig", T_RIGS + DOWN_RIGS, ids=_ids)
def test_zoo_poses_are_the_physical_poses(rig):
    """The posing helper, checked on Blender's evaluated pose bones (not on the add-on):
    every rig of the zoo stands in the same physical pose whatever its convention."""
    res = _get(rig)
    p = Problems(rig)
    left, fwd, up, down = (np.eye(3)[0], np.eye(3)[1], np.eye(3)[2], -np.eye(3)[2])
    d = res.dirs
    thigh = d["raise_thigh"]["thigh.L"]
    p.check(abs(_deg(thigh, down) - 45.0) < 3.0 and thigh[1] > 0.6, f"raised thigh {thigh}")
    p.check(_deg(d["lean"]["toes.L"], fwd) < 0.5, f"lean: toes {d['lean']['toes.L']} not flat")
    for seg in ("thigh.L", "shank.R"):  # the legs tilt 10 deg forward with the body
        tilt = _deg(d["lean"][seg], d["rest"][seg])
        back = d["lean"][seg][1] < d["rest"][seg][1]  # the knee and ankle go back
        p.check(abs(tilt - 10.0) < 0.5 and back, f"lean: {seg} turned {tilt:.1f} deg")
    for s in zoo.SIDES:
        p.check(
            _deg(d["front_load"][f"upper_arm.{s}"], fwd) < 5.0,
            f"front_load: upper_arm.{s} {d['front_load'][f'upper_arm.{s}']} not forward",
        )
        if "front_load_bent" in d:
            p.check(
                _deg(d["front_load_bent"][f"forearm.{s}"], fwd) < 10.0,
                f"front_load_bent: forearm.{s} {d['front_load_bent'][f'forearm.{s}']}",
            )
    p.check(
        _deg(d["arm_out"]["upper_arm.L"], left) < 5.0,
        f"arm_out: upper_arm.L {d['arm_out']['upper_arm.L']} not out to the left",
    )
    p.check(
        _deg(d["rest"]["shank.L"], down) < 5.0 and _deg(d["rest"]["trunk"], up) < 1.0,
        "rest: not standing",
    )
    p.done()


# --------------------------------------------------------------------------- masses
@pytest.mark.parametrize("rig", T_RIGS + DOWN_RIGS[:1], ids=_ids)
def test_every_segment_carries_its_de_leva_mass(rig):
    res = _get(rig)
    p = Problems(rig)
    p.check(
        abs(res.total_mass - zoo.BODY_MASS) <= 0.01 * zoo.BODY_MASS,
        f"total mass {res.total_mass:.2f} kg, body mass {zoo.BODY_MASS}",
    )
    for seg, _, _, _, pct in zoo.DE_LEVA:
        for key in [seg] if seg in ("head", "trunk") else [f"{seg}.{s}" for s in zoo.SIDES]:
            want = pct / 100.0 * zoo.BODY_MASS
            got = res.masses.get(key, 0.0)
            p.check(got > 0.0, f"{key}: no mass on its bones")
            p.check(
                abs(got - want) <= 0.05 * want,
                f"{key}: {got:.2f} kg on its bones, de Leva {want:.2f} kg",
            )
    p.check(
        res.masses.get(None, 0.0) == 0.0,
        f"{res.masses.get(None, 0.0):.2f} kg on bones that are not the body (helpers)",
    )
    p.done()


# --------------------------------------------------------------------------- (a) raised thigh
@pytest.mark.parametrize("rig", T_RIGS, ids=_ids)
def test_raised_thigh_moment_is_the_legs_weight_moment(rig):
    res = _get(rig)
    p = Problems(rig)
    got, want = res.poses["raise_thigh"], res.expected["raise_thigh"]
    _check_moment(p, "hip.L", got[("hip", "L")].moment, want[("hip", "L")])
    _check_moment(p, "knee.L", got[("knee", "L")].moment, want[("knee", "L")])
    p.done()


@pytest.mark.parametrize("rig", T_RIGS, ids=_ids)
def test_raised_thigh_loads_hip_flexors_knee_extensors_stance_abductors(rig):
    res = _get(rig)
    p = Problems(rig)
    got, want = res.poses["raise_thigh"], res.expected["raise_thigh"]
    # Flexion of the hip turns the thigh about the figure's right (-left) axis.
    _check_action(p, "hip.L raised", got[("hip", "L")], "hip_flexion", -want[("hip", "L")][0])
    _check_action(p, "knee.L raised", got[("knee", "L")], "knee_extension", -want[("knee", "L")][0])
    _check_action(p, "ankle.L raised", got[("ankle", "L")], "ankle_dorsiflexion")
    j = got[("hip", "R")]
    p.check(
        j.actions.get("hip_abduction", 0.0) > 5.0,
        f"stance hip.R ({j.bone}): the abductors hold the pelvis level; carried {_acts(j)}",
    )
    p.done()


# --------------------------------------------------------------------------- (b) lean forward
@pytest.mark.parametrize("rig", T_RIGS, ids=_ids)
def test_leaning_forward_moment_at_the_ankles(rig):
    res = _get(rig)
    p = Problems(rig)
    got, want = res.poses["lean"], res.expected["lean"]["ankles_sagittal"]
    total = got[("ankle", "L")].moment[0] + got[("ankle", "R")].moment[0]
    p.check(
        abs(total - want) <= MOMENT_TOL * abs(want) + 0.2,
        f"both ankles hold {total:.1f} N m of plantarflexion (about the left axis), the "
        f"statics of the body above the feet say {want:.1f}",
    )
    p.done()


@pytest.mark.parametrize("rig", T_RIGS, ids=_ids)
def test_leaning_forward_loads_plantarflexors_and_extensors_not_dorsiflexors(rig):
    res = _get(rig)
    p = Problems(rig)
    got = res.poses["lean"]
    for s in zoo.SIDES:
        a = got[("ankle", s)]
        _check_action(p, f"ankle.{s}", a, "ankle_plantarflexion")
        p.check(
            a.actions.get("ankle_dorsiflexion", 0.0) <= 0.3,
            f"ankle.{s} ({a.bone}): dorsiflexors carry "
            f"{a.actions.get('ankle_dorsiflexion', 0.0):.1f} N m leaning forward",
        )
        h = got[("hip", s)]
        p.check(
            h.top() == "hip_extension",
            f"hip.{s} ({h.bone}): the extensors hold the trunk; carried {_acts(h)}",
        )
    lum = got["lumbar"]
    p.check(
        lum.top() == "trunk_extension",
        f"lumbar ({lum.bone}): the back extensors hold the upper body; carried {_acts(lum)}",
    )
    p.done()


# --------------------------------------------------------------------------- (c) load in front
FRONT_RIGS = [(r, "front_load") for r in T_RIGS] + [
    (r, pose) for r in DOWN_RIGS for pose in ("front_load", "front_load_bent")
]


def _pose_ids(x):
    return _ids(x) if isinstance(x, tuple) else x


@pytest.mark.parametrize("rig, pose", FRONT_RIGS, ids=_pose_ids)
def test_load_in_front_moments_are_the_arms_and_loads_weight(rig, pose):
    res = _get(rig)
    p = Problems(rig)
    got, want = res.poses[pose], res.expected[pose]
    for s in zoo.SIDES:
        for joint in ("shoulder", "elbow"):
            _check_moment(p, f"{pose} {joint}.{s}", got[(joint, s)].moment, want[(joint, s)])
    p.done()


@pytest.mark.parametrize("rig, pose", FRONT_RIGS, ids=_pose_ids)
def test_load_in_front_loads_shoulder_and_elbow_flexors(rig, pose):
    res = _get(rig)
    p = Problems(rig)
    got, want = res.poses[pose], res.expected[pose]
    for s in zoo.SIDES:
        for joint, action in (("shoulder", "shoulder_flexion"), ("elbow", "elbow_flexion")):
            # both flexions turn the limb about the figure's right (-left) axis
            w = want[(joint, s)]
            off = abs(w[1]) + abs(w[2])  # the statics' moment about forward and up
            _check_action(p, f"{pose} {joint}.{s}", got[(joint, s)], action, -w[0], off_axis=off)
    p.done()


# --------------------------------------------------------------------------- (d) arm sideways
@pytest.mark.parametrize("rig", T_RIGS + DOWN_RIGS, ids=_ids)
def test_arm_held_out_sideways_moment(rig):
    res = _get(rig)
    p = Problems(rig)
    got, want = res.poses["arm_out"], res.expected["arm_out"]
    _check_moment(p, "shoulder.L", got[("shoulder", "L")].moment, want[("shoulder", "L")])
    p.done()


@pytest.mark.parametrize("rig", T_RIGS + DOWN_RIGS, ids=_ids)
def test_arm_held_out_sideways_loads_the_shoulder_abductors(rig):
    res = _get(rig)
    p = Problems(rig)
    got, want = res.poses["arm_out"], res.expected["arm_out"]
    # Abduction of the left arm turns it about the figure's forward axis. Off that action:
    # the statics' moment about the arm itself (a grip a little off the arm's line: the
    # rotators), and, for an arm beta out of the frontal plane (T-pose rigs hold theirs
    # 4 deg behind it), sin(beta) of the elevation moment, which turns the arm in the
    # sagittal plane too (flexion or extension; docs/MODEL.md 1.1).
    w = want[("shoulder", "L")]
    arm = res.dirs["arm_out"]["upper_arm.L"]
    _check_action(
        p,
        "shoulder.L out",
        got[("shoulder", "L")],
        "shoulder_abduction",
        w[1],
        off_axis=abs(float(w @ arm)) + float(np.linalg.norm(w)) * abs(float(arm[1])),
    )
    p.done()


@pytest.mark.parametrize("rig", [("rigify", "down", "mix"), ("unreal", "down", "base")], ids=_ids)
def test_arm_out_sideways_on_the_dof_axes_misses_the_moment_the_swing_frame_carries(rig):
    """The scene option shoulder_torques (docs/MODEL.md 1.1) is a real switch: on the dofs'
    own axes an arm turned out to the side from hanging sits within a few degrees of the
    joint coordinate system's lock, where the three generalized forces do not add up to the
    statics' moment; on the swing frame they do, as abduction. Read once each way."""
    convention, arms, variant = rig
    pose = pose_table(arms)["arm_out"]
    readings = {}
    for rule in ("dof_axes", "swing"):
        bpy.ops.wm.read_homefile(use_empty=True)
        obj, truth = zoo.build(convention, arms, variant)
        bpy.context.scene.halfjoint.shoulder_torques = rule
        zoo.rest(obj)
        zoo.set_supports(obj, truth, pose[1])
        motion = zoo.pose(obj, truth, _ops(truth, pose[0]))
        reading = zoo_readout.Reading(obj, truth, bpy.context.scene)
        want = zoo.expected_free_moment(truth, motion, "upper_arm.L")
        readings[rule] = (reading.joint("shoulder", "L"), truth.body(want))
    swing, want = readings["swing"]
    carried = swing.actions.get("shoulder_abduction", 0.0)
    assert abs(carried - abs(want[1])) <= 0.02 * abs(want[1]) + 0.2, _acts(swing)
    jcs, _ = readings["dof_axes"]
    # The dofs' generalized forces: how much of the moment they hold along their axes.
    held = np.sqrt(sum(tau**2 for _, _, tau, _, _ in jcs.dofs))
    assert held < 0.9 * np.linalg.norm(want), (
        f"the dof axes hold {held:.2f} of {np.linalg.norm(want):.2f} N m: no lock to show"
    )


# --------------------------------------------------------------------------- (e) side load
def _frontal_dofs(j):
    """The dofs of a hinge joint nearest its ab/adduction axis (the figure's forward)."""
    k = int(np.argmax([abs(axis[1]) for axis, *_ in j.dofs]))
    return [j.dofs[k]]


@pytest.mark.parametrize("rig", DOWN_RIGS, ids=_ids)
def test_knee_and_elbow_ab_adduction_are_passive(rig):
    res = _get(rig)
    p = Problems(rig)
    got = res.poses["side_load"]
    elbow_frontal = 0.0
    for joint in ("knee", "elbow"):
        for s in zoo.SIDES:
            j = got[(joint, s)]
            for axis, pair, tau, f_plus, f_minus in _frontal_dofs(j):
                p.check(
                    all("passive" in a for a in pair),
                    f"{joint}.{s} ({j.bone}) dof about {_fmt(axis)}: ab/adduction is "
                    f"driven by no muscle group, labelled {pair}",
                )
                p.check(
                    max(f_plus, f_minus) == 0.0,
                    f"{joint}.{s} ({j.bone}): passive dof fatigued to "
                    f"{max(f_plus, f_minus):.3f} holding 20 kg to the side",
                )
                if joint == "elbow" and s == "L":
                    elbow_frontal = abs(tau)
    # the load hangs 0.1 m outside the hand: the elbow's frontal dof does carry torque
    p.check(elbow_frontal > 5.0, f"elbow.L frontal torque {elbow_frontal:.1f} N m, expected > 5")
    p.done()


# A Y-up armature holding the side load: "vertical" for the two-foot split is the gravity
# direction in armature space (-y there), so its shares and leg torques are the base rig's.
YUP_DOWN_RIGS = [("mixamo", "down", "yup")]


@pytest.mark.parametrize("rig", DOWN_RIGS + YUP_DOWN_RIGS, ids=_ids)
def test_two_feet_share_a_side_load_without_free_moments(rig):
    """MODEL.md section 2: t from where the resultant of all vertical forces meets the
    floor; each foot's reaction then sits under its ankle in the frontal plane, so neither
    ankle needs an ab/adduction (inversion/eversion) moment; the old segment-only split gave
    29 N m free moments on every frontal dof. By hand: the support point (the foot bone's
    middle), the foot's and toes' centres of mass and the ankle all lie on the line
    x = +-0.09 m, and the balancing couple (the resultant's offset from the support segment,
    forward only: the feet stand side by side) turns about the left axis, so the frontal
    moment at each ankle is 0 N m (tolerance 2). A 40 N m residual seen here came from the
    fatigue guards moving the held pose during the steps (zoo_readout holds it now)."""
    res = _get(rig)
    p = Problems(rig)
    for s in zoo.SIDES:
        j = res.poses["side_load"][("ankle", s)]
        p.check(
            abs(j.moment[1]) < 2.0,
            f"ankle.{s} ({j.bone}): frontal (about forward) moment {j.moment[1]:+.1f} N m "
            f"holding 20 kg 0.3 m to the left; the foot's reaction is under the ankle",
        )
    p.done()


# --------------------------------------------------------------------------- the same everywhere
POSES_COMPARED = ("raise_thigh", "lean", "front_load", "arm_out")


def _compare(rig, ref_rig, poses):
    res, ref = _get(rig), _get(ref_rig)
    p = Problems(rig)
    for pose in poses:
        for key, r in ref.poses[pose].items():
            g = res.poses[pose][key]
            scale = max(np.linalg.norm(r.moment), 1.0)
            # the lumbar joint sits at the same body point in every rig: the body above it
            # weighs the same however the rig splits its spine
            p.check(
                np.linalg.norm(g.moment - r.moment) <= SAME_TOL * scale + 0.1,
                f"{pose} {key}: moment {_fmt(g.moment)} vs {_fmt(r.moment)} on {_ids(ref_rig)}",
            )
            total = max(r.total(), 1.0)
            for a in set(r.actions) | set(g.actions):
                x, y = g.actions.get(a, 0.0), r.actions.get(a, 0.0)
                p.check(
                    abs(x - y) <= SAME_TOL * total + 0.1,
                    f"{pose} {key} ({g.bone}): {a} {x:.1f} N m vs {y:.1f} on "
                    f"{_ids(ref_rig)} ({r.bone})",
                )
    p.done()


DOWN_POSES_COMPARED = ("front_load", "front_load_bent", "arm_out", "side_load")


@pytest.mark.parametrize(
    "rig", [r for r in T_RIGS + DOWN_RIGS + YUP_DOWN_RIGS if r[2] != "base"], ids=_ids
)
def test_variant_gives_the_numbers_of_its_base_rig(rig):
    poses = POSES_COMPARED if rig[1] == "T" else DOWN_POSES_COMPARED
    _compare(rig, (rig[0], rig[1], "base"), poses)


@pytest.mark.parametrize(
    "rig",
    [(c, a, "base") for a in ("T", "down") for c in CONVENTIONS if c != "mixamo"],
    ids=_ids,
)
def test_convention_gives_the_numbers_of_mixamo(rig):
    poses = POSES_COMPARED if rig[1] == "T" else DOWN_POSES_COMPARED
    _compare(rig, ("mixamo", rig[1], "base"), poses)


# --------------------------------------------------------------------------- labels, strength
@pytest.mark.parametrize(
    "rig", [(c, "T", v) for c in CONVENTIONS for v in ("base", "mix")], ids=_ids
)
def test_toes_fingers_clavicles_are_not_ankle_wrist_trunk(rig):
    res = _get(rig)
    p = Problems(rig)
    wrong = {"toes": "ankle_", "fingers": "wrist_", "clavicle": "trunk_"}
    for bone, (seg, actions) in res.labels.items():
        base = seg.split(".")[0] if seg else None
        if base in wrong:
            bad = [a for pair in actions for a in pair if a.startswith(wrong[base])]
            p.check(not bad, f"{bone} ({seg}) labelled {sorted(set(bad))}")
    p.done()


def _anderson(c1, c2, c3, theta, mass=75.0, height=1.75, floor=0.1):
    return c1 * mass * 9.81 * height * max(math.cos(math.radians(c2 * (theta - c3))), floor)


# Plantarflexion at neutral (foot square to the shank), Anderson 2007 young men:
# 0.095 m g h cos(1.391 (0 - 23.3767 deg)) = 103 N m (native/data/strength_table.csv).
PLANTAR_NEUTRAL = _anderson(0.095, 1.391, 23.3767, 0.0)
# The canonical knee stands 2 cm ahead of the ankle: the shank leans 2.7 deg forward over the
# flat foot, a dorsiflexion of 2.7 deg measured from the sole (107 N m); a body map that takes
# the flat rest pose as neutral reads 0 deg (103 N m). Either is right; 55 N m is not.
_LM = zoo.landmarks("T")
_SHANK = _LM["knee.L"] - _LM["ankle.L"]
_SOLE = _LM["toetip.L"] - _LM["heel.L"]
REST_DORSIFLEXION = 90.0 - math.degrees(
    math.acos(_SHANK @ _SOLE / np.linalg.norm(_SHANK) / np.linalg.norm(_SOLE))
)
PLANTAR_REST = _anderson(0.095, 1.391, 23.3767, REST_DORSIFLEXION)


@pytest.mark.parametrize(
    "rig", [(c, "T", v) for c in CONVENTIONS for v in ("base", "mix")], ids=_ids
)
def test_flat_foot_reads_neutral_plantarflexion_strength(rig):
    """Feet flat (sole horizontal), shank near vertical: the ankle is at neutral, whatever
    direction the foot bone (ankle -> ball) points."""
    res = _get(rig)
    p = Problems(rig)
    low = 0.97 * min(PLANTAR_NEUTRAL, PLANTAR_REST)
    high = 1.03 * max(PLANTAR_NEUTRAL, PLANTAR_REST)
    for s in zoo.SIDES:
        j = res.poses["rest"][("ankle", s)]
        st = j.strength.get("ankle_plantarflexion")
        p.check(
            st is not None and low <= st <= high,
            f"ankle.{s} ({j.bone}): plantarflexion strength at rest {st}, neutral is "
            f"{PLANTAR_NEUTRAL:.1f} N m ({PLANTAR_REST:.1f} at the rest pose's "
            f"{REST_DORSIFLEXION:.1f} deg of dorsiflexion)",
        )
    p.done()


# --------------------------------------------------------------------------- partial rigs
PARTIAL = {
    "one_arm": dict(drop={"clavicle.L", "upper_arm.L"}),
    "no_legs": dict(drop={"thigh.L", "thigh.R"}),
    "extra_limb": dict(
        extra=[
            zoo.BoneSpec("tail", "mixamorig:Hips", "pelvis", ("pelvis", (0, 0.5, -0.3)), None),
            zoo.BoneSpec(
                "tail.001", "tail", ("pelvis", (0, 0.5, -0.3)), ("pelvis", (0, 0.9, -0.5)), None
            ),
        ]
    ),
}


@pytest.mark.parametrize("case", list(PARTIAL))
def test_partial_and_extra_limbs_map_what_is_there(case):
    _fresh()
    obj, truth = zoo.build("mixamo", "T", "base", **PARTIAL[case])
    zoo.set_supports(obj, truth, [s for s in zoo.SIDES if truth.first_bone(f"foot.{s}", obj)])
    r = zoo_readout.Reading(obj, truth)  # no crash
    masses = r.segment_masses()
    present = {seg for seg in truth.bones.values() if seg}
    p = Problems(("mixamo", "T", case))
    for seg in present:
        base, *side = seg.split(".")
        group = zoo.MASS_GROUP[base]
        key = group if group in ("head", "trunk") else f"{group}.{side[0]}"
        p.check(masses.get(key, 0.0) > 0.0, f"{seg}: present but its bones have no mass")
    text = r.report_text()
    lines = text.splitlines()
    if case == "one_arm":
        named = any("arm" in ln and ("left" in ln or re.search(r"[._ (\[]l\b", ln)) for ln in lines)
        p.check(named, f"the missing left arm is named nowhere in the rig's report:\n{text[:800]}")
    if case == "no_legs":
        p.check(
            "thigh" in text and ("foot" in text or "shank" in text or "leg" in text),
            f"the missing legs are named nowhere in the rig's report:\n{text[:800]}",
        )
    if case == "extra_limb":
        for name in ("tail", "tail.001"):
            mass = r.rig.bones[r.index[name]].mass
            p.check(
                mass == 0.0 or "tail" in text or r.bone_notes(name).strip(),
                f"{name} (an extra limb) got {mass:.2f} kg silently",
            )
        total = sum(masses.values())
        p.check(
            abs(total - zoo.BODY_MASS) <= 0.01 * zoo.BODY_MASS,
            f"total mass {total:.2f} kg with an extra limb",
        )
    p.done()


# --------------------------------------------------------------------------- real rigs
def _enable_rigify():
    import addon_utils

    if not any(m.__name__ == "rigify" for m in addon_utils.modules()):
        pytest.skip("this Blender has no bundled Rigify add-on")

    def raise_(exc):
        raise exc

    addon_utils.enable("rigify", default_set=True, handle_error=raise_)


RIGIFY_NAMES = {
    "spine": "trunk",
    "spine.001": "trunk",
    "spine.002": "trunk",
    "spine.003": "trunk",
    "spine.004": "neck",
    "spine.005": "neck",
    "spine.006": "head",
}
for _s in zoo.SIDES:
    RIGIFY_NAMES.update(
        {
            f"pelvis.{_s}": "trunk",
            f"breast.{_s}": "trunk",
            f"shoulder.{_s}": f"clavicle.{_s}",
            f"upper_arm.{_s}": f"upper_arm.{_s}",
            f"forearm.{_s}": f"forearm.{_s}",
            f"hand.{_s}": f"hand.{_s}",
            f"thigh.{_s}": f"thigh.{_s}",
            f"shin.{_s}": f"shank.{_s}",
            f"foot.{_s}": f"foot.{_s}",
            f"toe.{_s}": f"toes.{_s}",
            f"heel.02.{_s}": f"foot.{_s}",
        }
    )


def _metarig():
    _enable_rigify()
    bpy.ops.object.armature_human_metarig_add()
    obj = bpy.context.view_layer.objects.active
    bpy.ops.object.mode_set(mode="OBJECT")
    truth = zoo.truth_by_names(obj, RIGIFY_NAMES, (1, 0, 0), (0, -1, 0), (0, 0, 1))
    return obj, truth


def _read_real(obj, truth, ops, feet, loads=()):
    for ob in [o for o in bpy.context.scene.objects if o.type == "EMPTY"]:
        bpy.data.objects.remove(ob)
    zoo.rest(obj)
    bpy.context.view_layer.update()
    for k, (seg, kg) in enumerate(loads):
        name = truth.first_bone(seg, obj)
        b = obj.data.bones[name]
        zoo.add_load(obj, truth, name, np.array((b.head_local + b.tail_local) / 2), kg, f"L{k}")
    zoo.set_supports(obj, truth, feet)
    zoo.pose(obj, truth, _ops(truth, ops))
    return zoo_readout.Reading(obj, truth)


def _real_masses(p, r, segments):
    m = r.segment_masses()
    total = sum(m.values())
    p.check(abs(total - zoo.BODY_MASS) <= 0.01 * zoo.BODY_MASS, f"total mass {total:.2f} kg")
    for key in segments:
        p.check(m.get(key, 0.0) > 0.0, f"{key}: no mass on its bones ({m.get(key, 0.0)})")


SEGMENT_KEYS = ["head", "trunk"] + [
    f"{g}.{s}"
    for g in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")
    for s in zoo.SIDES
]


def test_rigify_metarig_physics():
    _fresh()
    obj, truth = _metarig()
    p = Problems(("rigify", "bundled", "metarig"))
    r = _read_real(obj, truth, [], zoo.SIDES)
    _real_masses(p, r, SEGMENT_KEYS)
    r = _read_real(obj, truth, [("rotate", "thigh.L", "left", -45.0)], ("R",))
    j = r.joint("hip", "L")
    p.check(j.moment[0] < -10.0, f"raised thigh: hip moment {_fmt(j.moment)} not flexing")
    p.check(j.top() == "hip_flexion", f"raised thigh.L: hip flexors should hold it: {_acts(j)}")
    r = _read_real(
        obj,
        truth,
        [
            ("rotate", "trunk", "left", 10.0),
            ("rotate", "foot.L", "left", -10.0),
            ("rotate", "foot.R", "left", -10.0),
        ],
        zoo.SIDES,
    )
    for s in zoo.SIDES:
        a = r.joint("ankle", s)
        p.check(a.moment[0] > 10.0, f"lean: ankle.{s} moment {_fmt(a.moment)}")
        p.check(a.top() == "ankle_plantarflexion", f"lean: ankle.{s} carries {_acts(a)}")
    # The metarig's arms stand out sideways: holding them (2 kg in the left hand) is abduction.
    r = _read_real(obj, truth, [], zoo.SIDES, loads=[("hand.L", 2.0)])
    j = r.joint("shoulder", "L")
    p.check(j.moment[1] > 5.0, f"arm out: shoulder.L moment {_fmt(j.moment)} not abducting")
    p.check(j.top() == "shoulder_abduction", f"arm out: shoulder.L carries {_acts(j)}")
    p.done()


def test_rigify_generated_rig_puts_the_body_on_its_deforming_bones():
    _fresh()
    obj, _ = _metarig()
    # Without the face the generator takes 2 s instead of a minute; the head stays.
    bpy.ops.object.mode_set(mode="EDIT")
    eb = obj.data.edit_bones
    for b in [
        b for b in eb if b.name == "face" or any(p.name == "face" for p in b.parent_recursive)
    ]:
        eb.remove(b)
    bpy.ops.object.mode_set(mode="OBJECT")
    try:
        bpy.ops.pose.rigify_generate()
    except Exception as exc:  # noqa: BLE001 - the generator's own failure is not ours
        pytest.fail(f"rigify_generate failed in --background: {exc}")
    rig = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE" and o is not obj)
    bpy.data.objects.remove(obj)
    names = {f"DEF-{k}": v for k, v in RIGIFY_NAMES.items()}
    for k, v in list(RIGIFY_NAMES.items()):
        if v and v.split(".")[0] in ("upper_arm", "forearm", "thigh", "shank"):
            names[f"DEF-{k}.001"] = v
    truth = zoo.truth_by_names(rig, names, (1, 0, 0), (0, -1, 0), (0, 0, 1))
    for b in rig.data.bones:  # every other bone is rig machinery
        if not b.name.startswith("DEF-"):
            truth.bones[b.name] = None
        elif any(k in b.name for k in ("f_", "thumb", "palm")):
            truth.bones[b.name] = f"fingers.{b.name[-1]}"
    zoo.set_supports(rig, truth, zoo.SIDES)
    r = zoo_readout.Reading(rig, truth)
    p = Problems(("rigify", "bundled", "generated"))
    _real_masses(p, r, SEGMENT_KEYS)
    m = r.segment_masses()
    p.check(m.get(None, 0.0) == 0.0, f"{m.get(None, 0.0):.2f} kg on ORG/MCH/control bones")
    p.done()


CMU_NAMES = {
    "Hips": "trunk",
    "LHipJoint": "trunk",
    "RHipJoint": "trunk",
    "LowerBack": "trunk",
    "Spine": "trunk",
    "Spine1": "trunk",
    "Neck": "neck",
    "Neck1": "neck",
    "Head": "head",
}
for _s, _side in (("L", "Left"), ("R", "Right")):
    CMU_NAMES.update(
        {
            f"{_side}UpLeg": f"thigh.{_s}",
            f"{_side}Leg": f"shank.{_s}",
            f"{_side}Foot": f"foot.{_s}",
            f"{_side}ToeBase": f"toes.{_s}",
            f"{_side}Shoulder": f"clavicle.{_s}",
            f"{_side}Arm": f"upper_arm.{_s}",
            f"{_side}ForeArm": f"forearm.{_s}",
            f"{_side}Hand": f"hand.{_s}",
            f"{_side}FingerBase": f"fingers.{_s}",
            f"{_s}Fingers": f"fingers.{_s}",
            f"{_s}Thumb": f"fingers.{_s}",
        }
    )


def _de_leva_com_forward_of_ankles(obj, truth):
    """Forward distance (m) of the body's CoM (de Leva on the posed bones) from the ankles."""
    pts = {
        b.name: (np.array(obj.pose.bones[b.name].head), np.array(obj.pose.bones[b.name].tail))
        for b in obj.data.bones
    }
    mw = np.array(obj.matrix_world)

    def w(v):
        return (mw @ np.append(v, 1.0))[:3]

    seg_line = {}
    for name, seg in truth.bones.items():
        if seg and truth.first_bone(seg, obj) == name:
            seg_line[seg] = name
    total, moment = 0.0, 0.0
    for seg, _a, _b, com, pct in zoo.DE_LEVA:
        for key in [seg] if seg in ("head", "trunk") else [f"{seg}.{s}" for s in zoo.SIDES]:
            name = seg_line.get(key if seg != "trunk" else "trunk")
            if seg == "trunk":
                h, t = w(pts["Hips"][0]), w(pts["Spine1"][1])
                c = h + (1 - com / 100.0) * (t - h)
            elif seg == "head":
                h, t = w(pts["Neck"][0]), w(pts["Head"][1])
                c = t + com / 100.0 * (h - t)
            else:
                h, t = w(pts[name][0]), w(pts[name][1])
                c = h + com / 100.0 * (t - h)
            m = pct / 100.0 * zoo.BODY_MASS
            total += m
            moment += m * (c @ truth.forward)
    ankles = np.mean([w(pts[f"{side}Foot"][0]) for side in ("Left", "Right")], axis=0)
    return moment / total - ankles @ truth.forward


@pytest.mark.skipif(not os.path.exists(CMU), reason="assimp-testmodels not installed")
def test_cmu_01_01_shoulder_torques_are_the_arms_whole_moment_on_every_frame():
    """A real clip, not posed by us (CMU 01_01, its arms swinging through a jump): the
    shoulder's three torques on the swing frame add up to the statics of the arm itself,
    M = -sum (c_b - o) x m_b g over the bones below the shoulder (root held, no support
    below it), at every 20th frame."""
    _fresh()
    from halfjoint_fatigue import native, rig_mapping, simulation_builder

    obj = zoo.import_bvh(CMU, global_scale=0.056444)
    scene = bpy.context.scene
    rig = rig_mapping.read_rig(obj, scene, body_mass=zoo.BODY_MASS, sex="male")
    g = np.asarray(rig_mapping.gravity(obj))
    sk = simulation_builder.build_skeleton(native.require(), rig, scene.halfjoint)
    names = [b.name for b in rig.bones]
    masses = np.array([b.mass for b in rig.bones])
    arms = {}
    for arm in ("LeftArm", "RightArm"):
        i = names.index(arm)
        below = {i}
        for j, b in enumerate(rig.bones):
            if b.parent in below:
                below.add(j)
        dofs = [d for d, b in enumerate(rig.dof_bone) if b == i]
        assert len(dofs) == 3 and rig.bones[i].torque_frame is not None, arm
        arms[arm] = (i, sorted(below), dofs)
    start, end = scene.frame_start, scene.frame_end
    checked = 0
    for frame in range(start, end + 1, 20):
        scene.frame_set(frame)
        sk.set_angles(rig_mapping.read_pose(obj, rig))
        tau = np.asarray(sk.muscle_torques(gravity=tuple(g)))
        axes, com, heads = sk.torque_axes(), sk.centers_of_mass(), sk.heads()
        for arm, (i, below, dofs) in arms.items():
            want = -sum(np.cross(com[b] - heads[i], masses[b] * g) for b in below)
            got = sum(tau[d] * axes[d] for d in dofs)
            assert np.linalg.norm(got - want) <= 1e-9 * (1.0 + np.linalg.norm(want)), (
                f"frame {frame} {arm}: torques rebuild {got}, the arm's statics say {want}"
            )
            checked += 1
    assert checked >= 20


@pytest.mark.skipif(not os.path.exists(CMU), reason="assimp-testmodels not installed")
def test_cmu_01_01_standing_loads_plantarflexors_and_every_segment_has_mass():
    _fresh()
    obj = zoo.import_bvh(CMU, global_scale=0.056444)
    truth = zoo.truth_by_names(obj, CMU_NAMES, (1, 0, 0), (0, -1, 0), (0, 0, 1))
    zoo.set_supports(obj, truth, zoo.SIDES)
    p = Problems(("cmu", "01_01.bvh", "as is"))
    scene = bpy.context.scene
    plantar, dorsi, checked = 0.0, 0.0, 0
    for frame in (1, 10, 20, 30, 40):
        scene.frame_set(frame)
        ahead = _de_leva_com_forward_of_ankles(obj, truth)
        if ahead <= 0.01:  # only frames whose centre of mass is ahead of the ankles
            continue
        r = zoo_readout.Reading(obj, truth, scene)
        if checked == 0:
            _real_masses(p, r, SEGMENT_KEYS)
            labels = {b.name: [a for pair in b.actions for a in pair] for b in r.rig.bones}
            for bone, wrong in (
                ("LeftShoulder", "trunk_"),
                ("LeftToeBase", "ankle_"),
                ("LeftFingerBase", "wrist_"),
            ):
                bad = [a for a in labels.get(bone, []) if a.startswith(wrong)]
                p.check(not bad, f"{bone} labelled {sorted(set(bad))}")
        for s in zoo.SIDES:
            a = r.joint("ankle", s)
            # The torque standing is the plantarflexors': the strength it is divided by is
            # theirs, at least 72 N m over -15..15 deg (Anderson 2007: 122 cos(1.391 (theta
            # - 23.4))), not the dorsiflexors' 43 N m peak nor the generic 50.
            top = a.top()
            st = a.strength.get(top, 0.0)
            p.check(
                st > 60.0,
                f"frame {frame} ankle.{s} ({a.bone}): the standing torque is divided by "
                f"{st:.1f} N m ({top}); carried {_acts(a)}",
            )
            plantar += a.actions.get("ankle_plantarflexion", 0.0)
            dorsi += a.actions.get("ankle_dorsiflexion", 0.0)
            p.check(
                a.moment[0] > 0.0,
                f"frame {frame} ankle.{s}: CoM {ahead * 100:.1f} cm ahead of the ankles but "
                f"the muscle moment {_fmt(a.moment)} is not plantarflexion",
            )
        checked += 1
    p.check(checked >= 2, f"only {checked} standing frames with the CoM ahead of the ankles")
    p.check(
        plantar > 5.0 * max(dorsi, 1e-9) and plantar > 10.0,
        f"standing: plantarflexors carry {plantar:.1f} N m, dorsiflexors {dorsi:.1f} "
        f"(summed over {checked} frames and both ankles)",
    )
    p.done()


BOXING_NAMES = {"Hips": "trunk", "Ab": "trunk", "Chest": "trunk", "Neck": "neck", "Head": "head"}
for _s, _side in (("L", "Left"), ("R", "Right")):
    BOXING_NAMES.update(
        {
            f"{_side}Collar": f"clavicle.{_s}",
            f"{_side}Shoulder": f"upper_arm.{_s}",
            f"{_side}Elbow": f"forearm.{_s}",
            f"{_side}Wrist": f"hand.{_s}",
            f"{_side}Hip": f"thigh.{_s}",
            f"{_side}Knee": f"shank.{_s}",
            f"{_side}Ankle": f"foot.{_s}",
            f"{_side}Toes": f"toes.{_s}",
        }
    )


@pytest.mark.skipif(not os.path.exists(BOXING), reason="assimp-testmodels not installed")
def test_joint_named_bvh_masses_and_the_arms_statics():
    """Boxing_Toes.bvh: LeftShoulder is the upper arm. At frame 1 the shoulder's muscle
    moment is the weight moment of the upper arm, forearm and hand (de Leva on its bones)."""
    _fresh()
    obj = zoo.import_bvh(BOXING)
    truth = zoo.truth_by_names(obj, BOXING_NAMES, (1, 0, 0), (0, -1, 0), (0, 0, 1))
    zoo.set_supports(obj, truth, zoo.SIDES)
    bpy.context.scene.frame_set(1)
    r = zoo_readout.Reading(obj, truth)
    p = Problems(("joint_named", "Boxing_Toes.bvh", "frame 1"))
    _real_masses(p, r, SEGMENT_KEYS)
    mw = np.array(obj.matrix_world)
    for s, side in (("L", "Left"), ("R", "Right")):
        o = (mw @ np.append(np.array(obj.pose.bones[f"{side}Shoulder"].head), 1))[:3]
        want = np.zeros(3)
        for bone, seg in (
            (f"{side}Shoulder", "upper_arm"),
            (f"{side}Elbow", "forearm"),
            (f"{side}Wrist", "hand"),
        ):
            pb = obj.pose.bones[bone]
            h = (mw @ np.append(np.array(pb.head), 1))[:3]
            t = (mw @ np.append(np.array(pb.tail), 1))[:3]
            com = next(c for n, _, _, c, _ in zoo.DE_LEVA if n == seg) / 100.0
            c = h + com * (t - h)
            want += zoo.MASS_SHARE[seg] * zoo.BODY_MASS * zoo.G * np.cross(c - o, (0, 0, 1.0))
        got = r.joint("shoulder", s).moment
        _check_moment(p, f"shoulder.{s}", got, truth.body(want), tol=0.05)
    p.done()
