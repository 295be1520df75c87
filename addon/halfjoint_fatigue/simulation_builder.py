"""RigModel + settings -> native Skeleton, StrengthModel and Simulation (no bpy).

Settings is any object with the attributes of ``scene.halfjoint`` (properties.py); the CLI
and the tests pass a plain namespace.
"""

from . import native

OPTION_NAMES = (
    "factors",
    "integrator",
    "w_rest",
    "w_load",
    "f_guard",
    "beta",
    "comfort_k",
    "v_max",
    "guards",
    "comfort",
)


def sim_options(settings, has_tasks: bool) -> dict:
    opts = {}
    for name in OPTION_NAMES:
        if hasattr(settings, name):
            v = getattr(settings, name)
            opts[name] = v if isinstance(v, (bool, str)) else float(v)
    # Without goals the animation drives the pose: comfort would move it away from the keys.
    if not has_tasks:
        opts["comfort"] = False
    return opts


def build_skeleton(hj, rig):
    sk = hj.Skeleton()
    for b in rig.bones:
        sk.add_bone(
            b.name,
            b.parent,
            b.head,
            b.tail,
            b.axes,
            limits=b.limits if b.axes else None,
            mass=float(b.mass),
            com=float(b.com),
        )
    return sk


def build_strength(hj, sk, rig, settings):
    """StrengthModel with the population and one action per half-joint, or None."""
    cls = getattr(hj, "StrengthModel", None)
    if cls is None:
        return None
    strength = cls(sk)
    population = {
        "sex": getattr(settings, "sex", "male"),
        "percentile": float(getattr(settings, "percentile", 50.0)),
        "multiplier": float(getattr(settings, "strength_multiplier", 1.0)),
    }
    for name in ("set_population",):
        if hasattr(strength, name):
            getattr(strength, name)(**population)
    for k, v in population.items():
        if not hasattr(strength, "set_population") and hasattr(type(strength), k):
            try:
                setattr(strength, k, v)
            except AttributeError:
                pass
    actions = [a for b in rig.bones for pair in b.actions for a in pair]
    if hasattr(strength, "set_actions"):
        strength.set_actions(actions)
    elif hasattr(strength, "set_action"):
        for h, a in enumerate(actions):
            strength.set_action(h, a)
    return strength


def build(rig, settings):
    """(skeleton, simulation, task ids) for a rig."""
    hj = native.require()
    sk = build_skeleton(hj, rig)
    strength = build_strength(hj, sk, rig, settings)
    sim = hj.Simulation(sk, strength, **sim_options(settings, bool(rig.tasks)))
    task_ids = []
    for t in rig.tasks:
        task_ids.append(sim.add_position_task(t.bone, t.rest_point, t.priority, weight=t.weight))
    return sk, sim, task_ids
