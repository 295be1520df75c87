"""Viewport overlay settings: ``scene.halfjoint_overlay`` (an ``OverlaySettings`` group).

Kept apart from ``scene.halfjoint`` because none of these change the model: editing them
only rebuilds the arc batch, never invalidates the fatigue cache. A change is announced on
the session; the overlay, which subscribes, rebuilds (this module does not import it).
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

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
        default=0.6,
        min=0.01,
        soft_max=1.5,
        update=_rebuild,
    )
    line_width: FloatProperty(
        name="Line Width",
        description="Screen pixels at UI scale 1 (multiplied by the interface's scale)",
        default=4.0,
        min=1.0,
        max=12.0,
        update=_rebuild,
    )
    show_everything: BoolProperty(
        name="Every Half-Joint",
        description="Every dof's arcs and guide ring, whatever its fatigue (the detailed "
        "view); off: rings only for the chosen bones, arcs only above the threshold",
        default=False,
        update=_rebuild,
    )
    rings: EnumProperty(
        name="Guide Rings",
        description="Which dofs get the faint full circle the arcs are read against",
        items=[
            ("SELECTED", "Selected", "Dofs of the selected bones"),
            ("TOP", "Most Fatigued", "Dofs of the most fatigued half-joints (Top)"),
            ("ALL", "All", "Every modelled dof"),
            ("NONE", "None", "No guide rings"),
        ],
        default="SELECTED",
        update=_rebuild,
    )
    arc_threshold: FloatProperty(
        name="Arc Threshold",
        description="Arcs of half-joints below this fatigue are not drawn (unless a bone is "
        "selected)",
        default=0.02,
        min=0.0,
        max=1.0,
        subtype="FACTOR",
        update=_rebuild,
    )
    top_count: IntProperty(
        name="Top",
        description="How many of the most fatigued half-joints get a label (and a ring with "
        "Guide Rings = Most Fatigued)",
        default=5,
        min=0,
        max=30,
        update=_rebuild,
    )
    min_radius_px: FloatProperty(
        name="Min Radius",
        description="Smallest arc radius on screen, pixels at UI scale 1 (zoomed out, arcs "
        "stay readable)",
        default=36.0,
        min=0.0,
        max=200.0,
        update=_rebuild,
    )
    show_labels: BoolProperty(
        name="Labels",
        description="Name in words and fatigue in % next to the most fatigued half-joints",
        default=True,
        update=_rebuild,
    )
    show_legend: BoolProperty(
        name="Legend",
        description="The fatigue colour ramp in the viewport's lower left corner",
        default=True,
        update=_rebuild,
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
        description="Guide rings at all (which ones: Guide Rings)",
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
