"""Helpers for sample_scenes/make_scenes.py: rigs, primitive bodies, props, camera, light.

Everything is built from fixed numbers (no randomness) with plain ``bpy.data`` calls that
exist unchanged in Blender 3.4 and 4.x, so that the saved files are reproducible and open
in both. Scene-wide conventions: Z up, the character faces -Y, its left (.L) is +X.

Bone rolls: the add-on assumes (core/strength_map.py) that a positive rotation about a
bone's local X is flexion. ``RigBuilder.bone`` takes the world direction that local X must
have and sets the roll from it, so every hinge here flexes with +X.
"""

import math

import bmesh
import bpy
from mathutils import Matrix, Vector

# Property names the add-on reads: the load mass of an object parented to a bone,
# and the support flag of a pose bone (the feet of a standing figure).
LOAD_PROP = "halfjoint_load_kg"
SUPPORT_PROP = "halfjoint_support"
# Simulated seconds per animation second (MODEL.md section 4). Stored both as a plain scene
# custom property and inside the "halfjoint" group that backs scene.halfjoint once the
# add-on registers its PropertyGroup (RNA properties of a PointerProperty live there).
TIME_SCALE_PROP = "halfjoint_time_scale"


def reset_file():
    """An empty file with one scene named ``Scene``; deterministic regardless of startup."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.window.scene if bpy.context.window else bpy.data.scenes[0]
    scene.name = "Scene"
    return scene


def set_addon_settings(scene, armature, time_scale, **extra):
    """scene.halfjoint.armature, .time_scale and ``extra`` settings (e.g. com_task=True),
    with or without the add-on registered."""
    scene[TIME_SCALE_PROP] = float(time_scale)
    values = {"time_scale": float(time_scale), **extra}
    try:
        group = scene.halfjoint  # the add-on is registered: set it through RNA
        for key, value in values.items():
            setattr(group, key, value)
        group.armature = armature
    except AttributeError:
        plain = {k: int(v) if isinstance(v, bool) else v for k, v in values.items()}
        scene["halfjoint"] = {**plain, "armature": armature}


def material(name, rgb, roughness=0.6):
    mat = bpy.data.materials.new(name)
    mat.diffuse_color = (*rgb, 1.0)  # Workbench MATERIAL colour mode
    mat.roughness = roughness
    if bpy.app.version < (5, 0, 0) or mat.node_tree is None:
        mat.use_nodes = True  # always on (and deprecated) from Blender 5.0
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
        bsdf.inputs["Roughness"].default_value = roughness
    return mat


def link(obj, collection):
    collection.objects.link(obj)
    return obj


def new_collection(scene, name):
    col = bpy.data.collections.new(name)
    scene.collection.children.link(col)
    return col


# --------------------------------------------------------------------------- meshes


def _mesh_from_bmesh(name, build):
    bm = bmesh.new()
    build(bm)
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    for poly in me.polygons:
        poly.use_smooth = True
    return me


def sphere_mesh(name="HJ_Sphere", segments=16, rings=8):
    """Unit-radius UV sphere, shared by every body part (an ellipsoid by object scale)."""
    return _mesh_from_bmesh(
        name,
        lambda bm: bmesh.ops.create_uvsphere(bm, u_segments=segments, v_segments=rings, radius=1.0),
    )


def box_mesh(name, size):
    sx, sy, sz = size

    def build(bm):
        bmesh.ops.create_cube(bm, size=1.0)
        bmesh.ops.scale(bm, vec=(sx, sy, sz), verts=bm.verts)

    me = _mesh_from_bmesh(name, build)
    for poly in me.polygons:
        poly.use_smooth = False
    return me


def cylinder_mesh(name, radius, depth, segments=16):
    def build(bm):
        bmesh.ops.create_cone(
            bm,
            cap_ends=True,
            segments=segments,
            radius1=radius,
            radius2=radius,
            depth=depth,
        )

    return _mesh_from_bmesh(name, build)


def mesh_object(name, mesh, collection, location=(0, 0, 0), mat=None):
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    if mat is not None:
        if not mesh.materials:
            mesh.materials.append(mat)
        obj.active_material = mat
    return link(obj, collection)


# --------------------------------------------------------------------------- rig


def bone_tail_matrix(arm_obj, bone_name):
    """The rest-pose frame a BONE-parented child is relative to: the bone's tail."""
    bone = arm_obj.data.bones[bone_name]
    return arm_obj.matrix_world @ bone.matrix_local @ Matrix.Translation((0, bone.length, 0))


def parent_to_bone(obj, arm_obj, bone_name, world_matrix=None):
    """Parents ``obj`` to a bone (parent type BONE) keeping ``world_matrix`` at rest pose.

    The parent inverse stays identity and the object's own transform is expressed in the
    bone-tail frame, so the file holds readable numbers and no hidden inverse.
    """
    world_matrix = world_matrix if world_matrix is not None else obj.matrix_world.copy()
    obj.parent = arm_obj
    obj.parent_type = "BONE"
    obj.parent_bone = bone_name
    obj.matrix_parent_inverse = Matrix.Identity(4)
    obj.matrix_basis = bone_tail_matrix(arm_obj, bone_name).inverted() @ world_matrix


class RigBuilder:
    """Collects bones, then creates the armature in one edit-mode pass."""

    def __init__(self, name):
        self.name = name
        self.bones = []  # (name, parent, head, tail, x_dir, connect)

    def bone(self, name, parent, head, tail, x_dir=(1, 0, 0), connect=False):
        self.bones.append((name, parent, Vector(head), Vector(tail), Vector(x_dir), connect))
        return name

    def build(self, scene, collection):
        arm = bpy.data.armatures.new(self.name)
        obj = bpy.data.objects.new(self.name, arm)
        collection.objects.link(obj)
        view_layer = scene.view_layers[0]
        view_layer.objects.active = obj
        obj.select_set(True)
        bpy.ops.object.mode_set(mode="EDIT")
        ebones = arm.edit_bones
        for name, parent, head, tail, x_dir, connect in self.bones:
            eb = ebones.new(name)
            eb.head, eb.tail = head, tail
            y = (tail - head).normalized()
            x = (x_dir - x_dir.dot(y) * y).normalized()
            eb.align_roll(x.cross(y))  # align_roll sets local Z; Z = X x Y
            if parent:
                eb.parent = ebones[parent]
                eb.use_connect = connect
        bpy.ops.object.mode_set(mode="OBJECT")
        arm.display_type = "OCTAHEDRAL"
        obj.show_in_front = False
        for pb in obj.pose.bones:
            pb.rotation_mode = "XYZ"
        return obj


def set_dofs(pbone, free="XYZ", limits=None):
    """Unlocks the axes in ``free`` (others locked for FK and IK); IK limits in degrees."""
    limits = limits or {}
    for i, axis in enumerate("XYZ"):
        locked = axis not in free
        pbone.lock_rotation[i] = locked
        setattr(pbone, f"lock_ik_{axis.lower()}", locked)
        if axis in limits and not locked:
            lo, hi = limits[axis]
            setattr(pbone, f"use_ik_limit_{axis.lower()}", True)
            setattr(pbone, f"ik_min_{axis.lower()}", math.radians(lo))
            setattr(pbone, f"ik_max_{axis.lower()}", math.radians(hi))
    pbone.lock_location = (True, True, True)
    pbone.lock_scale = (True, True, True)


def ik(pbone, target, chain_count, name="IK"):
    con = pbone.constraints.new("IK")
    con.name = name
    con.target = target
    con.chain_count = chain_count
    con.use_tail = True
    con.use_stretch = False
    return con


def body_shapes(arm_obj, collection, radii, mat, sphere=None):
    """An ellipsoid per listed bone, parented to it (parent type BONE): a cheap body.

    ``radii``: bone name -> (radius across, radius depth) in metres; the long axis follows
    the bone. Returns the created objects.
    """
    sphere = sphere or sphere_mesh()
    out = []
    for bname, (rx, rz) in radii.items():
        bone = arm_obj.data.bones[bname]
        half = bone.length / 2.0
        # Bone frame at the bone's middle; scale along local Y covers the bone plus overlap.
        world = (
            arm_obj.matrix_world
            @ bone.matrix_local
            @ Matrix.Translation((0, half, 0))
            @ Matrix.Diagonal((rx, half * 1.08 + 0.01, rz, 1.0))
        )
        obj = mesh_object(f"Body.{bname}", sphere, collection, mat=mat)
        parent_to_bone(obj, arm_obj, bname, world)
        out.append(obj)
    return out


def empty(name, collection, location, display="SPHERE", size=0.05):
    obj = bpy.data.objects.new(name, None)
    obj.empty_display_type = display
    obj.empty_display_size = size
    obj.location = location
    return link(obj, collection)


def key_locations(obj, keys, interpolation="BEZIER"):
    """keys: [(frame, (x, y, z))]; holds are exact because adjacent keys repeat values."""
    for frame, loc in keys:
        obj.location = loc
        obj.keyframe_insert("location", frame=frame)
    ad = obj.animation_data
    if ad and ad.action:
        for fc in _fcurves(ad.action):
            for kp in fc.keyframe_points:
                kp.interpolation = interpolation


def key_property(obj, prop, keys, interpolation="CONSTANT"):
    """keys: [(frame, value)] of a custom property (e.g. a load picked up at a frame)."""
    for frame, value in keys:
        obj[prop] = value
        obj.keyframe_insert(f'["{prop}"]', frame=frame)
    for fc in _fcurves(obj.animation_data.action):
        if fc.data_path == f'["{prop}"]':
            for kp in fc.keyframe_points:
                kp.interpolation = interpolation


def key_rotations(pbone, keys, interpolation="BEZIER"):
    """keys: [(frame, (x, y, z) degrees)] on a pose bone's Euler rotation (FK animation)."""
    for frame, deg in keys:
        pbone.rotation_euler = tuple(math.radians(a) for a in deg)
        pbone.keyframe_insert("rotation_euler", frame=frame)
    obj = pbone.id_data
    path = f'pose.bones["{pbone.name}"].rotation_euler'
    for fc in _fcurves(obj.animation_data.action):
        if fc.data_path == path:
            for kp in fc.keyframe_points:
                kp.interpolation = interpolation


def _fcurves(action):
    # Blender < 4.4 keeps fcurves on the action; 4.4+ in a layer/strip channelbag.
    if hasattr(action, "fcurves"):
        return list(action.fcurves)
    out = []
    for layer in action.layers:
        for strip in layer.strips:
            for bag in strip.channelbags:
                out.extend(bag.fcurves)
    return out


def camera_and_light(scene, collection, cam_loc, focus, lens=40.0, sun_rot=(50, 0, 30)):
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.lens = lens
    cam_data.clip_end = 100.0
    cam = bpy.data.objects.new("Camera", cam_data)
    cam.location = cam_loc
    # Point the camera at the focus without a constraint, so it can be re-parented (the
    # turntable parents it to a rotating pivot) and still look inwards.
    direction = Vector(focus) - Vector(cam_loc)
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    link(cam, collection)
    scene.camera = cam
    sun_data = bpy.data.lights.new("Sun", "SUN")
    sun_data.energy = 3.0
    sun = bpy.data.objects.new("Sun", sun_data)
    sun.rotation_euler = tuple(math.radians(a) for a in sun_rot)
    sun.location = (2.0, -2.0, 4.0)
    link(sun, collection)
    focus_empty = empty("CameraFocus", collection, focus, display="PLAIN_AXES", size=0.1)
    focus_empty.hide_render = True
    return cam, sun


def render_defaults(scene, frame_end, fps=24, resolution=(640, 360)):
    scene.frame_start = 1
    scene.frame_end = frame_end
    scene.frame_current = 1
    scene.render.fps = fps
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "MATERIAL"  # the arcs' keyed material colour shows in Workbench
    shading.show_object_outline = False
    scene.display.render_aa = "8"
    world = bpy.data.worlds.new("World")
    world.color = (0.05, 0.05, 0.06)
    scene.world = world
    scene.render.film_transparent = False


VIEW_MARGIN = 1.3  # the character's height times this fills the view's height
VIEW_ASPECT = 0.58  # height / width of the 3D view of Blender's default layout


def _character_bounds(scene):
    """(centre, height) of the scene's armature(s) at the current pose, world space."""
    pts = []
    for obj in scene.objects:
        if obj.type == "ARMATURE":
            mw = obj.matrix_world
            pts += [mw @ pb.head for pb in obj.pose.bones] + [mw @ pb.tail for pb in obj.pose.bones]
    if not pts:
        return Vector((0, 0, 1)), 2.0
    lo = Vector([min(p[i] for p in pts) for i in range(3)])
    hi = Vector([max(p[i] for p in pts) for i in range(3)])
    return (lo + hi) / 2.0, max(max(hi - lo), 0.5)


def frame_views(scene):
    """Every 3D view of the file looks at the character the way the scene camera does
    (same direction), close enough that the body fills the view, in solid shading with
    the overlays on: the fatigue arcs are the first thing one sees when the file opens."""
    scene.view_layers[0].update()  # matrix_world of objects made since the last update
    centre, size = _character_bounds(scene)
    cam = scene.camera
    rotation = cam.matrix_world.to_quaternion() if cam is not None else None
    for screen in bpy.data.screens:
        for area in screen.areas:
            if area.type != "VIEW_3D":
                continue
            space = area.spaces.active
            r3d = space.region_3d
            r3d.view_perspective = "PERSP"
            r3d.view_location = centre
            if rotation is not None:
                r3d.view_rotation = rotation
            # Viewport lens (mm) on the viewport's 72 mm sensor across the view's width; a
            # view VIEW_ASPECT as high as wide shows size x VIEW_MARGIN from this distance.
            tan_half = 36.0 / max(space.lens, 1.0)
            r3d.view_distance = VIEW_MARGIN * size / (2.0 * tan_half * VIEW_ASPECT)
            space.shading.type = "SOLID"
            space.overlay.show_overlays = True
            space.clip_end = max(space.clip_end, 100.0)


def save(path):
    frame_views(bpy.context.scene)
    bpy.ops.wm.save_as_mainfile(filepath=path, compress=True, check_existing=False)
