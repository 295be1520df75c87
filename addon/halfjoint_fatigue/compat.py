"""Every Blender-version difference the add-on meets, in one place.

- Actions: Blender < 4.4 keeps F-curves on ``action.fcurves``; 4.4+ has slotted actions
  (``action.slots`` and ``layers[0].strips[0].channelbag(slot)``); 5.0 removed
  ``action.fcurves``.
- Builtin shader names: 3.x accepts "3D_UNIFORM_COLOR"; 4.x only "UNIFORM_COLOR".
"""

import bpy

SLOTTED_ACTIONS = bpy.app.version >= (4, 4, 0)


def new_action(name: str, owner) -> "bpy.types.Action":
    """A new empty action ready to hold F-curves for ``owner`` (an object)."""
    action = bpy.data.actions.new(name)
    if SLOTTED_ACTIONS:
        slot = action.slots.new(id_type="OBJECT", name=owner.name)
        layer = action.layers.new("Layer")
        layer.strips.new(type="KEYFRAME").channelbag(slot, ensure=True)
    return action


def assign_action(owner, action) -> None:
    adt = owner.animation_data or owner.animation_data_create()
    adt.action = action
    if SLOTTED_ACTIONS and action is not None and adt.action_slot is None and action.slots:
        adt.action_slot = action.slots[0]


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
    """The action's F-curve collection (read and ``new``/``remove``)."""
    if not SLOTTED_ACTIONS:
        return action.fcurves
    bag = _channelbag(action, ensure=True)
    return bag.fcurves


def fcurves_read(action) -> list:
    """F-curves of an action without creating anything in it."""
    if action is None:
        return []
    if not SLOTTED_ACTIONS:
        return list(action.fcurves)
    bag = _channelbag(action, ensure=False)
    return list(bag.fcurves) if bag is not None else []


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


def uniform_color_shader_name() -> str:
    return "UNIFORM_COLOR" if bpy.app.version >= (4, 0, 0) else "3D_UNIFORM_COLOR"
