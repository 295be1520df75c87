"""Half-joints named in words for people: "L elbow flexors", "R knee extensors".

A half-joint is the muscle group that drives one dof one way (paper section 3). Its action
and side are the rig model's (``ModelBone.actions`` and ``ModelBone.side``, decided by
rig_mapping from the body map and joint_actions): this module only turns an action name
such as "elbow_flexion" into the muscle group's name, "elbow flexors". A dof without an
anatomical action (generic or passive) keeps the technical label "bone axis+".

bpy-free: the overlay, the render HUD and the contact sheet use it.
"""

# The action's last word -> the muscles that perform it (the longest suffix matches first).
_AGENT = (
    ("lateral_bending", "lateral benders"),
    ("internal_rotation", "internal rotators"),
    ("external_rotation", "external rotators"),
    ("radial_deviation", "radial deviators"),
    ("ulnar_deviation", "ulnar deviators"),
    ("dorsiflexion", "dorsiflexors"),
    ("plantarflexion", "plantarflexors"),
    ("flexion", "flexors"),
    ("extension", "extensors"),
    ("abduction", "abductors"),
    ("adduction", "adductors"),
    ("pronation", "pronators"),
    ("supination", "supinators"),
    ("rotation", "rotators"),
)
NOT_ANATOMICAL = ("generic", "passive", "", None)


def muscle_group(action) -> str | None:
    """ "elbow_flexion" -> "elbow flexors"; None for generic/passive/unknown actions."""
    if action in NOT_ANATOMICAL:
        return None
    for suffix, agent in _AGENT:
        if action == suffix or action.endswith("_" + suffix):
            joint = action[: -len(suffix)].rstrip("_").replace("_", " ")
            return f"{joint} {agent}".strip()
    return action.replace("_", " ")


def technical_label(bone: str, axis: str, side: str) -> str:
    return f"{bone} {axis}{side}"


def words_for_rig(rig) -> dict:
    """{(bone, axis, side): name in words} for every half-joint of a RigModel.

    The two half-joints of a dof whose actions have the same name (the trunk bends left
    and right by "trunk_lateral_bending") are told apart by their sign.
    """
    out = {}
    for bone in rig.bones:
        prefix = f"{bone.side} " if bone.side in ("L", "R") else ""
        for axis, (plus, minus) in zip(bone.axis_labels, bone.actions, strict=False):
            for side, action in (("+", plus), ("-", minus)):
                group = muscle_group(action)
                if group is None:
                    out[(bone.name, axis, side)] = technical_label(bone.name, axis, side)
                    continue
                same = plus == minus
                out[(bone.name, axis, side)] = prefix + group + (f" {side}" if same else "")
    return out


def name_of(words: dict, key) -> str:
    """The name in words, or the technical label for a half-joint the rig does not have."""
    return words.get(key) or technical_label(*key)
