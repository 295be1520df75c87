"""The body map stored on an armature: one bone per segment, the user's choice winning (bpy-free).

The sidebar shows the map as one field per segment (``SLOTS``): the pelvis and the chest
(the trunk is the chain of bones from the pelvis up to the chest), the head, and per side
upper arm, forearm, hand, thigh, shank and foot. ``detected`` reads those fields off a map
found by structure; ``apply`` makes the fields the user edited win over it:

- a limb or head field names the one bone that carries the segment: de Leva's mass and
  centre of mass go on it, the bones the structure had given that segment stay in it
  without mass (like a twist bone), and the bone leaves the part it had;
- the pelvis and chest fields set the trunk chain: every bone from the chest down to the
  pelvis through the parents (the chest must hang below the pelvis in the hierarchy).

A field naming a bone the armature does not have (renamed or deleted since it was stored)
is a ``StaleMapError`` naming the field and the bone, raised before anything is computed.
"""

import copy

from .body_map_types import BonePart, label, missing_segments

LIMB_SEGMENTS = ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")

# (field key, part, side): the key is a property name, label(part, side) what is shown.
SLOTS = (
    ("pelvis", "pelvis", None),
    ("chest", "spine", None),
    ("head", "head", None),
    *((f"{p}_{s}", p, s) for s in ("L", "R") for p in LIMB_SEGMENTS),
)
SLOT_KEYS = tuple(k for k, _p, _s in SLOTS)


def slot_label(key) -> str:
    """What the sidebar calls a field: "thigh.L", "pelvis", "chest (top of the trunk)"."""
    for k, part, side in SLOTS:
        if k == key:
            return "chest" if k == "chest" else label(part, side)
    raise KeyError(key)


class StaleMapError(ValueError):
    """The stored map names bones the armature does not have."""


def _depth(bones, i) -> int:
    d = 0
    while bones[i].parent >= 0:
        i = bones[i].parent
        d += 1
    return d


def detected(bm, bones) -> dict:
    """{field key: bone name or ""}: the map's bone for each field (the proximal bone of a
    segment carried by a chain, the pelvis and the top of the spine)."""
    out = dict.fromkeys(SLOT_KEYS, "")
    if bm.spine:
        out["pelvis"] = bones[bm.spine[0]].name
        if len(bm.spine) > 1:
            out["chest"] = bones[bm.spine[-1]].name
    for key, part, side in SLOTS:
        if key in ("pelvis", "chest"):
            continue
        idx = [
            i
            for i, b in enumerate(bm.bones)
            if b.role == "primary" and b.part == part and b.side == side
        ]
        if idx:
            out[key] = bones[min(idx, key=lambda i: (_depth(bones, i), i))].name
    return out


def check(edits: dict, bones, armature="") -> None:
    """Raises StaleMapError for fields naming missing bones, ValueError for one bone in two
    fields or an unknown field."""
    names = {b.name for b in bones}
    where = f" on armature {armature!r}" if armature else ""
    stale = [(k, v) for k, v in edits.items() if v and v not in names]
    if stale:
        items = "; ".join(f"{slot_label(k)} is bone {v!r}" for k, v in stale)
        raise StaleMapError(
            f"the body map stored{where} names bones the armature does not have (renamed or "
            f"deleted?): {items}. Pick the bone in the sidebar (Fatigue > Body Map) or press "
            f"Re-detect"
        )
    unknown = [k for k in edits if k not in SLOT_KEYS]
    if unknown:
        raise ValueError(f"the body map stored{where} has unknown fields {unknown}")
    seen = {}
    for k, v in edits.items():
        if not v:
            continue
        if v in seen and {seen[v], k} != {"pelvis", "chest"}:
            raise ValueError(
                f"the body map stored{where} gives bone {v!r} to two segments: "
                f"{slot_label(seen[v])} and {slot_label(k)}"
            )
        seen[v] = k


def apply(bm, bones, edits: dict, armature=""):
    """A copy of BodyMap ``bm`` with the edited fields (``{key: bone name}``, "" = no
    bone: the segment is left out) winning. ``bones``: the RestBones ``bm`` was built on."""
    check(edits, bones, armature)
    if not edits:
        return bm
    out = copy.deepcopy(bm)
    index = {b.name: i for i, b in enumerate(bones)}
    auto = detected(bm, bones)
    for key, part, side in SLOTS:
        if key in ("pelvis", "chest") or key not in edits:
            continue
        chosen = index.get(edits[key]) if edits[key] else None
        where = label(part, side)
        for i, p in enumerate(out.bones):
            if i != chosen and p.role == "primary" and p.part == part and p.side == side:
                p.role = "auxiliary"
                p.note = (
                    f"{where} set to {edits[key]} in the stored body map"
                    if chosen is not None
                    else f"{where} left out in the stored body map"
                )
        if chosen is not None:
            out.bones[chosen] = BonePart(part, side, "primary", "set in the stored body map")
        out.notes.append(f"{where}: {edits[key] or 'no bone'} (stored body map)")
    if "pelvis" in edits or "chest" in edits:
        _apply_trunk(out, bones, index, edits, auto, armature)
    out.missing = missing_segments(out)
    return out


def _apply_trunk(out, bones, index, edits, auto, armature):
    pelvis = edits.get("pelvis", auto["pelvis"])
    chest = edits.get("chest", auto["chest"])
    if not pelvis:
        chain = []
    elif not chest or chest == pelvis:
        chain = [index[pelvis]]
    else:
        chain, j = [], index[chest]
        while j >= 0 and j != index[pelvis]:
            chain.append(j)
            j = bones[j].parent
        if j < 0:
            where = f" on armature {armature!r}" if armature else ""
            raise ValueError(
                f"the body map stored{where}: chest bone {chest!r} does not hang below "
                f"pelvis bone {pelvis!r} (the trunk is the chain of parents from the chest "
                f"down to the pelvis)"
            )
        chain = [index[pelvis]] + chain[::-1]
    for i in out.spine:
        if i not in chain and out.bones[i].role == "primary":
            out.bones[i].role = "auxiliary"
            out.bones[i].note = "not in the trunk chain of the stored body map"
    for k, i in enumerate(chain):
        part = "pelvis" if k == 0 else "spine"
        out.bones[i] = BonePart(part, None, "primary", "trunk set in the stored body map")
    out.spine = chain
    out.notes.append(f"trunk: {pelvis or 'no bone'} to {chest or pelvis or '-'} (stored body map)")
