"""The one validating reader of the add-on's scene inputs.

Every custom property (``halfjoint_load_kg``, ``halfjoint_force_n``,
``halfjoint_force_direction``, ``halfjoint_support``, ``halfjoint_goal_bone``,
``halfjoint_priority``, ``halfjoint_goal_weight``, ``halfjoint_chain_count``), every add-on
property (``object.halfjoint.*``, ``pose_bone.halfjoint.*``, ``scene.halfjoint.*``) and the
bones and objects they name are read here. A bad value is a ``ValueError`` naming the
object, the property and the value, raised when the rig is read, before any frame is
computed (``rig_mapping.read_rig`` calls these readers); nothing is ever dropped or
coerced in silence.

Why strict: a custom property is free text in Blender's UI. ``"False"`` (a string) is
truthy in Python, a ``nan`` mass propagates into every torque, a goal naming a renamed bone
used to vanish. Each of these changed the numbers without a word.

Accepted types (what Blender's custom-property UI and ``ob["name"] = value`` store):

- numbers: ``int`` or ``float`` (not ``bool``, not a string), finite, within the range
  stated by each reader;
- booleans: ``True``/``False`` or the numbers 0 and 1 (Blender 3.x stores ``True`` as the
  int 1; the UI's default new property is the float 1.0);
- integers: ``int`` or an integral ``float`` (``2.0``), within range;
- strings: ``str``;
- 3-vectors: a sequence of 3 numbers (``IDPropertyArray``, list, tuple).

Ranges are sanity bounds, not physiology: they exist so that a typo (an extra 0, a unit
mix-up) is refused instead of turned into a number no human produces.
"""

import math

from mathutils import Vector

from . import compat
from .core import euler

LOAD_PROP = "halfjoint_load_kg"  # custom property: mass held, kg (keyable)
FORCE_PROP = "halfjoint_force_n"  # custom property: external force magnitude, N (keyable)
FORCE_DIRECTION_PROP = "halfjoint_force_direction"  # world direction, default straight down
SUPPORT_PROP = "halfjoint_support"  # pose bone custom property: rests on the ground
GOAL_BONE_PROP = "halfjoint_goal_bone"  # object custom property: bone whose tail reaches it
PRIORITY_PROP = "halfjoint_priority"  # object custom property: the goal's priority level
GOAL_WEIGHT_PROP = "halfjoint_goal_weight"  # object custom property: the goal's weight
CHAIN_COUNT_PROP = "halfjoint_chain_count"  # object custom property: bones the goal moves

CUSTOM_OBJECT_PROPS = (
    LOAD_PROP,
    FORCE_PROP,
    FORCE_DIRECTION_PROP,
    GOAL_BONE_PROP,
    PRIORITY_PROP,
    GOAL_WEIGHT_PROP,
    CHAIN_COUNT_PROP,
)
CUSTOM_BONE_PROPS = (SUPPORT_PROP,)

MAX_LOAD_KG = 1.0e4  # ten tonnes: far beyond any held mass, far below float trouble
MAX_FORCE_N = 1.0e6
MAX_BONE_MASS_KG = 1.0e3
MAX_PRIORITY = 1000  # priority levels are sorted distinct values; any small int will do
MAX_CHAIN_COUNT = 255  # Blender's IK constraint chain_count limit
MAX_GOAL_WEIGHT = 1.0e6
MAX_TIME_SCALE = 1.0e6  # one frame = 11.6 simulated hours at 24 fps
# Floating-average windows (MODEL.md: 120 s at rest, 10 s under load): the core keeps a
# history of window / 0.05 s bins per half-joint, so 2**31 s asked for ~10**11 bins and the
# kernel killed Blender (found by test_property_fuzz.py). One hour is 30x the paper's.
MAX_WINDOW_S = 3600.0
FLT_MAX = 3.4028234663852886e38  # Blender clamps inf to this in a FloatProperty


def where(owner) -> str:
    """'object "Box"' or 'bone "hand.R" of "Armature"': the thing a property sits on."""
    arm = getattr(owner, "id_data", None)
    if arm is not None and arm is not owner and hasattr(owner, "bone"):
        return f"bone {owner.name!r} of {arm.name!r}"
    if hasattr(owner, "bl_rna") and owner.bl_rna.identifier == "Scene":
        return f"scene {owner.name!r}"
    return f"object {getattr(owner, 'name', owner)!r}"


def _bad(owner, prop, what, value):
    return ValueError(f"{where(owner)}: {prop} must be {what}, got {_show(value)}")


def _show(value) -> str:
    if hasattr(value, "to_list"):
        value = value.to_list()
    elif hasattr(value, "to_dict"):
        value = value.to_dict()
    elif hasattr(value, "bl_rna") and hasattr(value, "name"):
        return f"{type(value).__name__} {value.name!r}"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


# -- typed readers (owner, property name, value) -> checked value ---------------------------


def number(owner, prop, value, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """A finite int/float in [lo, hi]; ``lo_open``/``hi_open`` leave an end out."""
    if not _is_number(value):
        raise _bad(owner, prop, "a number", value)
    v = float(value)
    if not math.isfinite(v) or abs(v) == FLT_MAX:  # FLT_MAX: an inf clamped by Blender
        raise _bad(owner, prop, "finite", value)
    if v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi):
        if hi == math.inf:
            what = f"> {lo:g}" if lo_open else f">= {lo:g}"
        else:
            what = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise _bad(owner, prop, what, value)
    return v


def boolean(owner, prop, value) -> bool:
    """True/False or the numbers 0 and 1 only (a string "False" is an error, not a True)."""
    if isinstance(value, bool):
        return value
    if _is_number(value) and float(value) in (0.0, 1.0):
        return bool(value)
    raise _bad(owner, prop, "a boolean (True/False or 0/1)", value)


def integer(owner, prop, value, lo, hi) -> int:
    """An int (or an integral float, as Blender's UI may store it) in [lo, hi]."""
    if not _is_number(value) or not math.isfinite(float(value)) or float(value) != int(value):
        raise _bad(owner, prop, f"an integer in [{lo}, {hi}]", value)
    v = int(value)
    if not lo <= v <= hi:
        raise _bad(owner, prop, f"an integer in [{lo}, {hi}]", value)
    return v


def string(owner, prop, value) -> str:
    if not isinstance(value, str):
        raise _bad(owner, prop, "a string", value)
    return value


def vector3(owner, prop, value) -> Vector:
    """Three finite numbers, not all zero (a direction)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise _bad(owner, prop, "3 numbers", value)
    items = list(value)
    if len(items) != 3 or not all(_is_number(v) and math.isfinite(float(v)) for v in items):
        raise _bad(owner, prop, "3 finite numbers", value)
    d = Vector([float(v) for v in items])
    if d.length == 0.0 or not math.isfinite(d.length):
        raise _bad(owner, prop, "a non-zero 3-vector", value)
    return d


def _custom(owner, prop, default=None):
    return owner[prop] if prop in owner.keys() else default


# -- loads and forces (object) --------------------------------------------------------------


def load_mass(ob) -> float:
    """The mass an object holds now (kg): ``object.halfjoint.load_kg`` when > 0, else the
    custom property ``halfjoint_load_kg`` (0 when absent)."""
    props = compat.addon_props(ob)
    if props is not None:
        m = number(ob, "halfjoint.load_kg", props.load_kg, 0.0, MAX_LOAD_KG)
        if m > 0.0:
            return m
    return number(ob, LOAD_PROP, _custom(ob, LOAD_PROP, 0.0), 0.0, MAX_LOAD_KG)


def external_force(ob) -> Vector | None:
    """The external force on an object now (world frame, N), or None.

    ``object.halfjoint.force_n`` along ``force_direction`` (the add-on's settings, when the
    force is non-zero), else the custom properties ``halfjoint_force_n`` along
    ``halfjoint_force_direction`` (default (0, 0, -1)). The direction is a world-space
    vector, fixed in the world, not turned by the bone, so live evaluation, the IK and bakes
    agree.
    """
    props = compat.addon_props(ob)
    if props is not None:
        f = number(ob, "halfjoint.force_n", props.force_n, -MAX_FORCE_N, MAX_FORCE_N)
        if f != 0.0:
            d = vector3(ob, "halfjoint.force_direction", tuple(props.force_direction))
            return d.normalized() * f
    if FORCE_PROP not in ob.keys():
        if FORCE_DIRECTION_PROP in ob.keys():
            vector3(ob, FORCE_DIRECTION_PROP, ob[FORCE_DIRECTION_PROP])  # checked all the same
        return None
    f = number(ob, FORCE_PROP, ob[FORCE_PROP], -MAX_FORCE_N, MAX_FORCE_N)
    d = vector3(ob, FORCE_DIRECTION_PROP, _custom(ob, FORCE_DIRECTION_PROP, (0.0, 0.0, -1.0)))
    return d.normalized() * f


# Keyed load settings: (data path, property name in messages, lo, hi) of the scalar ones.
KEYED_LOAD_CHANNELS = (
    (f'["{LOAD_PROP}"]', LOAD_PROP, 0.0, MAX_LOAD_KG),
    (f'["{FORCE_PROP}"]', FORCE_PROP, -MAX_FORCE_N, MAX_FORCE_N),
    ("halfjoint.load_kg", "halfjoint.load_kg", 0.0, MAX_LOAD_KG),
    ("halfjoint.force_n", "halfjoint.force_n", -MAX_FORCE_N, MAX_FORCE_N),
)


def check_keyed_loads(objects, frame_start: int, frame_end: int) -> None:
    """Checks keyed masses and forces at every frame of a range before it is computed.

    A key that is fine where the rig is read can still interpolate out of range later (a
    mass keyed 2 -> -2 kg crosses zero): found here, before the first frame, and named with
    the frame. (The action's F-curves; NLA strips and drivers are still checked per frame.)
    """
    for ob in objects:
        adt = ob.animation_data
        curves = {fc.data_path: fc for fc in compat.fcurves_read(adt.action if adt else None)}
        for path, prop, lo, hi in KEYED_LOAD_CHANNELS:
            fc = curves.get(path)
            if fc is None or fc.mute:
                continue
            for f in range(int(frame_start), int(frame_end) + 1):
                try:
                    number(ob, prop, fc.evaluate(f), lo, hi)
                except ValueError as exc:
                    raise ValueError(f"{exc} (keyed, at frame {f})") from None


# -- supports (pose bone) -------------------------------------------------------------------


def is_support(pbone) -> bool:
    """``pose_bone.halfjoint.support`` or the custom property ``halfjoint_support``."""
    props = compat.addon_props(pbone)
    custom = SUPPORT_PROP in pbone.keys() and boolean(pbone, SUPPORT_PROP, pbone[SUPPORT_PROP])
    return bool(props is not None and props.support) or custom


# -- per-bone add-on settings ---------------------------------------------------------------


def bone_settings(pbone) -> None:
    """Checks ``pose_bone.halfjoint`` (mass, centre of mass, strength overrides)."""
    props = compat.addon_props(pbone)
    if props is None:
        return
    if props.mass_override:
        number(pbone, "halfjoint.mass", props.mass, 0.0, MAX_BONE_MASS_KG)
        number(pbone, "halfjoint.com", props.com, 0.0, 1.0)
    strength_overrides(pbone, props.strength_actions)


def strength_overrides(pbone, text) -> dict:
    """ "X+=elbow_flexion X-=elbow_extension" -> {("X", "+"): "elbow_flexion", ...}.

    An item that is not AXIS SIDE = ACTION is an error (it used to be skipped in silence).
    """
    out = {}
    for item in string(pbone, "halfjoint.strength_actions", text).replace(",", " ").split():
        k, eq, v = item.partition("=")
        if not (eq and len(k) == 2 and k[0].upper() in "XYZ" and k[1] in "+-" and v.strip()):
            raise _bad(pbone, "halfjoint.strength_actions", "items like 'X+=elbow_flexion'", item)
        out[(k[0].upper(), k[1])] = v.strip()
    return out


def rotational_dof_count(obj) -> int:
    """Rotation axes the model would get: unlocked axes of bones whose dofs are enabled."""
    n = 0
    for pb in obj.pose.bones:
        props = compat.addon_props(pb)
        if props is not None and not props.enabled:
            continue
        order = pb.rotation_mode
        if order in ("QUATERNION", "AXIS_ANGLE"):
            order = euler.QUATERNION_ORDER
        n += len(euler.unlocked_axes(order, tuple(pb.lock_rotation)))
    return n


def require_rotational_dofs(obj) -> None:
    """A rig with nothing to rotate has nothing to compute: say so, before the native core.

    (0 dofs: no bones, every rotation axis locked, or every bone's ``halfjoint.enabled``
    off.)
    """
    if rotational_dof_count(obj) > 0:
        return
    if not obj.pose.bones:
        why = "it has no bones"
    else:
        why = "every bone has its rotation locked or its Dofs (halfjoint.enabled) off"
    raise ValueError(
        f"armature {obj.name!r} has no rotational dofs: {why}; nothing to compute "
        "(unlock a rotation axis or turn a bone's Dofs on)"
    )


def check_armature(obj) -> None:
    """What ``read_rig`` checks first: the rig has dofs, its bones' settings are valid."""
    require_rotational_dofs(obj)
    for pb in obj.pose.bones:
        bone_settings(pb)


# -- goals (objects) ------------------------------------------------------------------------


def goal_bone(ob) -> tuple:
    """(bone, property) a goal object names (("", "") when the object is no goal)."""
    props = compat.addon_props(ob)
    if props is not None and props.goal_bone:
        return string(ob, "halfjoint.goal_bone", props.goal_bone), "halfjoint.goal_bone"
    if GOAL_BONE_PROP in ob.keys():
        return string(ob, GOAL_BONE_PROP, ob[GOAL_BONE_PROP]).strip(), GOAL_BONE_PROP
    return "", ""


def goal_settings(ob) -> tuple:
    """(priority, weight, chain count) of a goal object: the add-on's settings when the goal
    is set there, else the custom properties (priority 1, weight 1, chain 0 = to the root)."""
    props = compat.addon_props(ob)
    if props is not None and props.goal_bone:
        prio = integer(ob, "halfjoint.goal_priority", props.goal_priority, 0, MAX_PRIORITY)
        w = number(ob, "halfjoint.goal_weight", props.goal_weight, 0.0, MAX_GOAL_WEIGHT, True)
        chain = getattr(props, "goal_chain_count", 0)
        chain = integer(ob, "halfjoint.goal_chain_count", chain, 0, MAX_CHAIN_COUNT)
        return prio, w, chain
    prio = integer(ob, PRIORITY_PROP, _custom(ob, PRIORITY_PROP, 1), 0, MAX_PRIORITY)
    w = number(ob, GOAL_WEIGHT_PROP, _custom(ob, GOAL_WEIGHT_PROP, 1.0), 0.0, MAX_GOAL_WEIGHT, True)
    chain = integer(ob, CHAIN_COUNT_PROP, _custom(ob, CHAIN_COUNT_PROP, 0), 0, MAX_CHAIN_COUNT)
    return prio, w, chain


def goal_for(ob, obj, scene):
    """(bone, priority, weight, chain count) when ``ob`` is a goal of armature ``obj``.

    None when ``ob`` is no goal, or names a bone of another armature of the scene (it is
    that armature's goal). A bone that no armature of the scene has is an error.
    """
    if ob is obj:
        return None
    bone, prop = goal_bone(ob)
    if not bone:
        return None
    if bone not in obj.data.bones:
        others = [
            o.name
            for o in scene.objects
            if o.type == "ARMATURE" and o is not obj and bone in o.data.bones
        ]
        if others:
            return None
        raise ValueError(
            f"{where(ob)}: {prop} names bone {bone!r}, which armature {obj.name!r} does not "
            "have (nor any other armature of the scene)"
        )
    return (bone, *goal_settings(ob))


def ik_subtarget(pbone, con) -> str:
    """The subtarget bone of an IK constraint whose target is an armature ('' for none)."""
    target = con.target
    if target.type != "ARMATURE" or not con.subtarget:
        return ""
    if con.subtarget not in target.data.bones:
        raise ValueError(
            f"{where(pbone)}: IK constraint {con.name!r} targets bone {con.subtarget!r} "
            f"of {target.name!r}, which has no such bone"
        )
    return con.subtarget


# -- scene settings -------------------------------------------------------------------------

# name -> (lo, hi, lo_open, hi_open): checked on top of the property's own min/max, because Blender
# lets nan through a FloatProperty and turns inf into FLT_MAX.
SETTING_RANGES = {
    "time_scale": (0.0, MAX_TIME_SCALE, True, False),
    "body_mass": (1.0, 1000.0, False, False),
    "percentile": (1.0, 99.0, False, False),
    "strength_multiplier": (0.0, 100.0, True, False),
    "w_rest": (0.0, MAX_WINDOW_S, True, False),
    "w_load": (0.0, MAX_WINDOW_S, True, False),
    "f_guard": (0.0, 1.0, False, True),  # the core takes [0, 1)
    "beta": (0.0, math.inf, False, False),
    "comfort_k": (0.0, math.inf, False, False),
    "v_max": (0.0, math.inf, True, False),
}
BOOL_SETTINGS = ("guards", "comfort", "com_task")
INT_SETTINGS = {"com_priority": (0, MAX_PRIORITY)}


def check_settings(settings, scene=None) -> None:
    """Checks ``scene.halfjoint`` (or any object with its attributes: the CLI's, a test's
    namespace). Attributes a settings object lacks are skipped."""
    owner = scene if scene is not None else settings
    for name, (lo, hi, lo_open, hi_open) in SETTING_RANGES.items():
        if hasattr(settings, name):
            value = getattr(settings, name)
            number(owner, f"halfjoint.{name}", value, lo, hi, lo_open, hi_open)
    for name in BOOL_SETTINGS:
        if hasattr(settings, name):
            boolean(owner, f"halfjoint.{name}", getattr(settings, name))
    for name, (lo, hi) in INT_SETTINGS.items():
        if hasattr(settings, name):
            integer(owner, f"halfjoint.{name}", getattr(settings, name), lo, hi)
    if hasattr(settings, "sex") and settings.sex not in ("male", "female"):
        raise _bad(owner, "halfjoint.sex", "'male' or 'female'", settings.sex)
    arm = getattr(settings, "armature", None)
    if arm is not None and scene is not None and scene.objects.get(arm.name) is not arm:
        raise ValueError(
            f"{where(scene)}: halfjoint.armature is {arm.name!r}, which is not in the scene"
        )
