"""Sidebar "Body Map": segment -> bone, one editable field per segment, and Re-detect.

Before a map is stored the structure decides at every evaluation and the panel offers to
store it; once stored, each field is a search over the armature's bones. An edited field
(it differs from what the structure found) wins over the structure; a field naming a bone
the armature no longer has is shown in red (the evaluation stops with the same message).
The notes say what the detection was unsure of, and why.
"""

import textwrap

import bpy

from . import body_map_props, panel, rig_mapping, session
from .core import body_map_messages, body_map_overrides

WRAP = 42  # characters per label line in the sidebar


def _armature(context):
    obj = panel.armature_of(context)
    return obj if obj is not None and obj.type == "ARMATURE" else None


def _lines(layout, text, icon="INFO", alert=False):
    col = layout.column(align=True)
    col.alert = alert
    for i, line in enumerate(textwrap.wrap(text, WRAP) or [""]):
        col.label(text=line, icon=icon if i == 0 else "BLANK1")


class HALFJOINT_OT_detect_body_map(bpy.types.Operator):
    """Find the body map from the armature's structure again and store it (edited fields
    are reset)"""

    bl_idname = "halfjoint.detect_body_map"
    bl_label = "Re-detect Body Map"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _armature(context) is not None

    def execute(self, context):
        obj = _armature(context)
        _bones, rest, body = rig_mapping.read_body_map(obj, context.scene, use_stored=False)
        fields = body_map_overrides.detected(body, rest)
        body_map_props.store(obj.data, fields, body.humanoid, body.notes, body.missing)
        session.get().clear()
        found = sum(1 for v in fields.values() if v)
        msg = f"Body map of {obj.name}: {found} of {len(fields)} segments found"
        if body.missing:
            msg += f"; missing: {', '.join(body.missing)}"
        if not body.humanoid:
            msg += " (not a whole humanoid: parts from the bone names)"
        self.report({"INFO"}, msg)
        return {"FINISHED"}


class HALFJOINT_PT_fatigue_body_map(panel._FatigueTab, bpy.types.Panel):
    bl_label = "Body Map"
    bl_idname = "HALFJOINT_PT_fatigue_body_map"
    bl_parent_id = "HALFJOINT_PT_fatigue"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        obj = _armature(context)
        if obj is None:
            layout.label(text="No armature", icon="INFO")
            return
        rig = panel.rig_model_of(obj)
        for line in body_map_messages.lines(rig) if rig is not None else []:
            _lines(layout, line, icon="ERROR", alert=True)
        pg = body_map_props.stored(obj.data)
        if pg is None:
            _lines(layout, "Not stored: the structure decides at every evaluation.")
            for note in rig.body_notes if rig is not None else []:
                _lines(layout, note)
            layout.operator(HALFJOINT_OT_detect_body_map.bl_idname, text="Store Body Map")
            return
        if not pg.humanoid:
            _lines(layout, "Not a whole humanoid: parts read from the bone names.", "ERROR")
        stale = dict(body_map_props.stale_fields(obj.data))
        col = layout.column(align=True)
        for key in body_map_overrides.SLOT_KEYS:
            row = col.row(align=True)
            row.alert = key in stale
            edited = getattr(pg, key) != getattr(pg, f"auto_{key}")
            text = body_map_overrides.slot_label(key) + (" *" if edited else "")
            row.prop_search(pg, key, obj.data, "bones", text=text)
        for key, bone in stale.items():
            _lines(
                layout,
                f"{body_map_overrides.slot_label(key)}: no bone {bone!r} in the armature",
                "ERROR",
                alert=True,
            )
        if any(getattr(pg, k) != getattr(pg, f"auto_{k}") for k in body_map_overrides.SLOT_KEYS):
            layout.label(text="* edited: wins over the structure")
        if pg.missing:
            _lines(layout, f"Missing: {pg.missing}", "ERROR")
        for note in pg.notes.split("\n") if pg.notes else []:
            _lines(layout, note)
        layout.operator(HALFJOINT_OT_detect_body_map.bl_idname, icon="FILE_REFRESH")


CLASSES = (HALFJOINT_OT_detect_body_map, HALFJOINT_PT_fatigue_body_map)
