"""The one module that reads armatures: rest bones, dofs, limits, masses, loads, goals.

Blender applies a pose bone's rotation in the bone's rest frame (``bone.matrix_local``,
Y along the bone), so the dof axes in armature rest space are the columns of that frame,
outermost first (core/euler.py). Quaternion and axis-angle bones become three dofs in
Euler order XYZ; pose_writer converts back to their own mode.
"""

import math

import numpy as np
from mathutils import Euler, Matrix, Vector

from . import body_map_props, compat, scene_inputs
from .core import (
    anatomical_rotation,
    anthropometry,
    body_map,
    body_map_overrides,
    euler,
    joint_actions,
    rotation_channels,
)
from .core.rig_model import LoadSpec, ModelBone, RigModel, TaskSpec

UNLIMITED = (-2.0 * math.pi, 2.0 * math.pi)
G = 9.81


def armature_scale(obj, scene) -> float:
    """Metres per armature-space unit: object scale times the scene's unit scale."""
    s = obj.matrix_world.to_scale()
    unit = scene.unit_settings.scale_length if scene.unit_settings.system != "NONE" else 1.0
    return float((abs(s.x) * abs(s.y) * abs(s.z)) ** (1.0 / 3.0)) * float(unit or 1.0)


def gravity(obj) -> tuple:
    """World gravity (0, 0, -9.81) expressed in the armature's (rotated) frame."""
    return compat.world_to_object(obj, (0.0, 0.0, -G))


def _ordered_bones(arm):
    """Bones parents first (the core needs every parent before its children)."""
    out = []

    def visit(b):
        out.append(b)
        for c in b.children:
            visit(c)

    for b in arm.bones:
        if b.parent is None:
            visit(b)
    return out


def _limits(pbone, letters):
    lim_con = None
    for c in pbone.constraints:
        if c.type == "LIMIT_ROTATION" and not c.mute and c.owner_space == "LOCAL":
            lim_con = c
            break
    out = []
    for a in letters:
        ax = a.lower()
        if lim_con is not None and getattr(lim_con, f"use_limit_{ax}"):
            out.append((getattr(lim_con, f"min_{ax}"), getattr(lim_con, f"max_{ax}")))
        elif getattr(pbone, f"use_ik_limit_{ax}"):
            out.append((getattr(pbone, f"ik_min_{ax}"), getattr(pbone, f"ik_max_{ax}")))
        else:
            out.append(UNLIMITED)
    return out


def _axis_letters(pbone) -> list:
    order = pbone.rotation_mode
    if order in ("QUATERNION", "AXIS_ANGLE"):
        order = euler.QUATERNION_ORDER
    return euler.unlocked_axes(order, tuple(pbone.lock_rotation))


def _bone_props(pbone):
    # Reading a PointerProperty creates its ID property: check first, so that reading a
    # rig never changes the file (a cancelled bake must leave it bit-identical).
    return compat.addon_props(pbone)


def _object_props(ob):
    return compat.addon_props(ob)


def _parse_actions(text: str) -> dict:
    """Per-bone override "X+=elbow_flexion X-=elbow_extension" -> {("X", "+"): action}."""
    out = {}
    for item in text.replace(",", " ").split():
        if "=" in item:
            k, v = item.split("=", 1)
            if len(k) == 2 and k[0].upper() in "XYZ" and k[1] in "+-":
                out[(k[0].upper(), k[1])] = v.strip()
    return out


def rest_bones(obj, scene) -> tuple:
    """(Blender bones parents first, their RestBones in metres, armature rest space)."""
    s = armature_scale(obj, scene)
    bones = _ordered_bones(obj.data)
    index = {b.name: i for i, b in enumerate(bones)}
    rest = [
        body_map.RestBone(
            b.name,
            index[b.parent.name] if b.parent else -1,
            tuple(s * v for v in b.head_local),
            tuple(s * v for v in b.tail_local),
            bool(b.use_deform),
        )
        for b in bones
    ]
    return bones, rest


def read_body_map(obj, scene, use_stored=True) -> tuple:
    """(bones, rest bones, BodyMap): the map by structure, with the fields edited in the
    map stored on the armature winning (``use_stored``; body_map_props). A stored field
    naming a bone the armature no longer has is an error naming the field and the bone."""
    bones, rest = rest_bones(obj, scene)
    body = body_map.build_body_map(rest, gravity=gravity(obj))
    if use_stored:
        stale = body_map_props.stale_fields(obj.data)
        edits = body_map_props.stored_edits(obj.data)
        edits.update(stale)  # a stale field that was not edited is stale all the same
        body = body_map_overrides.apply(body, rest, edits, armature=obj.name)
    return bones, rest, body


def read_rig(obj, scene, body_mass=75.0, sex="male", com_priority=None) -> RigModel:
    """Rest model of armature object ``obj`` (at the current frame for load positions).

    ``com_priority``: an int adds a centre-of-mass task (CoM over the supports) at that
    priority level when the rig has supports; None: no CoM task.

    Four steps: check the armature; the body map and de Leva's masses over it (who is
    which segment); each bone's dofs and their anatomical actions (``_model_bone``); the
    scene's loads, supports and goals.
    """
    if obj is None or obj.type != "ARMATURE":
        raise ValueError(f"{getattr(obj, 'name', obj)!r} is not an armature")
    scene_inputs.check_armature(obj)  # 0 dofs, bad bone settings: an error before any frame
    s = armature_scale(obj, scene)
    bones, rest, body = read_body_map(obj, scene)
    index = {b.name: i for i, b in enumerate(bones)}
    masses = anthropometry.map_masses(rest, body, body_mass, sex)
    model_bones = [
        _model_bone(obj, b, i, rest, body, bm)
        for i, (b, bm) in enumerate(zip(bones, masses.bones, strict=True))
    ]
    rig = RigModel(
        armature=obj.name,
        scale=s,
        bones=model_bones,
        unmapped=[n for n in masses.unmapped if not _user_mass(obj, n)],
        missing_segments=masses.missing_segments,
        body_mass=body_mass,
        humanoid=body.humanoid,
        body_notes=list(body.notes),
        body_up=tuple(float(v) for v in body.frame.up),
        body_forward=tuple(float(v) for v in body.frame.forward),
        body_left=tuple(float(v) for v in body.frame.left),
    )
    rig.loads = _loads(obj, scene, index, s)
    rig.supports = _supports(obj, bones, s)
    rig.tasks = _tasks(obj, scene, index, s, bones)
    if com_priority is not None and rig.supports:
        rig.tasks.append(_com_task(com_priority))
    return rig


def _model_bone(obj, b, i, rest, body, bm) -> ModelBone:
    """Bone ``i``: its mass (de Leva's share, or the user's), its dofs and their actions."""
    pb = obj.pose.bones[b.name]
    props = _bone_props(pb)
    mass, com, com_point, note = bm.mass, bm.com, bm.com_point, bm.note
    if props is not None and props.mass_override:
        mass, com, com_point, note = props.mass, props.com, None, "set by user"
    override = _parse_actions(props.strength_actions) if props is not None else {}
    part = body.bones[i]
    letters, axes, limits, pairs, action_notes, dof_frame, torque_frame = _dofs(
        pb, b, i, rest, body, props
    )
    actions = [
        (override.get((a, "+"), plus), override.get((a, "-"), minus))
        for a, (plus, minus) in zip(letters, pairs, strict=True)
    ]
    bi = rest[i]
    return ModelBone(
        name=b.name,
        parent=bi.parent,
        head=bi.head,
        tail=bi.tail,
        rotation_mode=pb.rotation_mode,
        axis_labels=letters,
        axes=axes,
        limits=limits,
        mass=mass,
        com=com,
        com_point=com_point,
        segment=bm.segment,
        role=bm.role,
        joint=part.joint,
        actions=actions,
        mass_note=note,
        part=part.part,
        side=part.side,
        action_notes=action_notes,
        dof_frame=dof_frame,
        torque_frame=torque_frame,
    )


def _dofs(pb, b, i, rest, body, props) -> tuple:
    """(letters, axes, limits, action pairs, notes, dof frame, torque frame) of bone ``i``.

    A bone with three free channels of an anatomical joint turns about the joint's
    anatomical axes (joint_actions.ball_joint_dofs); each dof takes the limit of its
    nearest channel when within ~25 deg of it (docs/STRENGTH.md, "Anatomical dofs"), else
    none. Other bones keep their channel axes, each labelled by its nearest anatomical axis.
    """
    letters = _axis_letters(pb) if (props is None or props.enabled) else []
    frame = b.matrix_local.to_3x3()
    axes = [tuple(frame.col[euler.AXIS_INDEX[a]].normalized()) for a in letters]
    part = body.bones[i]
    where = dict(
        first_of_segment=_first_of_segment(body, rest, i),
        attached=part.attached,
        helper=part.role == "helper",
    )
    bi = rest[i]
    rest_dir = np.subtract(bi.tail, bi.head)
    ball = None
    if len(letters) == 3:
        cols = [tuple(frame.col[k].normalized()) for k in range(3)]
        parent_dir = None
        if bi.parent >= 0:
            pa = rest[bi.parent]
            parent_dir = np.subtract(pa.tail, pa.head)
        ball = joint_actions.ball_joint_dofs(
            part.part,
            body.frame,
            part.side,
            rest_dir,
            cols,
            parent_direction=parent_dir,
            **where,
        )
    if ball is None:
        pairs, notes = joint_actions.dof_actions(
            part.part, body.frame, part.side, rest_dir, axes, **where
        )
        return letters, axes, _limits(pb, letters), pairs, notes, None, None
    letters = ball["letters"]
    limits = [
        lim if c >= joint_actions.CONFIDENT else UNLIMITED
        for lim, c in zip(_limits(pb, letters), ball["cos"], strict=True)
    ]
    notes = list(ball["notes"])
    return (
        letters,
        ball["axes"],
        limits,
        ball["actions"],
        notes,
        ball["frame"],
        ball["torque_frame"],
    )


def _com_task(priority) -> TaskSpec:
    """The centre-of-mass task: the CoM over the supports, at ``priority``."""
    return TaskSpec(
        name="centre_of_mass",
        bone=-1,
        rest_point=(0.0, 0.0, 0.0),
        priority=int(priority),
        weight=1.0,
        target_object="",
        source="com",
        kind="com",
    )


def _first_of_segment(body, bones, i) -> bool:
    """The proximal bone of its segment (its parent is of another part or side): the one
    that turns at the joint; the others turn inside the segment."""
    part = body.bones[i]
    j = bones[i].parent
    while j >= 0 and body.bones[j].part is None:
        j = bones[j].parent
    if j < 0:
        return True
    up = body.bones[j]
    return not (up.part == part.part and up.side == part.side and part.part in body_map.LIMB_PARTS)


def _user_mass(obj, name) -> bool:
    props = _bone_props(obj.pose.bones[name])
    return props is not None and props.mass_override


def _rest_point(obj, ob) -> Vector:
    """Where a bone-parented object sits when its bone is at rest (armature space).

    Taken from the parent relation itself (bone tail, parent inverse, the object's own
    transform), not by carrying the posed world position back through the posed bone:
    that round trip through float32 matrices moves the point by ~1e-7 m with the pose on
    show, and the evaluation must not depend on which frame it was started at.
    """
    bone = obj.data.bones[ob.parent_bone]
    at_tail = Matrix.Translation((0.0, bone.length, 0.0))
    return (bone.matrix_local @ at_tail @ ob.matrix_parent_inverse @ ob.matrix_basis).translation


# The property readers live in scene_inputs (the one validating reader); these names stay
# importable from here.
LOAD_PROP = scene_inputs.LOAD_PROP
FORCE_PROP = scene_inputs.FORCE_PROP
FORCE_DIRECTION_PROP = scene_inputs.FORCE_DIRECTION_PROP
LOAD_PATHS = (f'["{LOAD_PROP}"]', f'["{FORCE_PROP}"]', f'["{FORCE_DIRECTION_PROP}"]')
ADDON_LOAD_PATHS = ("halfjoint.load_kg", "halfjoint.force_n", "halfjoint.force_direction")
load_mass = scene_inputs.load_mass
external_force = scene_inputs.external_force


def _animated_paths(ob) -> set:
    adt = ob.animation_data
    return {fc.data_path for fc in compat.fcurves_read(adt.action if adt else None)}


def _is_load(ob) -> bool:
    """A mass or a force is set on the object, now or by keys at other frames."""
    props = _object_props(ob)
    if props is not None and (
        props.load_kg > 0.0 or props.force_n != 0.0 or set(ADDON_LOAD_PATHS) & _animated_paths(ob)
    ):
        return True
    return LOAD_PROP in ob.keys() or FORCE_PROP in ob.keys()


def _loads(obj, scene, index, s):
    out = []
    for ob in scene.objects:
        if ob.parent is not obj or ob.parent_type != "BONE":
            continue
        if not _is_load(ob):
            continue
        if ob.parent_bone not in index:
            raise ValueError(
                f"object {ob.name!r}: a load parented to bone {ob.parent_bone!r}, which "
                f"armature {obj.name!r} does not have"
            )
        m = load_mass(ob)  # checked here too: a bad value is reported before any frame
        external_force(ob)
        p = _rest_point(obj, ob)
        out.append(LoadSpec(ob.name, index[ob.parent_bone], tuple(s * v for v in p), m))
    return out


def read_load_forces(obj, scene, rig: RigModel, g=None) -> list:
    """Each load's force at the current frame (N, the armature's frame): its mass under
    gravity (``g``, the armature-frame gravity if the caller has it) plus its external
    force. Masses and forces may be keyed (a box picked up)."""
    g = Vector(g if g is not None else gravity(obj))
    out = []
    for ld in rig.loads:
        ob = scene.objects.get(ld.name)
        if ob is None:
            raise ValueError(f"load object {ld.name!r} is gone from the scene")
        f = g * load_mass(ob)
        ext = external_force(ob)
        if ext is not None:
            f = f + Vector(compat.world_to_object(obj, ext))
        out.append((f.x, f.y, f.z))
    return out


def load_values_by_hand(ob) -> tuple:
    """The load settings of an object that no F-curve animates (a hand edit changes them
    on every frame); animated ones are left out (they change with the frame)."""
    animated = _animated_paths(ob)
    out = []
    for path, prop in zip(LOAD_PATHS, (LOAD_PROP, FORCE_PROP, FORCE_DIRECTION_PROP), strict=True):
        if path not in animated and prop in ob.keys():
            v = ob[prop]
            out.append((prop, tuple(v) if hasattr(v, "__len__") else v))
    return tuple(out)


def _supports(obj, bones, s):
    out = []
    for i, b in enumerate(bones):
        pb = obj.pose.bones[b.name]
        if scene_inputs.is_support(pb):
            mid = (b.head_local + b.tail_local) / 2.0
            out.append((i, tuple(s * v for v in mid)))
    return out


def _chain(bones, index, name, chain_count) -> list:
    """Model bone indices an IK constraint on ``name`` moves: the bone and its parents,
    ``chain_count`` bones in all (0: up to the root)."""
    out = []
    b = bones[index[name]]
    while b is not None and (chain_count <= 0 or len(out) < chain_count):
        out.append(index[b.name])
        b = b.parent
    return out


def _tasks(obj, scene, index, s, bones):
    out = []
    for pb in obj.pose.bones:
        for c in pb.constraints:
            if c.type != "IK" or c.target is None:
                continue
            b = obj.data.bones[pb.name]
            p = b.tail_local if c.use_tail else b.head_local
            out.append(
                TaskSpec(
                    name=f"{pb.name}:{c.name}",
                    bone=index[pb.name],
                    rest_point=tuple(s * v for v in p),
                    priority=1,
                    weight=float(c.weight),
                    target_object=c.target.name,
                    target_bone=scene_inputs.ik_subtarget(pb, c),
                    source="ik",
                    constraint=c.name,
                    chain_count=int(c.chain_count),
                    chain=_chain(bones, index, pb.name, int(c.chain_count)),
                )
            )
    for ob in scene.objects:
        goal = scene_inputs.goal_for(ob, obj, scene)
        if goal is None:
            continue
        bone, prio, weight, chain_count = goal
        b = obj.data.bones[bone]
        out.append(
            TaskSpec(
                name=f"{bone}:{ob.name}",
                bone=index[bone],
                rest_point=tuple(s * v for v in b.tail_local),
                priority=prio,
                weight=weight,
                target_object=ob.name,
                # Like an IK constraint: the bone and its parents (chain_count bones, 0: to
                # the root), so that the planar-chain rule sees the shoulder and elbow.
                chain_count=chain_count,
                chain=_chain(bones, index, bone, chain_count),
            )
        )
    return out


def read_targets(obj, scene, rig: RigModel) -> list:
    """Task targets at the current frame, model frame (armature space, metres)."""
    inv = obj.matrix_world.inverted()
    out = []
    for t in rig.tasks:
        if t.kind == "com":
            out.append("supports")  # the centre of the support points, kept by the core
            continue
        ob = scene.objects.get(t.target_object)
        if ob is None:
            out.append(None)
            continue
        if t.target_bone and ob.type == "ARMATURE" and t.target_bone in ob.pose.bones:
            w = ob.matrix_world @ ob.pose.bones[t.target_bone].head
        else:
            w = ob.matrix_world.translation
        p = inv @ w
        out.append(tuple(rig.scale * v for v in p))
    return out


def channel_values(pb, mode) -> tuple:
    """The values of a pose bone's rotation channel in ``mode`` (3 or 4 floats)."""
    return tuple(getattr(pb, rotation_channels.attribute(mode)))


def read_pose(obj, rig: RigModel, previous=None) -> np.ndarray:
    """Current pose bone rotations as model angles (n_dofs,), radians.

    Anatomical ball joints (``dof_frame``): core/anatomical_rotation.py eq. (2), all such
    bones in one vectorised call, each continuous with ``previous`` (the last frame's
    angles) when given. Other bones: their Euler channels by letter (quaternion and
    axis-angle bones through Euler XYZ, continuous with ``previous``).
    """
    q = np.zeros(rig.n_dofs)
    d = 0
    anat = {}  # rotation mode -> [(first dof, frame, channel values)]
    for i, b in enumerate(rig.bones):
        n = len(b.axis_labels)
        if not n:
            continue
        pb = obj.pose.bones[b.name]
        if b.dof_frame is not None:
            anat.setdefault(b.rotation_mode, []).append(
                (d, b.dof_frame, channel_values(pb, b.rotation_mode))
            )
            d += n
            continue
        if b.rotation_mode in ("QUATERNION", "AXIS_ANGLE"):
            if b.rotation_mode == "QUATERNION":
                quat = pb.rotation_quaternion.normalized()
            else:
                w = pb.rotation_axis_angle
                axis = Vector(w[1:])
                axis = axis.normalized() if axis.length > 0.0 else Vector((0.0, 1.0, 0.0))
                quat = Matrix.Rotation(w[0], 3, axis).to_quaternion()
            ref = None
            if previous is not None:
                ref = Euler(_bone_xyz(previous, rig, i), euler.QUATERNION_ORDER)
            e = quat.to_euler(euler.QUATERNION_ORDER, ref) if ref else quat.to_euler("XYZ")
        else:
            e = pb.rotation_euler
        for a in b.axis_labels:
            q[d] = e[euler.AXIS_INDEX[a]]
            d += 1
    for mode, items in anat.items():
        first = np.array([it[0] for it in items])
        cols = first[:, None] + np.arange(3)
        r = anatomical_rotation.channel_matrices(mode, [it[2] for it in items])
        ref = None if previous is None else np.asarray(previous, dtype=float)[cols]
        q[cols] = anatomical_rotation.angles_from_local([it[1] for it in items], r, ref)
    return q


def _bone_xyz(q, rig, bone_index):
    vals = [0.0, 0.0, 0.0]
    d = sum(len(b.axis_labels) for b in rig.bones[:bone_index])
    for a in rig.bones[bone_index].axis_labels:
        vals[euler.AXIS_INDEX[a]] = q[d]
        d += 1
    return vals


def ik_constraints(obj, rig: RigModel) -> list:
    """(pose bone, constraint name) of the IK constraints that became tasks."""
    return [(rig.bones[t.bone].name, t.constraint) for t in rig.tasks if t.source == "ik"]


def _channel_attr(bone) -> str:
    return rotation_channels.attribute(bone.rotation_mode)


def _animating_fcurves(obj) -> list:
    """F-curves that set the object's channels on a frame change: action, NLA, drivers."""
    adt = obj.animation_data
    if adt is None:
        return []
    out = compat.fcurves_read(adt.action) + list(adt.drivers)
    for track in adt.nla_tracks:
        if not track.mute:
            for strip in track.strips:
                out += compat.fcurves_read(strip.action)
    return out


def read_unkeyed_channels(obj, rig: RigModel) -> dict:
    """Rotation channels of the model bones that no F-curve animates: {key: value}.

    Keys are ``"bone|attribute|index"``. A hand edit of such a channel holds on every frame
    (no key overrides it on a frame change), so it changes the whole evaluation; the add-on's
    own live pose writes land in the same channels, so the evaluator tells the two apart by
    remembering what it wrote.
    """
    keyed = set()
    for fc in _animating_fcurves(obj):
        if not fc.mute:
            keyed.add((fc.data_path, fc.array_index))
    out = {}
    for b in rig.bones:
        if not b.axis_labels:
            continue
        pb = obj.pose.bones[b.name]
        attr = _channel_attr(b)
        path = pb.path_from_id(attr)
        for k, v in enumerate(getattr(pb, attr)):
            if (path, k) not in keyed:
                out[f"{b.name}|{attr}|{k}"] = float(v)
    return out
