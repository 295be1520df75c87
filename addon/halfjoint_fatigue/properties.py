"""Settings: ``scene.halfjoint``, ``pose_bone.halfjoint`` and ``object.halfjoint``.

Any change invalidates the evaluation cache (fatigue depends on the whole history).
The model's options take their choices, defaults and docs from the compiled module's own
listing, ``halfjoint.options()``: the names and defaults live in the C++ core alone.
"""

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from . import native, session


def _native_options() -> dict:
    hj = native.load()
    return hj.options() if hj is not None and hasattr(hj, "options") else {}


# name -> {kind, default, range, choices, doc}; empty without the compiled module (then
# nothing can be evaluated and the panel says how to build it).
NATIVE_OPTIONS = _native_options()
MISSING = ("native_missing", "Module not built", "The compiled module 'halfjoint' is missing")


def _default(name: str, fallback):
    spec = NATIVE_OPTIONS.get(name)
    return spec["default"] if spec is not None else fallback


def _doc(name: str) -> str:
    spec = NATIVE_OPTIONS.get(name)
    return spec["doc"] if spec is not None else ""


def _choice(name: str, label: str):
    """An EnumProperty of a native choice option: its names, docs and default."""
    spec = NATIVE_OPTIONS.get(name)
    if spec is None:
        return EnumProperty(name=label, items=[MISSING], default=MISSING[0], update=_invalidate)
    items = [(n, n.replace("_", " ").capitalize(), doc) for n, doc in spec["choices"]]
    return EnumProperty(
        name=label,
        description=spec["doc"],
        items=items,
        default=spec["default"],
        update=_invalidate,
    )


def _number(name: str, label: str, **limits):
    """A FloatProperty of a native number option; ``limits`` are the UI's (min, subtype...)."""
    return FloatProperty(
        name=label,
        description=limits.pop("description", _doc(name)),
        default=float(_default(name, 0.0)),
        update=_invalidate,
        **limits,
    )


def _flag(name: str, label: str):
    return BoolProperty(
        name=label, description=_doc(name), default=bool(_default(name, False)), update=_invalidate
    )


def _invalidate(self, context):
    session.get().clear()


def _live_changed(self, context):
    # Turning live evaluation on or off changes no input: the cache stays. Turned on, the
    # current frame is shown at once (not only on the next frame change).
    if not self.live:
        return
    from . import evaluation

    try:
        # Goals and loads are read from evaluated matrices: bring them up to date first
        # (a frame change or an operator call would have).
        context.view_layer.update()
        evaluation.evaluate_current(context.scene)
    except Exception as exc:  # an update callback must not raise; the panel shows it
        session.get().status.error = f"evaluation failed: {exc}"


def _is_armature(self, obj):
    return obj.type == "ARMATURE"


class HALFJOINT_PG_scene(bpy.types.PropertyGroup):
    armature: PointerProperty(
        name="Armature", type=bpy.types.Object, poll=_is_armature, update=_invalidate
    )
    live: BoolProperty(
        name="Live evaluation",
        description="Evaluate fatigue on every frame change",
        default=False,
        update=_live_changed,
    )
    body_mass: FloatProperty(
        name="Body mass", default=75.0, min=1.0, soft_max=200.0, unit="MASS", update=_invalidate
    )
    sex: EnumProperty(
        name="Sex",
        items=[("male", "Male", ""), ("female", "Female", "")],
        default="male",
        update=_invalidate,
    )
    percentile: FloatProperty(
        name="Strength percentile", default=50.0, min=1.0, max=99.0, update=_invalidate
    )
    strength_multiplier: FloatProperty(
        name="Strength multiplier", default=1.0, min=0.05, soft_max=3.0, update=_invalidate
    )
    time_scale: FloatProperty(
        name="Time scale",
        description="Simulated seconds per animation second (MODEL.md 4)",
        default=1.0,
        min=1e-3,
        soft_max=100.0,
        update=_invalidate,
    )
    factors: _choice("factors", "Factors")
    integrator: _choice("integrator", "Integrator")
    # The native table kSupportSplits (static_torques.hpp), through halfjoint.options().
    support_split: _choice("support_split", "Two-foot split")
    # docs/MODEL.md 1.1 (simulation_builder.SHOULDER_TORQUES).
    shoulder_torques: EnumProperty(
        name="Shoulder torques",
        description="How a shoulder's three torques are read from its joint moment",
        items=[
            (
                "swing",
                "Swing frame",
                "The moment's components on the anatomical axes carried with the arm from "
                "hanging (no gimbal lock short of the arm straight up)",
            ),
            (
                "dof_axes",
                "Dof axes",
                "The moment along each dof's own axis (loses part of the moment with the arm "
                "out to the side, where the joint coordinate system locks)",
            ),
        ],
        default="swing",
        update=_invalidate,
    )
    w_rest: _number("w_rest", "Window at rest (s)", min=0.1)
    w_load: _number("w_load", "Window under load (s)", min=0.1)
    guards: _flag("guards", "Fatigue guards")
    comfort: _flag("comfort", "Comfort")
    f_guard: _number("f_guard", "Guard threshold", min=0.0, max=1.0)
    beta: _number("beta", "Guard gain", min=0.0)
    comfort_k: _number("comfort_k", "Comfort fatigue weight", min=0.0)
    v_max: _number(
        "v_max",
        "Max joint speed",
        min=0.01,
        subtype="ANGLE",
        description="Per dof, per second of animation time",
    )
    com_task: BoolProperty(
        name="Balance (CoM task)",
        description="Keep the centre of mass over the support bones (standing rigs)",
        default=False,
        update=_invalidate,
    )
    com_priority: IntProperty(
        name="Balance priority",
        description="Priority level of the CoM task (0 is solved first)",
        default=0,
        min=0,
        update=_invalidate,
    )
    bake_torque: BoolProperty(name="Bake torque", default=False)
    bake_strength: BoolProperty(name="Bake strength", default=False)
    bake_normalized_torque: BoolProperty(name="Bake normalized torque", default=False)
    bake_pose: BoolProperty(
        name="Bake pose", description="Write solved rotations to a new action", default=True
    )


class HALFJOINT_PG_bone(bpy.types.PropertyGroup):
    enabled: BoolProperty(
        name="Dofs", description="Model this bone's rotation", default=True, update=_invalidate
    )
    mass_override: BoolProperty(name="Own mass", default=False, update=_invalidate)
    mass: FloatProperty(name="Mass", default=0.0, min=0.0, unit="MASS", update=_invalidate)
    com: FloatProperty(name="Centre of mass", default=0.5, min=0.0, max=1.0, update=_invalidate)
    support: BoolProperty(name="Support", description="Rests on the ground", update=_invalidate)
    strength_actions: StringProperty(
        name="Strength actions",
        description="Overrides, e.g. 'X+=elbow_flexion X-=elbow_extension'",
        update=_invalidate,
    )


class HALFJOINT_PG_object(bpy.types.PropertyGroup):
    load_kg: FloatProperty(
        name="Load mass",
        default=0.0,
        min=0.0,
        unit="MASS",
        update=_invalidate,
        description="Mass held by the bone this object is parented to",
    )
    force_n: FloatProperty(
        name="External force",
        default=0.0,
        unit="NONE",
        update=_invalidate,
        description="Newtons, at this object's origin, on the bone it is parented to "
        "(negative: the other way)",
    )
    force_direction: FloatVectorProperty(
        name="Force direction",
        default=(0.0, 0.0, -1.0),
        size=3,
        subtype="DIRECTION",
        update=_invalidate,
        description="World-space direction of the external force (turns with nothing)",
    )
    goal_bone: StringProperty(
        name="Goal bone", description="Bone whose tail reaches this object", update=_invalidate
    )
    goal_priority: IntProperty(name="Goal priority", default=1, min=0, update=_invalidate)
    goal_weight: FloatProperty(name="Goal weight", default=1.0, min=0.0, update=_invalidate)
    goal_chain_count: IntProperty(
        name="Goal chain",
        description="Bones the goal moves, the goal bone and its parents (0: up to the root), "
        "as an IK constraint's chain length",
        default=0,
        min=0,
        max=255,
        update=_invalidate,
    )


CLASSES = (HALFJOINT_PG_scene, HALFJOINT_PG_bone, HALFJOINT_PG_object)


def register_props():
    bpy.types.Scene.halfjoint = PointerProperty(type=HALFJOINT_PG_scene)
    bpy.types.PoseBone.halfjoint = PointerProperty(type=HALFJOINT_PG_bone)
    bpy.types.Object.halfjoint = PointerProperty(type=HALFJOINT_PG_object)


def unregister_props():
    del bpy.types.Object.halfjoint
    del bpy.types.PoseBone.halfjoint
    del bpy.types.Scene.halfjoint
