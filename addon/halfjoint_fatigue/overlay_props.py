"""Viewport overlay settings: ``scene.halfjoint_overlay`` (an ``OverlaySettings`` group).

Kept apart from ``scene.halfjoint`` because none of these change the model: editing them
only rebuilds the arc batch, never invalidates the fatigue cache. A change is announced on
the session; the overlay, which subscribes, rebuilds (this module does not import it).
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, PointerProperty

from . import session


def _rebuild(self, context):
    session.get().announce(session.OVERLAY_SETTINGS)


class OverlaySettings(bpy.types.PropertyGroup):
    show_overlay: BoolProperty(
        name="Fatigue Arcs",
        description="Draw each half-joint's fatigue as an arc around its rotation axis "
        "(a half circle is exhaustion)",
        default=True,
        update=_rebuild,
    )
    radius_factor: FloatProperty(
        name="Radius",
        description="Arc radius as a fraction of the bone's length",
        default=0.35,
        min=0.01,
        soft_max=1.5,
        update=_rebuild,
    )
    line_width: FloatProperty(
        name="Line Width", description="Pixels", default=3.0, min=1.0, max=10.0, update=_rebuild
    )
    bones: EnumProperty(
        name="Bones",
        items=[
            ("ALL", "All", "Every modelled bone"),
            ("SELECTED", "Selected", "Selected bones only"),
            ("ABOVE", "Fatigued", "Bones with a half-joint at or above the fatigue level"),
        ],
        default="ALL",
        update=_rebuild,
    )
    fatigue_level: FloatProperty(
        name="Fatigue Level",
        description="With Bones = Fatigued: the smallest fatigue shown",
        default=0.3,
        min=0.0,
        max=1.0,
        update=_rebuild,
    )
    show_guide: BoolProperty(
        name="Guide Circles",
        description="A faint full circle per dof: the scale the arcs are read against",
        default=True,
        update=_rebuild,
    )
    show_solved_pose: BoolProperty(
        name="Solved Pose",
        description="With goals: draw the pose the IK solved (live evaluation writes it into "
        "no channel; the armature keeps your pose and keys)",
        default=True,
        update=_rebuild,
    )
    opacity: FloatProperty(
        name="Opacity", default=1.0, min=0.05, max=1.0, subtype="FACTOR", update=_rebuild
    )


CLASSES = (OverlaySettings,)  # the add-on's __init__ registers them with the others


def settings(scene):
    """The scene's overlay settings, or None before registration."""
    return getattr(scene, "halfjoint_overlay", None)


def register_props():
    bpy.types.Scene.halfjoint_overlay = PointerProperty(type=OverlaySettings)


def unregister_props():
    del bpy.types.Scene.halfjoint_overlay
