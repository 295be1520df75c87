"""Renderable fatigue arcs: real scene geometry that every render engine shows.

Draw handlers never reach a final render, so ``make_arcs`` turns the baked fatigue
(keyframed pose-bone properties ``hj_fatigue_<axis><side>``, see bake.PROPERTY_KEYS) into
curve objects in the collection "Fatigue Arcs": per half-joint a semicircle (pi radians) in
the plane perpendicular to the dof's rotation axis, centred on the joint, whose
``bevel_factor_end`` is keyed to the fatigue (1 = the full half circle = exhaustion, paper
Figure 3) and whose material colour is keyed green -> yellow -> red. The two half-joints of a
pair sweep to opposite sides, starting from the limb: ``+`` in the direction the muscle group
drives the angle, ``-`` the other way. Nothing but keyframes and parenting is needed at
render time: no add-on, no handler, no driver.

Which frame keeps the arc around the dof's CURRENT axis: an arc is parented to its own bone
(parent type BONE, origin moved to the bone head), so it follows everything above the dof.
A bone's local rotation is R(a1, q1) R(a2, q2) R(a3, q3), a1 outermost (MODEL.md section 8,
Euler order reversed); dof k's axis lives in the frame after R(a1..ak), so the arc carries
the inverse of the inner rotations R(a_k+1..a3), keyed per frame from the bone's baked
rotation channels. For the innermost dof (and every 1-dof hinge) that is the identity and
no keys are written.
"""

import math
import re

import bpy
from mathutils import Euler, Matrix, Quaternion, Vector

from . import compat, native
from .core import rotation_channels

COLLECTION = "Fatigue Arcs"
ARC_TAG = "hj_arc"  # custom property on every object/data/material this module creates
FATIGUE_PREFIX = "hj_fatigue_"  # bake.PROPERTY_KEYS' fatigue prefix (tests check they agree)
QUATERNION_ORDER = "XYZ"  # core/euler.py: quaternion bones are three dofs in this order
_PATH = re.compile(
    r'^pose\.bones\["((?:[^"\\]|\\.)*)"\]\["' + FATIGUE_PREFIX + r'([XYZ])([+-])"\]$'
)
AXES = {"X": Vector((1, 0, 0)), "Y": Vector((0, 1, 0)), "Z": Vector((0, 0, 1))}
GUIDE_RGB = (0.22, 0.22, 0.22)
OUTLINE_RGB = (0.01, 0.01, 0.012)
OUTLINE_MATERIAL = "ArcOutline"
OUTLINE_PROFILE = "ArcOutlineProfile"
OUTLINE_SCALE = 1.45  # outline tube radius / arc tube radius: a rim of ~20 % each side
EMISSION = 0.8  # emission strength of the arcs in Eevee and Cycles (diffuse adds light)
N_POINTS = 33  # poly points on a semicircle: smooth at review resolutions
RADIUS_OF_LENGTH = 1.0  # arc radius / segment length (640x360: the top 3 arcs >= 1,500 px)
RADIUS_MIN, RADIUS_MAX = 0.22, 0.36  # metres (Blender units of a metre-scaled rig)
THICKNESS_OF_RADIUS = 0.2  # tube radius / arc radius when no thickness is given
LINEAR = 1  # index of 'LINEAR' in Keyframe.interpolation's items


def fatigue_color(f: float) -> tuple:
    """The one fatigue colour ramp, the viewport arcs' (halfjoint.fatigue_color)."""
    return native.require().fatigue_color(f)


# --------------------------------------------------------------------------- reading


def fatigue_curves(obj) -> dict:
    """{(bone, axis, side): fcurve} of the baked fatigue on ``obj``'s current action."""
    adt = obj.animation_data if obj is not None else None
    out = {}
    for fc in compat.all_fcurves(adt.action if adt else None):
        m = _PATH.match(fc.data_path)
        if m:
            bone = m.group(1).replace('\\"', '"').replace("\\\\", "\\")
            out[(bone, m.group(2), m.group(3))] = fc
    return out


def find_baked_armature(scene):
    """The scene's armature with baked fatigue: scene.halfjoint.armature first, else any."""
    cands = []
    props = getattr(scene, "halfjoint", None)
    if props is not None and getattr(props, "armature", None) is not None:
        cands.append(props.armature)
    cands += [o for o in scene.objects if o.type == "ARMATURE" and o not in cands]
    for obj in cands:
        if fatigue_curves(obj):
            return obj
    return None


def fatigue_at(obj, frame: float, curves=None) -> dict:
    """{(bone, axis, side): fatigue} evaluated from the baked keys at ``frame``."""
    curves = curves if curves is not None else fatigue_curves(obj)
    return {k: min(max(fc.evaluate(frame), 0.0), 1.0) for k, fc in curves.items()}


def most_fatigued(obj, frame: float, curves=None):
    """((bone, axis, side), fatigue) of the most fatigued half-joint, or (None, 0.0)."""
    vals = fatigue_at(obj, frame, curves)
    if not vals:
        return None, 0.0
    key = max(sorted(vals), key=lambda k: vals[k])  # sorted: ties resolve the same way
    return key, vals[key]


# --------------------------------------------------------------------------- geometry


def _rotation_order(pbone) -> str:
    mode = pbone.rotation_mode
    return mode if mode in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX") else QUATERNION_ORDER


def _channel_curves(obj, bone):
    """(attribute, {index: fcurve}) of a pose bone's rotation channel in the current action."""
    pb = obj.pose.bones[bone]
    attr = rotation_channels.attribute(pb.rotation_mode)
    path = f'pose.bones["{bpy.utils.escape_identifier(bone)}"].{attr}'
    adt = obj.animation_data
    curves = {fc.array_index: fc for fc in compat.all_fcurves(adt.action if adt else None)
              if fc.data_path == path}  # fmt: skip
    return attr, curves


def _bone_euler(pb, attr, curves, frame) -> Euler:
    """The bone's local rotation at ``frame`` as an Euler in the order its dofs use."""
    vals = list(getattr(pb, attr))
    for i, fc in curves.items():
        vals[i] = fc.evaluate(frame)
    order = _rotation_order(pb)
    if attr == "rotation_euler":
        return Euler(vals[:3], order)
    if attr == "rotation_quaternion":
        q = Quaternion(vals)
    else:
        q = Quaternion(Vector(vals[1:4]) if Vector(vals[1:4]).length else (0, 0, 1), vals[0])
    return q.normalized().to_euler(order)


def _inner_inverse(eul: Euler, axis: str) -> Matrix:
    """Inverse of the rotations applied before (inside) ``axis`` in the Euler's order.

    Order "XYZ" applies X first: R = Rz Ry Rx; the frame of dof Y is R' = Rz Ry, and in
    bone space R^-1 R' = Rx^-1.
    """
    m = Matrix.Identity(3)
    for a in eul.order:
        if a == axis:
            break
        m = m @ Matrix.Rotation(-eul["XYZ".index(a)], 3, a)
    return m


def _semicircle(axis: Vector, start: Vector, radius: float, sign: float) -> list:
    side = axis.cross(start)
    pts = []
    for i in range(N_POINTS):
        t = sign * math.pi * i / (N_POINTS - 1)
        pts.append(radius * (math.cos(t) * start + math.sin(t) * side))
    return pts


def _curve(name, pts, depth, cyclic=False):
    cu = bpy.data.curves.new(name, "CURVE")
    cu.dimensions = "3D"
    cu.bevel_depth = depth
    cu.bevel_resolution = 2
    cu.use_fill_caps = True
    # Map the bevel factors over the spline's length so fatigue f shows f * pi radians.
    cu.bevel_factor_mapping_start = "SPLINE"
    cu.bevel_factor_mapping_end = "SPLINE"
    sp = cu.splines.new("POLY")
    sp.points.add(len(pts) - 1)
    for p, v in zip(sp.points, pts, strict=True):
        p.co = (v.x, v.y, v.z, 1.0)
    sp.use_cyclic_u = cyclic
    cu[ARC_TAG] = 1
    return cu


def emissive_material(name, rgb, tag):
    """(material, node tree, output, emission) of a new material tagged ``tag`` (so the
    removers find it): ``diffuse_color`` for Workbench (MATERIAL colour mode), an Emission
    node of the same colour into the output for Eevee and Cycles, casting no shadow."""
    mat = bpy.data.materials.new(name)
    mat[tag] = 1
    mat.diffuse_color = (*rgb, 1.0)
    nt = compat.ensure_node_tree(mat)
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.name = "Emission"
    em.inputs["Color"].default_value = (*rgb, 1.0)
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    compat.cast_no_shadow(mat)
    return mat, nt, out, em


def _material(name, rgb, emission=EMISSION):
    """Shaded and emissive: lit by the scene (a tube reads as round) and glowing enough to
    keep its keyed colour in a dark corner. Workbench uses ``diffuse_color`` (MATERIAL
    colour mode); Eevee and Cycles the node tree: Diffuse + Emission of the same colour."""
    mat, nt, out, em = emissive_material(name, rgb, ARC_TAG)
    em.inputs["Strength"].default_value = emission
    shade = nt.nodes.new("ShaderNodeBsdfDiffuse")
    shade.name = "Shade"
    shade.inputs["Color"].default_value = (*rgb, 1.0)
    add = nt.nodes.new("ShaderNodeAddShader")
    nt.links.new(shade.outputs["BSDF"], add.inputs[0])
    nt.links.new(em.outputs["Emission"], add.inputs[1])
    nt.links.new(add.outputs["Shader"], out.inputs["Surface"])  # replaces Emission's link
    return mat


def _outline_material():
    """The dark hull around every arc: its faces point inwards (the spline runs backwards)
    and front faces are culled (Workbench, Eevee; Cycles by the Backfacing mix), so only
    the far wall shows, as a dark rim around the coloured tube, on any background."""
    mat = bpy.data.materials.get(OUTLINE_MATERIAL)
    if mat is not None and mat.get(ARC_TAG):
        return mat
    mat = bpy.data.materials.new(OUTLINE_MATERIAL)
    mat[ARC_TAG] = 1
    mat.diffuse_color = (*OUTLINE_RGB, 1.0)
    mat.use_backface_culling = True
    nt = compat.ensure_node_tree(mat)
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    dark = nt.nodes.new("ShaderNodeEmission")
    dark.inputs["Color"].default_value = (*OUTLINE_RGB, 1.0)
    clear = nt.nodes.new("ShaderNodeBsdfTransparent")
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
    nt.links.new(dark.outputs["Emission"], mix.inputs[1])
    nt.links.new(clear.outputs["BSDF"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    compat.cast_no_shadow(mat)
    return mat


def _fcurve(id_data, path, index=0):
    """An F-curve on ``id_data``'s own action (created, tagged); Blender 3.4 to 5.x."""
    adt = id_data.animation_data
    new = adt is None or adt.action is None
    fc, act = compat.fcurve_ensure(id_data, path, index, new_action_name=f"HJArc.{id_data.name}")
    if new:
        act[ARC_TAG] = 1
    return fc


def _set_keys(fc, frames, values):
    n = len(frames)
    fc.keyframe_points.clear()
    fc.keyframe_points.add(n)
    co = [0.0] * (2 * n)
    co[0::2] = [float(f) for f in frames]
    co[1::2] = [float(v) for v in values]
    fc.keyframe_points.foreach_set("co", co)
    fc.keyframe_points.foreach_set("interpolation", [LINEAR] * n)
    fc.update()


def _radius(bone, k, radius_scale):
    """Arc radius from the segment's length: big enough to read on a full body at review
    resolution, within [RADIUS_MIN, RADIUS_MAX] so a short hand bone still gets a visible
    arc and a long thigh's does not swallow the body."""
    base = min(max(RADIUS_OF_LENGTH * bone.length, RADIUS_MIN), RADIUS_MAX) * radius_scale
    return base * (1.0 + 0.14 * k)  # several dofs of one bone: nested, never overlapping


def _parent(obj_arc, arm, bone_name):
    obj_arc.parent = arm
    obj_arc.parent_type = "BONE"
    obj_arc.parent_bone = bone_name
    # BONE parenting is relative to the tail; move the origin back to the joint (the head).
    obj_arc.matrix_parent_inverse = Matrix.Translation((0, -arm.data.bones[bone_name].length, 0))
    obj_arc.location = (0, 0, 0)


# --------------------------------------------------------------------------- public


def arcs_collection(scene, create=True):
    col = bpy.data.collections.get(COLLECTION)
    if col is None and create:
        col = bpy.data.collections.new(COLLECTION)
        col[ARC_TAG] = 1
    if col is not None and create and col.name not in scene.collection.children:
        scene.collection.children.link(col)
    return col


def make_arcs(
    scene, arm, radius_scale=1.0, thickness=None, guide=True, min_peak=0.0, outline=False
) -> list:
    """Creates (replacing earlier ones) the arc objects for ``arm``'s baked fatigue.

    ``thickness``: tube radius in metres; None sizes it from the arc radius
    (THICKNESS_OF_RADIUS). ``outline`` adds the dark hull (``_outline_material``) around
    each arc (it shows as a rim only with back faces culled: ``show_arc_colours`` sets
    that for Workbench). ``min_peak`` leaves out the pairs whose half-joints never exceed that fatigue
    (a full body has dozens of dofs; most stay near zero and only clutter a review).
    """
    curves = fatigue_curves(arm)
    if not curves:
        raise ValueError(
            f"armature {arm.name!r} has no baked fatigue (no '{FATIGUE_PREFIX}*' keys): "
            "bake first (bpy.ops.halfjoint.bake or scripts/halfjoint bake)"
        )
    remove_arcs(scene)
    col = arcs_collection(scene)
    guide_mat = None
    created = []
    by_bone = {}
    peak = {}
    for (bone, axis, _side), fc in curves.items():
        top = max((kp.co[1] for kp in fc.keyframe_points), default=0.0)
        peak[(bone, axis)] = max(peak.get((bone, axis), 0.0), top)
    for bone, axis, side in sorted(curves):
        if bone in arm.pose.bones and (min_peak <= 0.0 or peak[(bone, axis)] > min_peak):
            by_bone.setdefault(bone, {}).setdefault(axis, []).append(side)
    for bone, dofs in by_bone.items():
        pb = arm.pose.bones[bone]
        order = _rotation_order(pb)
        attr, chan = _channel_curves(arm, bone)
        # Nest radii outermost dof inside, in the model's outermost-first order.
        for k, axis in enumerate(a for a in reversed(order) if a in dofs):
            a = AXES[axis]
            start = Vector((0, 0, 1)) if axis == "Y" else Vector((0, 1, 0))
            r = _radius(arm.data.bones[bone], k, radius_scale)
            depth = thickness if thickness is not None else THICKNESS_OF_RADIUS * r
            objs = []
            for side in sorted(dofs[axis]):
                fc_src = curves[(bone, axis, side)]
                name = f"Arc.{bone}.{axis}{side}"
                pts = _semicircle(a, start, r, 1.0 if side == "+" else -1.0)
                cu = _curve(name, pts, depth)
                ob = bpy.data.objects.new(name, cu)
                ob[ARC_TAG] = 1
                ob["hj_half_joint"] = f"{bone}|{axis}|{side}"
                col.objects.link(ob)
                _parent(ob, arm, bone)
                mat = _material(name, fatigue_color(0.0))
                cu.materials.append(mat)
                frames = [kp.co[0] for kp in fc_src.keyframe_points]
                vals = [min(max(kp.co[1], 0.0), 1.0) for kp in fc_src.keyframe_points]
                _set_keys(_fcurve(cu, "bevel_factor_end"), frames, vals)
                cols = [fatigue_color(v) for v in vals]
                for c in range(3):
                    ch = [rgb[c] for rgb in cols]
                    _set_keys(_fcurve(mat, "diffuse_color", c), frames, ch)
                    for node in ("Emission", "Shade"):
                        path = f'nodes["{node}"].inputs[0].default_value'
                        _set_keys(_fcurve(mat.node_tree, path, c), frames, ch)
                objs.append((ob, frames))
                created.append(ob)
                if outline:
                    hull = _outline(name, pts, depth, frames, vals, col)
                    col.objects.link(hull)
                    _parent(hull, arm, bone)
                    objs.append((hull, frames))
                    created.append(hull)
            if guide:
                if guide_mat is None:
                    guide_mat = _material("ArcGuide", GUIDE_RGB)
                pts = _semicircle(a, start, r, 1.0)[:-1] + _semicircle(a, start, r, -1.0)[::-1][:-1]
                cu = _curve(f"ArcGuide.{bone}.{axis}", pts, depth * 0.3, cyclic=True)
                cu.materials.append(guide_mat)
                ob = bpy.data.objects.new(f"ArcGuide.{bone}.{axis}", cu)
                ob[ARC_TAG] = 1
                col.objects.link(ob)
                _parent(ob, arm, bone)
                objs.append((ob, objs[0][1] if objs else []))
                created.append(ob)
            if order.index(axis) > 0 and objs:  # inner rotations exist: key the frame
                _key_axis_frame(arm, pb, attr, chan, axis, objs)
    return created


def _outline_profile(col):
    """The hull's cross-section: a unit circle wound clockwise, so the tube it sweeps has
    inward normals (a plain bevel always points out). Point radii scale it per arc."""
    ob = bpy.data.objects.get(OUTLINE_PROFILE)
    if ob is not None and ob.get(ARC_TAG):
        return ob
    cu = bpy.data.curves.new(OUTLINE_PROFILE, "CURVE")
    cu[ARC_TAG] = 1
    sp = cu.splines.new("POLY")
    n = 12
    sp.points.add(n - 1)
    for i, p in enumerate(sp.points):
        t = 2.0 * math.pi * i / n
        p.co = (math.cos(t), math.sin(t), 0.0, 1.0)
    sp.use_cyclic_u = True
    ob = bpy.data.objects.new(OUTLINE_PROFILE, cu)
    ob[ARC_TAG] = 1
    ob.hide_render = True
    ob.hide_viewport = True
    col.objects.link(ob)
    return ob


def _outline(name, pts, depth, frames, vals, col):
    """The dark hull of one arc: a thicker tube of the same semicircle with inward normals
    (``_outline_profile``), swept over the same f pi as the arc."""
    cu = _curve(f"ArcOutline.{name[4:]}", pts, 0.0)
    cu.bevel_mode = "OBJECT"
    cu.bevel_object = _outline_profile(col)
    for p in cu.splines[0].points:
        p.radius = depth * OUTLINE_SCALE
    cu.materials.append(_outline_material())
    ob = bpy.data.objects.new(cu.name, cu)
    ob[ARC_TAG] = 1
    ob["hj_outline_of"] = name
    _set_keys(_fcurve(cu, "bevel_factor_end"), frames, vals)
    return ob


def _key_axis_frame(arm, pb, attr, chan, axis, objs):
    """Keys the arc's rotation so it stays around the dof's current axis (see module doc)."""
    frames = objs[0][1]
    rots = []
    prev = None
    for f in frames:
        m = _inner_inverse(_bone_euler(pb, attr, chan, f), axis)
        e = m.to_euler("XYZ", prev) if prev is not None else m.to_euler("XYZ")
        rots.append(e)
        prev = e
    if all(abs(v) < 1e-9 for e in rots for v in e):
        return  # inner axes never move: the bone frame is the dof frame
    for ob, _ in objs:
        ob.rotation_mode = "XYZ"
        for c in range(3):
            _set_keys(_fcurve(ob, "rotation_euler", c), frames, [e[c] for e in rots])


def remove_arcs(scene) -> int:
    """Deletes every arc object, its curve, material and actions, and the collection."""
    n = 0
    col = bpy.data.collections.get(COLLECTION)
    for ob in [o for o in bpy.data.objects if o.get(ARC_TAG)]:
        data = ob.data
        adt = ob.animation_data
        act = adt.action if adt else None
        bpy.data.objects.remove(ob)
        n += 1
        if act is not None and act.get(ARC_TAG) and act.users == 0:
            bpy.data.actions.remove(act)
        if data is not None and data.users == 0:
            _remove_curve(data)
    for mat in [m for m in bpy.data.materials if m.get(ARC_TAG) and m.users == 0]:
        for idb in (mat, mat.node_tree):
            adt = idb.animation_data if idb else None
            if adt and adt.action and adt.action.get(ARC_TAG):
                act = adt.action
                adt.action = None
                if act.users == 0:
                    bpy.data.actions.remove(act)
        bpy.data.materials.remove(mat)
    if col is not None:
        bpy.data.collections.remove(col)
    for act in [a for a in bpy.data.actions if a.get(ARC_TAG) and a.users == 0]:
        bpy.data.actions.remove(act)
    return n


def _remove_curve(cu):
    adt = cu.animation_data
    act = adt.action if adt else None
    bpy.data.curves.remove(cu)  # its tagged materials go with the unused-material sweep
    if act is not None and act.users == 0:
        bpy.data.actions.remove(act)


def show_arc_colours(scene) -> None:
    """Workbench shows material colours only in MATERIAL colour mode, and culls back faces
    (the outlines' inner walls) only by the scene-wide setting, not per material."""
    shading = scene.display.shading
    shading.show_backface_culling = True
    if shading.color_type not in ("MATERIAL", "TEXTURE"):
        shading.color_type = "MATERIAL"


# --------------------------------------------------------------------------- operators


def _armature_for(context):
    obj = context.object
    if obj is not None and obj.type == "ARMATURE" and fatigue_curves(obj):
        return obj
    return find_baked_armature(context.scene)


class HALFJOINT_OT_make_render_arcs(bpy.types.Operator):
    """Create renderable fatigue arcs (curves keyed to the baked fatigue) per half-joint"""

    bl_idname = "halfjoint.make_render_arcs"
    bl_label = "Make Render Arcs"
    bl_options = {"REGISTER", "UNDO"}

    radius_scale: bpy.props.FloatProperty(name="Radius scale", default=1.0, min=0.05)
    thickness: bpy.props.FloatProperty(
        name="Thickness",
        default=0.0,
        min=0.0,
        unit="LENGTH",
        description="Tube radius; 0 sizes it from the arc radius (the segment's length)",
    )
    outline: bpy.props.BoolProperty(name="Dark outline", default=True)
    guide: bpy.props.BoolProperty(name="Guide ring", default=True)
    min_peak: bpy.props.FloatProperty(
        name="Minimum peak",
        default=0.0,
        min=0.0,
        max=1.0,
        description="Leave out dofs whose fatigue never exceeds this",
    )

    def execute(self, context):
        arm = _armature_for(context)
        if arm is None:
            self.report({"ERROR"}, "no armature with baked fatigue: bake first")
            return {"CANCELLED"}
        try:
            objs = make_arcs(
                context.scene,
                arm,
                self.radius_scale,
                self.thickness or None,
                self.guide,
                self.min_peak,
                outline=self.outline,
            )
        except ValueError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        show_arc_colours(context.scene)
        self.report({"INFO"}, f"{len(objs)} arc objects in '{COLLECTION}'")
        return {"FINISHED"}


class HALFJOINT_OT_remove_render_arcs(bpy.types.Operator):
    """Remove the renderable fatigue arcs and their collection"""

    bl_idname = "halfjoint.remove_render_arcs"
    bl_label = "Remove Render Arcs"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        n = remove_arcs(context.scene)
        self.report({"INFO"}, f"removed {n} arc objects")
        return {"FINISHED"}


CLASSES = (HALFJOINT_OT_make_render_arcs, HALFJOINT_OT_remove_render_arcs)
