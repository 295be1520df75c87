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
        analysis_operator,  # motion analysis (issue 12)
        contacts_overlay,
        evaluation,
        native,
        operators,
        overlay,
        panel,
        properties,
        render_arcs,
    )


def _classes():
    return (
        *properties.CLASSES,
        *operators.CLASSES,
        *render_arcs.classes,
        *panel.CLASSES,
        *analysis_operator.CLASSES,
    )


def register():
    for cls in _classes():
        bpy.utils.register_class(cls)
    properties.register_props()
    evaluation.register_handlers()
    overlay.register()  # its settings (overlay_props), draw handler and handlers
    contacts_overlay.register()
    if native.load() is None:
        print(f"halfjoint_fatigue: {native.error}")


def unregister():
    contacts_overlay.unregister()
    overlay.unregister()
    evaluation.unregister_handlers()
    properties.unregister_props()
    for cls in reversed(_classes()):
        bpy.utils.unregister_class(cls)
