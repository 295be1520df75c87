"""A minimal status panel until issue 5's sidebar panel (panel.py) replaces it."""

import bpy

from . import evaluation, native


class HALFJOINT_PT_status(bpy.types.Panel):
    bl_label = "Halfjoint"
    bl_idname = "HALFJOINT_PT_status"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Halfjoint"

    def draw(self, context):
        layout = self.layout
        s = context.scene.halfjoint
        if native.load() is None:
            col = layout.column()
            col.alert = True
            col.label(text="Compiled module missing:", icon="ERROR")
            col.label(text=native.BUILD_COMMAND)
        layout.prop(s, "armature")
        layout.prop(s, "live")
        row = layout.row(align=True)
        row.prop(s, "body_mass")
        row.prop(s, "sex", text="")
        layout.prop(s, "time_scale")
        layout.operator("halfjoint.evaluate")
        layout.operator("halfjoint.bake")
        layout.operator("halfjoint.use_original_action")
        if evaluation.status["error"]:
            layout.label(text=evaluation.status["error"], icon="ERROR")
        elif evaluation.status["message"]:
            layout.label(text=evaluation.status["message"])


CLASSES = (HALFJOINT_PT_status,)
