"""The body map stored on the armature: ``armature.halfjoint_body_map`` (Armature data).

One string field per segment (core/body_map_overrides.SLOTS) holding a bone name, and for
each a hidden copy of what the structure found when the map was stored (``auto_<key>``):
a field that differs from its copy was edited and wins over the structure
(``stored_edits``); the others follow the structure, read afresh at every evaluation.
"Re-detect" (body_map_panel) fills both from the structure again. The map lives on the
Armature data, so linked duplicates of a rig share it and it is saved in the .blend.
"""

import bpy
from bpy.props import BoolProperty, StringProperty

from . import compat, session
from .core import body_map_overrides

ATTR = "halfjoint_body_map"


def _edited(self, context):
    session.get().clear()  # another bone carries a segment: every result changes


def _annotations() -> dict:
    out = {
        "stored": BoolProperty(name="Stored", default=False),
        "humanoid": BoolProperty(name="Humanoid", default=False),
        "notes": StringProperty(name="Notes", description="What the detection was unsure of"),
        "missing": StringProperty(name="Missing", description="Segments no bone carries"),
    }
    for key in body_map_overrides.SLOT_KEYS:
        label = body_map_overrides.slot_label(key)
        out[key] = StringProperty(
            name=label,
            description=f"The bone that carries the {label} segment (empty: none)",
            update=_edited,
        )
        out[f"auto_{key}"] = StringProperty(name=f"{label} (detected)", options={"HIDDEN"})
    return out


HALFJOINT_PG_body_map = type(
    "HALFJOINT_PG_body_map",
    (bpy.types.PropertyGroup,),
    {"__annotations__": _annotations(), "__doc__": "The body map stored on an armature"},
)

CLASSES = (HALFJOINT_PG_body_map,)


def register_props():
    bpy.types.Armature.halfjoint_body_map = bpy.props.PointerProperty(type=HALFJOINT_PG_body_map)


def unregister_props():
    del bpy.types.Armature.halfjoint_body_map


def stored(arm):
    """The stored map of Armature data ``arm``, or None (never creates it: reading a rig
    leaves the file as it was)."""
    pg = compat.addon_props(arm, ATTR)
    return pg if pg is not None and pg.stored else None


def stored_edits(arm) -> dict:
    """{field key: bone name} of the fields the user edited (they differ from what the
    structure found when the map was stored); {} without a stored map."""
    pg = stored(arm)
    if pg is None:
        return {}
    return {
        k: getattr(pg, k)
        for k in body_map_overrides.SLOT_KEYS
        if getattr(pg, k) != getattr(pg, f"auto_{k}")
    }


def stale_fields(arm) -> list:
    """[(field key, bone name)] of stored fields naming a bone ``arm`` does not have."""
    pg = stored(arm)
    if pg is None:
        return []
    out = []
    for k in body_map_overrides.SLOT_KEYS:
        v = getattr(pg, k)
        if v and v not in arm.bones:
            out.append((k, v))
    return out


def store(arm, fields: dict, humanoid: bool, notes: list, missing: list) -> None:
    """Writes a detected map (``fields``: {key: bone name}) as both field and copy: no field
    is edited afterwards."""
    pg = getattr(arm, ATTR)
    for k in body_map_overrides.SLOT_KEYS:
        v = fields.get(k, "")
        setattr(pg, f"auto_{k}", v)
        setattr(pg, k, v)
    pg.humanoid = bool(humanoid)
    pg.notes = "\n".join(notes)
    pg.missing = ", ".join(missing)
    pg.stored = True
