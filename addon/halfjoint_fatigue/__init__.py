"""Halfjoint fatigue: joint-level muscle fatigue (Rodriguez, Boulic & Meziat) on armatures.

Registration only: one tuple of classes, symmetric register/unregister. The compiled
``halfjoint`` module is optional at registration: without it the add-on says why.
"""

bl_info = {
    "name": "Halfjoint Fatigue",
    "author": "halfjoint developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Fatigue",
    "description": "Joint-level muscle fatigue and fatigue-aware IK, baked to keyframes",
    "category": "Animation",
}

try:
    import bpy
except ImportError:  # core/ used without Blender (host-side tests, reports)
    bpy = None

if bpy is not None:
    from . import (
        analysis_operator,  # motion analysis
        body_map_panel,
        body_map_props,
        contacts_overlay,
        evaluation,
        native,
        operators,
        overlay,
        overlay_props,
        panel,
        properties,
        render_arcs,
    )


def _classes():
    return (
        *properties.CLASSES,
        *body_map_props.CLASSES,
        *overlay_props.CLASSES,
        *operators.CLASSES,
        *render_arcs.CLASSES,
        *panel.CLASSES,
        *body_map_panel.CLASSES,
        *analysis_operator.CLASSES,
    )


def register():
    for cls in _classes():
        bpy.utils.register_class(cls)
    properties.register_props()
    body_map_props.register_props()
    overlay_props.register_props()
    evaluation.register_handlers()
    overlay.register()  # draw handler, handlers, session subscription
    contacts_overlay.register()
    panel.subscribe()
    if native.load() is None:
        print(f"halfjoint_fatigue: {native.error}")


def unregister():
    panel.unsubscribe()
    contacts_overlay.unregister()
    overlay.unregister()
    evaluation.unregister_handlers()
    overlay_props.unregister_props()
    body_map_props.unregister_props()
    properties.unregister_props()
    for cls in reversed(_classes()):
        bpy.utils.unregister_class(cls)
