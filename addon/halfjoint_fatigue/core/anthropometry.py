"""Segment masses and centres of mass from de Leva (1996) over the body map's segments.

Source: shared/data/anthropometry.md (de Leva, J Biomech 29:1223, 1996). Masses are a share
of body mass; centres of mass a fraction of segment length from the first-named end, turned
here into a fraction head -> tail of the bone that carries the segment.

Roles: a *primary* bone carries (a length-weighted share of) a segment's mass; an *auxiliary*
bone is part of a segment whose mass is counted in its primary bones (fingers in the hand,
clavicles in the trunk, neck in the head: de Leva's head runs vertex -> C7); an *unmapped*
bone has no segment and is listed so that the user can give it a mass.
"""

from dataclasses import dataclass, field

import numpy as np

from .body_map_types import BodyMap, RestBone

# segment: (mass % M, mass % F, CoM % M, CoM % F, measured from the top/distal end?)
# "from_top": de Leva measures head and trunk parts from the upper end, while rig bones of
# the spine and head run upwards (head of the bone at the bottom).
DE_LEVA = {
    "head": (6.94, 6.68, 50.02, 48.41, True),
    "trunk": (43.46, 42.57, 51.38, 49.64, True),
    "upper_trunk": (15.96, 15.45, 29.99, 20.77, True),
    "mid_trunk": (16.33, 14.65, 45.02, 45.12, True),
    "lower_trunk": (11.17, 12.47, 61.15, 49.20, True),
    "upper_arm": (2.71, 2.55, 57.72, 57.54, False),
    "forearm": (1.62, 1.38, 45.74, 45.59, False),
    "hand": (0.61, 0.56, 79.00, 74.74, False),
    "thigh": (14.16, 14.78, 40.95, 36.12, False),
    "shank": (4.33, 4.81, 44.59, 44.16, False),
    "foot": (1.37, 1.29, 44.15, 40.14, False),
}


# de Leva's trunk parts along the trunk, male / female (mm; de Leva 1996, Table 1; the
# whole trunk, C7 -> mid-hip, is 603.3 / 614.8 mm, shared/data/anthropometry.md): lower trunk
# navel -> mid-hip, mid trunk xiphoid -> navel, upper trunk suprasternale -> xiphoid.
TRUNK_LENGTH = (603.3, 614.8)
TRUNK_PART_LENGTHS = {
    "lower_trunk": (145.7, 181.5),
    "mid_trunk": (215.5, 205.3),
    "upper_trunk": (170.7, 142.5),
}

# de Leva's hand (wrist joint centre to the 3rd metacarpale) over his forearm (elbow to
# wrist), male / female: 86.2 / 268.9 mm and 78.0 / 264.3 mm (shared/data/anthropometry.md).
HAND_TO_FOREARM = (0.0862 / 0.2689, 0.0780 / 0.2643)
# A hand bone this far from de Leva's proportion (x or /) is not the hand: its tail marks
# no joint (Blender's BVH import gives a zero-length bone its parent's length).
HAND_LENGTH_TOLERANCE = 2.0

# The rest bones the mass mapping reads are the body map's.
BoneIn = RestBone


@dataclass
class BoneMass:
    name: str
    segment: str | None
    role: str  # "primary", "auxiliary", "unmapped"
    side: str | None
    mass: float = 0.0
    com: float = 0.5
    # The centre of mass as a rest point (armature space, metres) where it is not on the
    # bone's line (a hand placed by de Leva's proportions); it replaces ``com`` then.
    com_point: tuple | None = None
    joint: str | None = None
    note: str = ""


@dataclass
class MassMapping:
    bones: list
    unmapped: list = field(default_factory=list)  # bone names with no segment
    missing_segments: list = field(default_factory=list)  # "thigh.L": no bone carries it
    body_mass: float = 0.0

    @property
    def total_mass(self) -> float:
        return sum(b.mass for b in self.bones)


def _length(b: BoneIn) -> float:
    return sum((t - h) ** 2 for h, t in zip(b.head, b.tail, strict=True)) ** 0.5


def _column_total(col: int) -> float:
    whole = ("head", "trunk", "upper_arm", "forearm", "hand", "thigh", "shank", "foot")
    return sum(DE_LEVA[s][col] * (1 if s in ("head", "trunk") else 2) for s in whole)


def map_masses(bones: list, body: BodyMap, body_mass: float, sex: str = "male") -> MassMapping:
    """Distributes ``body_mass`` (kg) over ``bones`` by de Leva's table (sex "male"/"female"):
    each segment of the body map over its primary bones (by length), the trunk over the
    spine from the pelvis up (lower, mid, upper trunk)."""
    col = 0 if sex == "male" else 1
    # The printed female column sums to 99.99 % (rounding): normalize so a complete rig
    # carries exactly the body mass.
    body_mass_pct = body_mass / _column_total(col)
    up = np.asarray(body.frame.up, dtype=float)
    out = []
    for b, p in zip(bones, body.bones, strict=True):
        role = p.role if p.role in ("primary", "auxiliary") else "unmapped"
        out.append(BoneMass(b.name, p.segment, role, p.side, joint=p.joint, note=p.note))
    mapping = MassMapping(bones=out, body_mass=body_mass)
    groups: dict = {}
    for i, bm in enumerate(out):
        if bm.role == "primary" and bm.segment not in ("trunk", None):
            groups.setdefault((bm.segment, bm.side), []).append(i)
    spine = [i for i in body.spine if out[i].role == "primary"]
    mid_hip = _mid_hip(bones, body)
    if spine and mid_hip is not None:
        _place_trunk(bones, out, spine, mid_hip, body_mass_pct * 100.0, col, up)
    elif spine:
        _share_trunk(bones, out, spine, body_mass_pct * 100.0, col, up)
    for (seg, _side), idx in groups.items():
        c_m, c_f, from_top = DE_LEVA[seg][2:5]
        seg_mass = body_mass_pct * DE_LEVA[seg][col]
        com = (c_m, c_f)[col] / 100.0
        if len(idx) == 1:
            i = idx[0]
            out[i].mass = seg_mass
            out[i].com = 1.0 - com if from_top and _up(bones[i], up) else com
            continue
        _split_segment(bones, out, idx, seg_mass, com, from_top, up)
    if spine:
        _place_head(bones, out, body, spine, col)
    for (seg, side), idx in groups.items():
        if seg == "hand":
            _place_hand(bones, out, idx, side, col)
    for bm in out:
        if bm.role == "auxiliary" and not bm.note:
            bm.note = f"mass counted in {bm.segment}"
    mapping.unmapped = [
        bm.name for bm in out if bm.role == "unmapped" and bm.note != "not a deforming bone"
    ]
    mapping.missing_segments = list(body.missing)
    return mapping


def _place_hand(bones, out, idx, side, col):
    """The hand segment's mass at de Leva's centre of mass, 79.0 % / 74.7 % of the hand
    length from the wrist (the head of the segment's first bone ``i``), unless ``i`` alone
    is the whole hand (its fingers branch at its tail or head, its length within
    HAND_LENGTH_TOLERANCE of de Leva's hand for this forearm): then at that fraction of it.

    Otherwise the hand length is de Leva's proportion of this rig's forearm (elbow to
    wrist) and the point lies along the hand bone, or along the forearm when the bone is
    not the hand's direction (its fingers start at its head, or its length is out of
    tolerance: Blender's BVH import gives a zero-length hand its forearm's length, or on
    5.x a few millimetres across it). A hand split over several bones (palm and
    metacarpals branching along the hand bone and none from its tail, Rigify's
    ``palm.01.L``.., or several bones given the hand) puts the whole mass on ``i`` at that point; the others are parts of the
    same segment and weigh 0. The point is a rest point (``com_point``): it need not lie on
    the bone's line."""
    i = min(idx, key=lambda j: _depth(bones, j))
    forearm = [
        j
        for j, b in enumerate(out)
        if b.role == "primary" and b.segment == "forearm" and b.side == side
    ]
    if not forearm:
        return
    elbow = np.asarray(bones[min(forearm, key=lambda j: _depth(bones, j))].head, dtype=float)
    wrist = np.asarray(bones[i].head, dtype=float)
    along = np.asarray(bones[i].tail, dtype=float) - wrist
    forearm_len = float(np.linalg.norm(wrist - elbow))
    length = _length(bones[i])
    if forearm_len <= 0.0 or length <= 0.0:
        return
    hand_len = HAND_TO_FOREARM[col] * forearm_len
    frac = DE_LEVA["hand"][2 + col] / 100.0
    kids = [j for j, b in enumerate(bones) if b.parent == i]

    def gap(j, end):
        return float(np.linalg.norm(np.asarray(bones[j].head, dtype=float) - end))

    from_head = bool(kids) and all(gap(j, wrist) < 0.05 * length for j in kids)
    # Split: no child carries on from the tail (the knuckles), some branch off along the
    # bone (Rigify's palms); a thumb near the wrist beside fingers at the tail is not.
    tail = wrist + along
    at_tail = any(gap(j, tail) < 0.1 * length for j in kids)
    inside = [] if at_tail else [j for j in kids if min(gap(j, wrist), gap(j, tail)) > 0.1 * length]
    ratio = length / hand_len
    in_tolerance = 1.0 / HAND_LENGTH_TOLERANCE <= ratio <= HAND_LENGTH_TOLERANCE
    split = len(idx) > 1 or bool(inside)
    if not from_head and in_tolerance and not split:
        out[i].com = frac  # the bone is the hand: de Leva's fraction of it
        return
    degenerate = from_head or not in_tolerance
    u = (wrist - elbow) / forearm_len if degenerate else along / length
    point = wrist + frac * hand_len * u
    mass = sum(out[j].mass for j in idx)
    for j in inside:
        out[j].note = f"mass counted in {bones[i].name} (same segment)"
    for j in idx:
        if j != i:
            out[j].mass = 0.0
            out[j].com_point = None
            out[j].note = f"mass counted in {bones[i].name} (same segment)"
    out[i].mass = mass
    out[i].com_point = tuple(float(v) for v in point)
    out[i].com = float((point - wrist) @ along / (length * length))  # its shadow on the bone
    if degenerate:
        why = "its fingers start at its head" if from_head else f"{ratio:.2f} x de Leva's hand"
        what = f"hand bone {length:.3f} m is not the hand ({why})"
        direction = "along the forearm"
    else:
        names = [bones[j].name for j in (inside or [j for j in idx if j != i])]
        what = f"the hand is split over {bones[i].name} and {', '.join(names[:3])}" + (
            ", ..." if len(names) > 3 else ""
        )
        direction = f"along {bones[i].name}"
    out[i].note = (
        f"{what}: centre of mass at de Leva's {frac:.3f} x hand length {hand_len:.3f} m "
        f"(of the forearm's {forearm_len:.3f} m) from the wrist, {direction}"
    )


def _split_segment(bones, out, idx, seg_mass, com, from_top, up):
    """A segment carried by a chain of bones (twist bones: DEF-thigh.L, DEF-thigh.L.001):
    the whole mass goes to the piece holding de Leva's centre of mass, at its place in that
    piece, so mass and centre of mass (all the statics needs) are de Leva's exactly."""
    chain = sorted(idx, key=lambda i: _depth(bones, i))
    lengths = [_length(bones[i]) for i in chain]
    total = sum(lengths)
    if total <= 0.0:
        out[chain[0]].mass = seg_mass
        return
    frac = 1.0 - com if from_top and _up(bones[chain[0]], up) else com
    at = frac * total
    start = 0.0
    for k, (i, ln) in enumerate(zip(chain, lengths, strict=True)):
        if at <= start + ln or k == len(chain) - 1:
            out[i].mass = seg_mass
            out[i].com = (at - start) / ln if ln > 0.0 else 0.5
            for j in chain:
                if j != i:
                    out[j].note = f"mass counted in {bones[i].name} (same segment)"
            return
        start += ln


def _depth(bones, i) -> int:
    d = 0
    while bones[i].parent >= 0:
        i = bones[i].parent
        d += 1
    return d


def _up(b: BoneIn, up) -> bool:
    d = np.asarray(b.tail, dtype=float) - np.asarray(b.head, dtype=float)
    return float(d @ up) >= 0.0


def _mid_hip(bones, body):
    """de Leva's lower trunk end: the midpoint of the hip joint centres (the heads of the
    two thighs' first bones); None without both thighs."""
    hips = []
    for side in ("L", "R"):
        thigh = [
            i
            for i, p in enumerate(body.bones)
            if p.role == "primary" and p.segment == "thigh" and p.side == side
        ]
        if not thigh:
            return None
        hips.append(np.asarray(bones[min(thigh, key=lambda i: _depth(bones, i))].head, float))
    return 0.5 * (hips[0] + hips[1])


def _place_trunk(bones, out, idx, mid_hip, body_mass, col, up):
    """de Leva's trunk parts (lower, mid, upper trunk) at their centres of mass along the
    body's trunk, whatever the rig's spine bones: the trunk runs from the mid-hip point to
    the top of the spine chain (the last spine bone's tail, at C7 where the neck starts),
    each part's centre of mass lies at de Leva's distance above the mid-hip point
    (TRUNK_PART_LENGTHS, his CoM fractions from each part's upper end) scaled to this
    trunk's length, and its mass goes on the spine bone whose span along the trunk holds
    that height, at its place on that bone. So a Mixamo spine of three bones and an MPFB
    spine of five put the same weights at the same body points."""
    c7 = np.asarray(bones[idx[-1]].tail, dtype=float)
    axis = c7 - mid_hip
    length = float(np.linalg.norm(axis))
    if not length > 0.0:
        _share_trunk(bones, out, idx, body_mass, col, up)
        return
    axis /= length
    scale = length / TRUNK_LENGTH[col]
    below = 0.0  # mm of de Leva's trunk below the current part, from the mid-hip point
    placed = {}  # bone index -> [mass, mass * fraction]
    for part in ("lower_trunk", "mid_trunk", "upper_trunk"):
        part_len = TRUNK_PART_LENGTHS[part][col]
        from_top = DE_LEVA[part][2 + col] / 100.0
        height = (below + part_len * (1.0 - from_top)) * scale
        below += part_len
        i, frac = _spine_place(bones, idx, mid_hip, axis, height)
        m = body_mass * DE_LEVA[part][col] / 100.0
        acc = placed.setdefault(i, [0.0, 0.0])
        acc[0] += m
        acc[1] += m * frac
    carriers = ", ".join(bones[i].name for i in idx if i in placed)
    for i in idx:
        mass, moment = placed.get(i, (0.0, 0.0))
        out[i].mass = mass
        out[i].com = moment / mass if mass else 0.5
        if not mass:
            # no part's centre of mass lies on this bone: its share of the trunk is in the
            # parts carried by the others (counted there, as a clavicle's is)
            out[i].role = "auxiliary"
            out[i].note = f"mass counted in the trunk parts on {carriers}"


def _place_head(bones, out, body, spine, col):
    """de Leva's head (and neck) runs from C7 (the top of the spine chain) to the vertex
    (the top of the head chain), its centre of mass 50.02 % / 48.41 % of that from the
    vertex: the head's mass goes on the neck or head bone holding that point, at its place
    there, however the rig splits neck and head (an unnamed end bone above the skull only
    lengthens the head to its tail)."""
    chain = [
        i
        for i, p in enumerate(body.bones)
        if p.part in ("neck", "head") and out[i].role in ("primary", "auxiliary")
    ]
    heads = [i for i in chain if body.bones[i].part == "head"]
    mass = sum(out[i].mass for i in chain)
    if not heads or not mass > 0.0:
        return
    chain.sort(key=lambda i: _depth(bones, i))
    c7 = np.asarray(bones[spine[-1]].tail, dtype=float)
    vertex = np.asarray(bones[max(heads, key=lambda i: _depth(bones, i))].tail, dtype=float)
    axis = vertex - c7
    length = float(np.linalg.norm(axis))
    if not length > 0.0:
        return
    axis /= length
    from_vertex = DE_LEVA["head"][2 + col] / 100.0
    height = (1.0 - from_vertex) * length
    i, frac = _spine_place(bones, chain, c7, axis, height)
    for j in chain:
        if out[j].mass > 0.0 and j != i:
            out[j].role = "auxiliary"
            out[j].note = f"mass counted in {bones[i].name} (same segment)"
        out[j].mass = 0.0 if j != i else mass
    out[i].role = "primary"
    out[i].com = frac
    out[i].note = ""


def _spine_place(bones, idx, mid_hip, axis, height):
    """(bone index, fraction head -> tail) of the spine bone whose span along ``axis``
    (heights above ``mid_hip``) holds ``height``; below the first bone, the first (a
    fraction < 0), above the last, the last."""
    spans = []
    for i in idx:
        h0 = float((np.asarray(bones[i].head, dtype=float) - mid_hip) @ axis)
        h1 = float((np.asarray(bones[i].tail, dtype=float) - mid_hip) @ axis)
        spans.append((i, h0, h1))
    pick = spans[0] if height < max(spans[0][1], spans[0][2]) else spans[-1]
    for span in spans:
        lo, hi = min(span[1], span[2]), max(span[1], span[2])
        if lo <= height <= hi:
            pick = span
            break
    i, h0, h1 = pick
    frac = (height - h0) / (h1 - h0) if abs(h1 - h0) > 1e-9 else 0.5
    return i, frac


def _share_trunk(bones, out, idx, body_mass, col, up):
    """Shares de Leva's trunk over the spine chain (``idx``: pelvis first): lower, mid and
    upper trunk parts (a rig without two thighs, where the trunk's lower end is unknown)."""
    parts = ["upper_trunk", "mid_trunk", "lower_trunk"]
    n = len(idx)
    if n == 1:
        assign = {idx[0]: ["trunk"]}
    elif n == 2:
        assign = {idx[0]: ["lower_trunk", "mid_trunk"], idx[1]: ["upper_trunk"]}
    else:
        assign = {idx[0]: ["lower_trunk"], idx[-1]: ["upper_trunk"]}
        for i in idx[1:-1]:
            assign[i] = ["mid_trunk"]
    # Several bones sharing the mid part split it evenly.
    share = {p: sum(1 for v in assign.values() if p in v) for p in parts + ["trunk"]}
    for i, names in assign.items():
        mass = 0.0
        moment = 0.0
        for p in names:
            m = body_mass * DE_LEVA[p][col] / 100.0 / share[p]
            c = DE_LEVA[p][2 + col] / 100.0
            c = 1.0 - c if _up(bones[i], up) else c
            mass += m
            moment += m * c
        out[i].mass = mass
        out[i].com = moment / mass if mass else 0.5
