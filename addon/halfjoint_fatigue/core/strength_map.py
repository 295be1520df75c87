"""Strength action per half-joint, from the joint a bone moves and the dof's local axis.

Blender rigs bend their hinges about the bone's local X axis (Rigify, Mixamo and most
hand-made rigs keep X across the limb), so X carries flexion/extension; the other axes get
the "generic" profile until a user assigns better ones (the per-bone property overrides
these). Which sign of X is flexion depends on bone roll: this table assumes positive X is
flexion (elbow, knee and hip of Rigify's metarig bend that way) and is an assumption, shown
as such in the rig report.
"""

X_ACTIONS = {
    "shoulder": ("shoulder_flexion", "shoulder_extension"),
    "elbow": ("elbow_flexion", "elbow_extension"),
    "wrist": ("wrist_flexion", "wrist_extension"),
    "hip": ("hip_flexion", "hip_extension"),
    "knee": ("knee_flexion", "knee_extension"),
    "ankle": ("ankle_dorsiflexion", "ankle_plantarflexion"),
    "trunk": ("trunk_flexion", "trunk_extension"),
    "neck": ("neck_flexion", "neck_extension"),
}


def half_joint_actions(joint: str | None, axis: str) -> tuple:
    """(action of d+, action of d-) for a dof about local ``axis`` ("X", "Y", "Z")."""
    if joint in X_ACTIONS and axis == "X":
        return X_ACTIONS[joint]
    return ("generic", "generic")
