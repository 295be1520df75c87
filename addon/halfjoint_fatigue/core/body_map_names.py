"""Body parts from bone names, for rigs that are not whole humanoids (bpy-free).

When the structure shows no pelvis and chest (an arm alone, a prop, generated Rigify whose
deforming bones hang from control bones and so form no tree), ``body_map`` falls back to
``by_names``: each bone's part from its name (Rigify, Mixamo, Unreal, MPFB, CMU spellings,
``name_part``), up from gravity, left from the side-named limb roots seen from the trunk.
"""

import numpy as np

from .body_map_types import PRIMARY_PARTS, BodyFrame, BodyMap, BonePart, missing_segments, unit
from .naming import parse

_NAME_PARTS = {
    "head": "head",
    "hips": "pelvis",
    "pelvis": "pelvis",
    "spine": "spine",
    "chest": "spine",
    "upperchest": "spine",
    "torso": "spine",
    "abdomen": "spine",
    "waist": "spine",
    "upperarm": "upper_arm",
    "arm": "upper_arm",
    "humerus": "upper_arm",
    "forearm": "forearm",
    "lowerarm": "forearm",
    "hand": "hand",
    "thigh": "thigh",
    "upleg": "thigh",
    "upperleg": "thigh",
    "femur": "thigh",
    "shin": "shank",
    "leg": "shank",
    "lowerleg": "shank",
    "calf": "shank",
    "foot": "foot",
}
_NAME_PREFIX_PARTS = {
    "neck": "neck",
    "clavicle": "clavicle",
    "collar": "clavicle",
    "shoulder": "clavicle",
    "thumb": "finger",
    "index": "finger",
    "middle": "finger",
    "ring": "finger",
    "pinky": "finger",
    "finger": "finger",
    "palm": "finger",
    "toe": "toes",
    "ball": "toes",
    "heel": "foot",
}


def name_part(name) -> str | None:
    p = parse(name)
    if p.key in _NAME_PARTS:
        return _NAME_PARTS[p.key]
    for prefix, part in _NAME_PREFIX_PARTS.items():
        if p.key.startswith(prefix):
            return part
    return None


def by_names(bones, parts, members, up_hint, notes):
    notes.append(
        "no pelvis and chest found (not a whole humanoid): body parts read from the bone "
        "names, up from gravity"
    )
    parsed = [parse(b.name) for b in bones]
    layers = {p.layer for i, p in enumerate(parsed) if i in members}
    layer = "DEF" if "DEF" in layers else ("ORG" if "ORG" in layers else "")
    for i in members:
        p = parsed[i]
        part = name_part(bones[i].name)
        if part is None:
            continue
        if p.key == "pelvis" and p.side:
            part = "hip_bone"
        rigify_spine = not any(parsed[m].key == "head" for m in members) and any(
            parsed[m].key == "spine" and parsed[m].index == 6 for m in members
        )
        if rigify_spine and p.key == "spine" and p.index is not None and p.index >= 4:
            part = "head" if p.index >= 6 else "neck"
        role = "primary" if part in PRIMARY_PARTS and p.layer == layer else "auxiliary"
        parts[i] = BonePart(
            part, p.side if part not in ("spine", "pelvis", "head", "neck") else None, role
        )
    # The lowest trunk bone of the chain is the pelvis (it turns the whole body).
    member_set = set(members)
    for i in members:
        if parts[i].part not in ("pelvis", "spine") or parts[i].role != "primary":
            continue
        j = bones[i].parent
        below = False
        while j >= 0:
            if j in member_set and parts[j].part in ("pelvis", "spine"):
                below = True
                break
            j = bones[j].parent
        parts[i].part = "spine" if below else "pelvis"
    pelvises = [i for i in members if parts[i].part == "pelvis" and parts[i].role == "primary"]
    for i in pelvises[1:]:
        parts[i].part = "spine"
    _spread_names(bones, parts)
    for i in set(range(len(bones))) - member_set:
        if parts[i].part is None:
            parts[i] = BonePart(None, None, "helper", "not a deforming bone")
    frame = fallback_frame(bones, parts, up_hint)
    if frame is not None and notes is not None:
        notes.append("facing from the bone names and Blender's front (-Y)")
    bm = BodyMap(parts, frame, False, notes=notes)
    bm.spine = [
        i for i, p in enumerate(parts) if p.part in ("pelvis", "spine") and p.role == "primary"
    ]
    bm.missing = missing_segments(bm)
    return bm


def _spread_names(bones, parts):
    for i, b in enumerate(bones):
        if parts[i].part is not None:
            continue
        j = b.parent
        while j >= 0:
            if parts[j].part in ("hand", "foot", "head") and parts[j].role != "unmapped":
                part = {"hand": "finger", "foot": "toes", "head": "face"}[parts[j].part]
                parts[i] = BonePart(
                    part, parts[j].side, "auxiliary", f"under {bones[j].name}", True
                )
                break
            j = bones[j].parent


def fallback_frame(bones, parts, up):
    """Up from gravity; left from limbs named by side (seen from the trunk), else Blender's
    +X; forward = left x up."""
    trunk = [
        np.asarray(b.head, dtype=float)
        for b, p in zip(bones, parts, strict=True)
        if p.part in ("pelvis", "spine", "head", "neck")
    ]
    roots = [np.asarray(b.head, dtype=float) for b in bones if b.parent < 0]
    ref = np.mean(trunk or roots or [np.zeros(3)], axis=0)
    sides = []
    for b, p in zip(bones, parts, strict=True):
        # Limb roots only (a named bone whose parent is not of its side): the rest of a
        # limb may reach forward.
        if p.side and p.role == "primary" and (b.parent < 0 or parts[b.parent].side != p.side):
            off = np.asarray(b.head, dtype=float) - ref
            sides.append(off if p.side == "L" else -off)
    left = unit(np.sum(sides, axis=0)) if sides else np.zeros(3)
    left = unit(left - up * (left @ up))
    if not left.any():
        x = np.array([1.0, 0.0, 0.0])
        left = unit(x - up * (x @ up))
        if not left.any():
            left = unit(np.cross(up, [0.0, -1.0, 0.0]))
    forward = unit(np.cross(left, up))
    return BodyFrame(np.asarray(up, dtype=float), forward, left)
