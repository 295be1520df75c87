"""RigModel + settings -> native Skeleton, StrengthModel and Simulation (no bpy).

Settings is any object with the attributes of ``scene.halfjoint`` (properties.py); the CLI
and the tests pass a plain namespace. The native API is bindings/python/expose_*.cpp;
strength angle conventions are docs/STRENGTH.md section 4.
"""

import math

import numpy as np

from . import native

OPTION_NAMES = (
    "factors",
    "integrator",
    "w_rest",
    "w_load",
    "f_guard",
    "beta",
    "comfort_k",
    "v_max",
    "guards",
    "comfort",
    "support_split",
)

# Actions whose angle is Chaffin's (upper arm, forearm) pair: bones = (the bone, its child).
CHAFFIN_ACTIONS = ("shoulder_flexion", "shoulder_extension")
# Actions whose angle is the included angle (parent, bone) plus an offset (STRENGTH.md 4):
# 0 = a straight elbow or knee. The ankle's offset comes from the rest geometry
# (ankle_offset_deg): 0 deg = the foot square to the shank.
INCLUDED_ANGLE_OFFSET = {
    "elbow_flexion": 0.0,
    "elbow_extension": 0.0,
    "knee_flexion": 0.0,
    "knee_extension": 0.0,
}
ANKLE_ACTIONS = ("ankle_dorsiflexion", "ankle_plantarflexion")
# Actions read as a signed angle about the dof (zero = the rest pose), with the action
# whose direction is the positive angle: hip flexion is + in Anderson's convention.
SIGNED_ACTIONS = {"hip_flexion": "hip_flexion", "hip_extension": "hip_flexion"}


def sim_options(settings, has_tasks: bool) -> dict:
    opts = {}
    for name in OPTION_NAMES:
        if hasattr(settings, name):
            v = getattr(settings, name)
            opts[name] = v if isinstance(v, (bool, str)) else float(v)
    # Without goals the animation drives the pose: comfort would move it away from the keys.
    if not has_tasks:
        opts["comfort"] = False
    return opts


# How a shoulder's torques are read (docs/MODEL.md 1.1): "swing", the joint moment on the
# swing-carried anatomical frame; "dof_axes", on the dofs' own axes (MODEL.md 2 as written,
# which loses part of the moment near the joint coordinate system's gimbal lock).
SHOULDER_TORQUES = ("swing", "dof_axes")


def shoulder_torques(settings) -> str:
    """The settings' shoulder torque rule; a clear error for an unknown one."""
    value = str(getattr(settings, "shoulder_torques", "swing") if settings is not None else "swing")
    if value not in SHOULDER_TORQUES:
        raise ValueError(
            f"shoulder_torques: unknown value {value!r} (choose {', '.join(SHOULDER_TORQUES)})"
        )
    return value


def build_skeleton(hj, rig, settings=None):
    use_frames = shoulder_torques(settings) == "swing"
    sk = hj.Skeleton()
    for i, b in enumerate(rig.bones):
        sk.add_bone(
            b.name,
            b.parent,
            b.head,
            b.tail,
            b.axes,
            limits=b.limits if b.axes else None,
            mass=float(b.mass),
            com=float(b.com),
            com_point=b.com_point,
        )
        frame = getattr(b, "torque_frame", None)
        if use_frames and frame is not None:
            sk.set_torque_frame(i, frame[0], frame[1])
    return sk


def _direction(b) -> np.ndarray:
    d = np.asarray(b.tail, dtype=float) - np.asarray(b.head, dtype=float)
    n = np.linalg.norm(d)
    return d / n if n > 0 else d


def _signed_rest_angle(rig, b, k) -> float | None:
    """Signed angle (deg) from the parent's direction to the bone's about dof k, at rest."""
    if b.parent < 0:
        return None
    a = np.asarray(b.axes[k], dtype=float)
    p, d = _direction(rig.bones[b.parent]), _direction(b)
    p, d = p - a * (a @ p), d - a * (a @ d)
    if np.linalg.norm(p) < 1e-9 or np.linalg.norm(d) < 1e-9:
        return None
    return math.degrees(math.atan2(a @ np.cross(p, d), p @ d))


def _chaffin_child(rig, i) -> int | None:
    """The forearm of an upper arm: the first forearm bone below it (twist bones between
    them are skipped), else its only child."""
    below = [i]
    for j, c in enumerate(rig.bones):
        if c.parent in below:
            if c.part == "forearm":
                return j
            below.append(j)
    children = [j for j, c in enumerate(rig.bones) if c.parent == i]
    return children[0] if len(children) == 1 else None


def _angle_deg(u, v) -> float:
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    c = float(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def ankle_offset_deg(rig, i) -> float:
    """Offset that makes the ankle angle read 0 with the foot square to the shank.

    The strength curve reads the included angle (shank, foot bone) + offset. A foot bone
    points from the ankle down to the ball, not along the sole, so "included angle - 90"
    reads about -30 deg on a flat foot. The rest pose is taken as standing with the sole
    flat: the sole runs along the foot bone's horizontal direction (body frame), and the
    rest ankle angle is the shank-to-sole angle - 90 (0 for a vertical shank).
    """
    b = rig.bones[i]
    if b.parent < 0:
        return -90.0
    shank = np.subtract(rig.bones[b.parent].tail, rig.bones[b.parent].head)
    foot = np.subtract(b.tail, b.head)
    up = np.asarray(rig.body_up, dtype=float)
    sole = foot - up * (foot @ up)
    if np.linalg.norm(sole) < 1e-9 or np.linalg.norm(shank) < 1e-12:
        return -90.0
    rest_anatomical = _angle_deg(shank, sole) - 90.0
    return rest_anatomical - _angle_deg(shank, foot)


def strength_assignments(rig) -> list:
    """[(half-joint (bone, axis index, side), action, kwargs)] for StrengthModel.assign.

    "generic" half-joints are left out (the model's default). Which side is flexion comes
    from the rest geometry (core/joint_actions.py) or the bone's override; "passive"
    half-joints are assigned as such (torque, no fatigue).
    """
    out = []
    for i, b in enumerate(rig.bones):
        for k, pair in enumerate(b.actions):
            for side, action in zip(("+", "-"), pair, strict=True):
                if action == "generic":
                    continue
                kw = {}
                if action == "passive":
                    pass
                elif action in ANKLE_ACTIONS:
                    kw["offset_deg"] = ankle_offset_deg(rig, i)
                elif action in CHAFFIN_ACTIONS:
                    child = _chaffin_child(rig, i)
                    if child is not None:
                        kw["bones"] = (b.name, rig.bones[child].name)
                elif action in INCLUDED_ANGLE_OFFSET:
                    kw["offset_deg"] = INCLUDED_ANGLE_OFFSET[action]
                elif action in SIGNED_ACTIONS:
                    rest = _signed_rest_angle(rig, b, k)
                    if rest is not None:
                        # + side is the positive direction of the dof; the angle fed is
                        # always the positive action's (hip flexion), zero at rest.
                        positive = (side == "+") == (action == SIGNED_ACTIONS[action])
                        sign = 1.0 if positive else -1.0
                        kw = {"dof": (b.name, k), "sign": sign, "offset_deg": -sign * rest}
                out.append(((b.name, k, side), action, kw))
    return out


def build_strength(hj, sk, rig, settings, gravity=None):
    """StrengthModel with the population and one action per half-joint.

    Assignments the native model rejects (e.g. a shoulder without a single child bone) keep
    the generic row; they are listed in ``rig.strength_notes``.
    """
    strength = hj.StrengthModel(sk)
    strength.set_population(
        sex=str(getattr(settings, "sex", "male")),
        percentile=float(getattr(settings, "percentile", 50.0)),
        scale=float(getattr(settings, "strength_multiplier", 1.0)),
        body_mass=float(getattr(settings, "body_mass", 75.0)),
    )
    if gravity is not None and any(gravity):
        strength.set_gravity(tuple(float(c) for c in gravity))
    notes = []
    for h, action, kw in strength_assignments(rig):
        try:
            strength.assign(h, action, **kw)
        except (RuntimeError, ValueError) as exc:
            notes.append(f"{h[0]} {h[1]}{h[2]} {action}: {exc} (generic used)")
    rig.strength_notes = notes
    return strength


def task_axes(rig, task) -> tuple:
    """Position rows a goal can use: a planar chain (every dof moving the effector turns
    about one axis n) cannot move along n, so the coordinate axis closest to n is dropped
    (the native solver refuses a level with more rows than dofs)."""
    # Only the bones of the IK chain move for the goal (chain_count; empty: to the root).
    ancestors = set(task.chain)
    i = task.bone
    while not ancestors and i >= 0:
        ancestors.add(i)
        i = rig.bones[i].parent
    axes = [np.asarray(a, dtype=float) for j in sorted(ancestors) for a in rig.bones[j].axes]
    if not axes or len(axes) >= 3:
        return (True, True, True)
    n = axes[0] / np.linalg.norm(axes[0])
    if all(abs(abs(float(n @ (a / np.linalg.norm(a)))) - 1.0) < 1e-6 for a in axes):
        k = int(np.argmax(np.abs(n)))
        if abs(n[k]) > 0.99:
            return tuple(j != k for j in range(3))
    return (True, True, True)


def build(rig, settings, gravity=None):
    """(skeleton, simulation, task ids) for a rig."""
    hj = native.require()
    sk = build_skeleton(hj, rig, settings)
    strength = build_strength(hj, sk, rig, settings, gravity)
    sim = hj.Simulation(sk, strength, **sim_options(settings, bool(rig.tasks)))
    task_ids = []
    for t in rig.tasks:
        if t.kind == "com":
            task_ids.append(sim.add_com_task(t.priority, weight=t.weight))
        else:
            try:
                task_ids.append(
                    sim.add_position_task(
                        t.bone,
                        t.rest_point,
                        t.priority,
                        weight=t.weight,
                        axes=task_axes(rig, t),
                        chain_length=max(int(t.chain_count), 0),
                    )
                )
            except ValueError as exc:  # say which goal (bone:object or bone:constraint)
                what = "IK constraint" if t.source == "ik" else "goal"
                raise ValueError(f"{what} {t.name!r}: {exc}") from None
    return sk, sim, task_ids
