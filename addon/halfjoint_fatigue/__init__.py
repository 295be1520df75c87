"""Halfjoint fatigue: joint-level muscle fatigue (Rodriguez, Boulic & Meziat) on armatures.

Registration only: one tuple of classes, symmetric register/unregister. The compiled
``halfjoint`` module is optional at registration: without it the add-on says why.
"""

bl_info = {
    "name": "Halfjoint Fatigue",
    "author": "halfjoint developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Halfjoint",
    "description": "Joint-level muscle fatigue and fatigue-aware IK, baked to keyframes",
    "category": "Animation",
}

try:
    import bpy
except ImportError:  # core/ used without Blender (host-side tests, reports)
    bpy = None

if bpy is not None:
    from . import evaluation, native, operators, properties

    try:  # issue 5's sidebar panel, when it exists; else the minimal status panel
        from . import panel as _panel
    except ImportError:
        from . import status_panel as _panel

_overlay = None


def _classes():
    return (*properties.CLASSES, *operators.CLASSES, *getattr(_panel, "CLASSES", ()))


def register():
    global _overlay
    for cls in _classes():
        bpy.utils.register_class(cls)
    properties.register_props()
    evaluation.register_handlers()
    try:
        from . import overlay as _overlay_mod

        _overlay = _overlay_mod
        if hasattr(_overlay, "register"):
            _overlay.register()
    except ImportError:
        _overlay = None
    if native.load() is None:
        print(f"halfjoint_fatigue: {native.error}")


def unregister():
    if _overlay is not None and hasattr(_overlay, "unregister"):
        _overlay.unregister()
    evaluation.unregister_handlers()
    properties.unregister_props()
    for cls in reversed(_classes()):
        bpy.utils.unregister_class(cls)
