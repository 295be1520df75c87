"""Which armature the add-on works on: the one rule (no bpy; objects are duck-typed).

In order: the armature named in the scene's settings (``scene.halfjoint.armature``); the
active object when it is an armature; the scene's only armature. Anything else is no
choice (None): with several armatures and none named or active, guessing would evaluate
the wrong one.
"""


def choose_armature(objects, chosen=None, active=None):
    if chosen is not None:
        return chosen
    if active is not None and active.type == "ARMATURE":
        return active
    armatures = [o for o in objects if o.type == "ARMATURE"]
    return armatures[0] if len(armatures) == 1 else None
