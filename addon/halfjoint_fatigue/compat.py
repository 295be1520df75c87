"""Every Blender-version difference the add-on meets, in one place.

- Actions: Blender < 4.4 keeps F-curves on ``action.fcurves``; 4.4+ has slotted actions
  (``action.slots`` and ``layers[0].strips[0].channelbag(slot)``); 5.0 removed
  ``action.fcurves`` (and ``action.groups``): a slotted action's curves are only reachable
  through its channelbags.
- Add-on settings (``bpy.props`` on a PoseBone/Object, e.g. ``pose_bone.halfjoint``):
  before 5.0 they are stored as a custom property, so ``"halfjoint" in pbone.keys()`` says
  whether they were ever set; 5.0 stores them apart from the custom properties (``keys()``
  never lists them): ``is_property_set`` answers in every version (``addon_props``).
- Bone selection: ``Bone.select`` before 5.0, ``PoseBone.select`` since (``bones_selected``,
  ``set_bone_selected``).
- ``Matrix.to_quaternion()`` is not unit length in 4.x+: ``world_to_object`` rotates
  world directions into an object's frame without it.
- Builtin shader names: 3.x accepts "3D_UNIFORM_COLOR"; 4.x only "UNIFORM_COLOR".
- Render engine ids: 4.2-4.x call Eevee "BLENDER_EEVEE_NEXT", before and since 5.0 it is
  "BLENDER_EEVEE" (``eevee_engine_id``).
- Sequencer: 4.4+ calls ``sequence_editor.sequences`` ``strips`` (5.0 removed the old name).
- Output formats: 5.0 splits ``image_settings`` into ``media_type`` (IMAGE, VIDEO, ...) and
  ``file_format``; "FFMPEG" exists only with media type VIDEO (``set_file_format``).
- Materials: 5.0 deprecates ``Material.use_nodes`` (every material has a node tree; the
  setter warns and goes in 6.0): ``ensure_node_tree``.
"""

import bpy

SLOTTED_ACTIONS = bpy.app.version >= (4, 4, 0)
# bpy.props values no longer live among the custom properties (ID/PoseBone.keys()).
SYSTEM_PROPERTIES = bpy.app.version >= (5, 0, 0)


# --------------------------------------------------------------------------- actions


def _id_type(owner) -> str:
    return getattr(owner, "id_type", "OBJECT") or "OBJECT"


def new_action(name: str, owner) -> "bpy.types.Action":
    """A new empty action ready to hold F-curves for ``owner`` (an ID: object, material...)."""
    action = bpy.data.actions.new(name)
    if SLOTTED_ACTIONS:
        slot = action.slots.new(id_type=_id_type(owner), name=owner.name)
        layer = action.layers.new("Layer")
        layer.strips.new(type="KEYFRAME").channelbag(slot, ensure=True)
    return action


def assign_action(owner, action) -> None:
    """``owner``'s action (None: none); on 4.4+ also a slot when Blender did not pick one."""
    adt = owner.animation_data or owner.animation_data_create()
    adt.action = action
    if SLOTTED_ACTIONS and action is not None and adt.action_slot is None and action.slots:
        want = _id_type(owner)
        slots = [
            s for s in action.slots if getattr(s, "target_id_type", want) in (want, "UNSPECIFIED")
        ]
        adt.action_slot = (slots or list(action.slots))[0]


def _channelbag(action, ensure: bool):
    if not action.slots:
        if not ensure:
            return None
        action.slots.new(id_type="OBJECT", name="Object")
    slot = action.slots[0]
    if not action.layers:
        if not ensure:
            return None
        action.layers.new("Layer")
    layer = action.layers[0]
    if not layer.strips:
        if not ensure:
            return None
        layer.strips.new(type="KEYFRAME")
    return layer.strips[0].channelbag(slot, ensure=ensure)


def fcurves(action):
    """The action's F-curve collection (read and ``new``/``remove``), first slot on 4.4+."""
    if not SLOTTED_ACTIONS:
        return action.fcurves
    bag = _channelbag(action, ensure=True)
    return bag.fcurves


def fcurves_read(action) -> list:
    """F-curves of an action (first slot on 4.4+) without creating anything in it."""
    if action is None:
        return []
    if not SLOTTED_ACTIONS:
        return list(action.fcurves)
    bag = _channelbag(action, ensure=False)
    return list(bag.fcurves) if bag is not None else []


def all_fcurves(action) -> list:
    """Every F-curve of an action, whatever slot, layer or strip holds it; never creates."""
    if action is None:
        return []
    if not SLOTTED_ACTIONS:
        return list(action.fcurves)
    out = []
    for layer in action.layers:
        for strip in layer.strips:
            for bag in getattr(strip, "channelbags", ()):
                out.extend(bag.fcurves)
    return out


def new_fcurve(action, data_path: str, index: int = 0, group: str = ""):
    fcs = fcurves(action)
    if SLOTTED_ACTIONS:
        fc = fcs.new(data_path, index=index)
        if group:
            bag = _channelbag(action, ensure=True)
            grp = bag.groups.get(group) or bag.groups.new(group)
            fc.group = grp
        return fc
    return fcs.new(data_path, index=index, action_group=group)


def fcurve_ensure(id_data, data_path: str, index: int = 0, new_action_name: str = ""):
    """The F-curve of ``id_data``'s own action for ``data_path[index]``, created if needed.

    Without an action, one named ``new_action_name`` (default ``<id name>.Action``) is
    created and assigned; the caller can tag it. Returns (fcurve, action).
    """
    adt = id_data.animation_data or id_data.animation_data_create()
    if adt.action is None:
        assign_action(id_data, new_action(new_action_name or f"{id_data.name}.Action", id_data))
    act = adt.action
    if SLOTTED_ACTIONS:  # slot, layer, strip and channelbag as needed, for this ID
        return act.fcurve_ensure_for_datablock(id_data, data_path, index=index), act
    fc = act.fcurves.find(data_path, index=index)
    return (fc or act.fcurves.new(data_path, index=index)), act


# --------------------------------------------------------------------------- properties


def addon_props(owner, attr: str = "halfjoint"):
    """``owner.<attr>`` (a registered PointerProperty group) if it was ever set, else None.

    Reading through None lets the caller use the defaults without creating the group (which
    a draw or depsgraph callback may not do).
    """
    if SYSTEM_PROPERTIES:
        return getattr(owner, attr) if owner.is_property_set(attr) else None
    return getattr(owner, attr) if attr in owner.keys() else None


# --------------------------------------------------------------------------- selection

# Bone selection flags: on Bone before 5.0, on PoseBone (and EditBone) since.
BONE_SELECT_ON_BONE = "select" in bpy.types.Bone.bl_rna.properties


def bones_selected(obj):
    """A bool numpy array: is each bone of ``obj.data.bones`` (in that order) selected."""
    import numpy as np

    bones = obj.data.bones
    sel = np.zeros(len(bones), dtype=bool)
    if BONE_SELECT_ON_BONE:
        bones.foreach_get("select", sel)
        return sel
    pbs = obj.pose.bones
    psel = np.zeros(len(pbs), dtype=bool)
    pbs.foreach_get("select", psel)
    at = {pb.name: i for i, pb in enumerate(pbs)}
    for i, b in enumerate(bones):
        j = at.get(b.name)
        sel[i] = bool(psel[j]) if j is not None else False
    return sel


def set_bone_selected(obj, name: str, state: bool) -> None:
    """Selects (or deselects) the bone ``name`` of armature object ``obj``."""
    if BONE_SELECT_ON_BONE:
        obj.data.bones[name].select = state
    else:
        obj.pose.bones[name].select = state


# --------------------------------------------------------------------------- geometry


def world_to_object(obj, vector) -> tuple:
    """A world-space direction (force, gravity) in ``obj``'s frame: rotation only, float64.

    Not through ``matrix_world.to_quaternion().inverted()``: since Blender 4.x that
    quaternion is off unit length by an ulp (3.4: within rounding), and inverting it scales
    the vector by 1/|q|^2 (a 90 degree turn about Z made a 15 N pull 15.0000018 N). The
    float64 rotation keeps an axis the object turns about bit-identical.
    """
    m = [[float(v) for v in row] for row in obj.matrix_world.to_3x3()]
    cols = [sum(m[r][c] ** 2 for r in range(3)) ** 0.5 or 1.0 for c in range(3)]
    v = [float(x) for x in vector]
    # (R^T v)_c with R's columns made unit (the object's scale taken out).
    return tuple(sum(m[r][c] * v[r] for r in range(3)) / cols[c] for c in range(3))


# --------------------------------------------------------------------------- the rest


def eevee_engine_id(scene=None) -> str:
    """The render engine id of Eevee in this Blender."""
    render = (scene or bpy.context.scene).render
    items = render.bl_rna.properties["engine"].enum_items.keys()
    return "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in items else "BLENDER_EEVEE"


def sequencer_strips(sequence_editor):
    """The top-level strip collection of a sequence editor (``strips`` on 4.4+)."""
    strips = getattr(sequence_editor, "strips", None)
    return strips if strips is not None else sequence_editor.sequences


def set_file_format(image_settings, file_format: str) -> None:
    """``image_settings.file_format``; 5.0+ first picks the media type ("FFMPEG" is a
    VIDEO format there, and only offered once the media type is VIDEO)."""
    if hasattr(image_settings, "media_type"):
        image_settings.media_type = "VIDEO" if file_format == "FFMPEG" else "IMAGE"
    image_settings.file_format = file_format


def ensure_node_tree(material) -> "bpy.types.NodeTree":
    """The material's node tree, turning nodes on where that is still a setting (< 5.0)."""
    if bpy.app.version < (5, 0, 0) or material.node_tree is None:
        material.use_nodes = True
    return material.node_tree


def cast_no_shadow(material=None, obj=None) -> None:
    """No shadow from this material / object: Eevee Legacy (< 4.2) sets it per material
    (``shadow_method``), Cycles and Eevee Next per object (``visible_shadow``)."""
    if material is not None and hasattr(material, "shadow_method"):
        material.shadow_method = "NONE"
    if obj is not None and hasattr(obj, "visible_shadow"):
        obj.visible_shadow = False
