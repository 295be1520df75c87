"""Which bone is which body part, from the armature's structure and rest geometry (bpy-free).

A humanoid skeleton, whatever its names, is a tree with two hubs: the pelvis, where two
legs and the spine meet, and the chest, where two arms, the spine and the neck meet. Seen
as an undirected tree of bones, both hubs are the only bones with three *long* branches
(a branch as long as a quarter of the figure); the spine is the path between them. Each
limb is read along its main path (at every bone, on to the branch that reaches farthest):

- leg: optional pelvis bones running sideways to the hip joint (CMU's ``LHipJoint``),
  thigh and shank (split at the joint nearest half of the hip-to-ankle length, so twist
  bones that split a segment stay in it), foot (the first bone whose head is in the lowest
  fifth of the leg) and toes after it;
- arm: optional clavicle bones, upper arm and forearm, chosen by segment proportions
  (de Leva: forearm ~0.95 x upper arm, clavicle ~0.6 x upper arm), hand (the first bone
  where the fingers branch off, or a short last bone), fingers after it;
- head: neck bones, then the head (the last bone that is not an end helper).

Up is the pelvis-to-chest direction (shoulder joints minus hip joints); forward is where
the toes point (the feet's horizontal direction); left is up x forward, so left and right
come from geometry, and names are only hints (a facing read from names when the rig has no
feet, Blender's -Y front when nothing tells). Anything else hanging from a mapped bone
(twist and helper bones, props' sockets) belongs to that bone's segment. Rigs that are not
humanoid (one arm, a prop) fall back to names for what they have (``body_map_names``), with a
note; nothing here raises on a strange tree.

Segments are de Leva's (``anthropometry.DE_LEVA``); ``part`` is the anatomical part a
bone is (``clavicle``, ``toes`` ...), ``joint`` the joint its rotation turns (at its head).
"""

import numpy as np

from .body_map_names import by_names, fallback_frame, name_part
from .body_map_types import (
    LIMB_PARTS,
    PARTS,
    PRIMARY_PARTS,
    BodyFrame,
    BodyMap,
    BonePart,
    RestBone,
    label,
    missing_segments,
    unit,
)
from .naming import parse

__all__ = [
    "LIMB_PARTS",
    "PARTS",
    "PRIMARY_PARTS",
    "BodyFrame",
    "BodyMap",
    "BonePart",
    "RestBone",
    "build_body_map",
    "label",
    "name_part",
]

LONG_BRANCH = 0.25  # x figure size: a limb or the trunk, not a hand, a breast or a helper
FOOT_ZONE = 0.2  # the foot starts in the lowest fifth of the leg's drop
# de Leva (1996) segment lengths, male (mm): upper arm 281.7, forearm 268.9; clavicle from
# the sternal notch to the acromion ~0.6 of the upper arm (shared/data/anthropometry.md).
FOREARM_TO_UPPER_ARM = 0.95
CLAVICLE_TO_UPPER_ARM = 0.6
HAND_TO_FOREARM = 0.5  # a rig's hand bone (wrist to knuckles or fingertips) / forearm
THIGH_SHARE = 0.49  # thigh 422 mm of hip-to-ankle 856 mm (de Leva male: thigh + shank)


class _Tree:
    """The chosen bones as an undirected tree with rest points."""

    def __init__(self, bones, members):
        self.bones = bones
        self.members = members
        pos = {i: k for k, i in enumerate(members)}
        self.parent = {}
        for i in members:
            j = bones[i].parent
            while j >= 0 and j not in pos:
                j = bones[j].parent
            self.parent[i] = j
        self.nbrs = {i: [] for i in members}
        for i in members:
            if self.parent[i] >= 0:
                self.nbrs[i].append(self.parent[i])
                self.nbrs[self.parent[i]].append(i)
        self.head = {i: np.asarray(bones[i].head, dtype=float) for i in members}
        self.tail = {i: np.asarray(bones[i].tail, dtype=float) for i in members}
        self._branch_cache = {}

    def branch(self, v, u) -> list:
        """Bones of the component holding u once the edge v-u is cut."""
        key = (v, u)
        if key not in self._branch_cache:
            out, stack, seen = [], [u], {v, u}
            while stack:
                x = stack.pop()
                out.append(x)
                for y in self.nbrs[x]:
                    if y not in seen:
                        seen.add(y)
                        stack.append(y)
            self._branch_cache[key] = out
        return self._branch_cache[key]

    def reach(self, v, u) -> float:
        """How far the branch through u reaches from v's head."""
        o = self.head[v]
        pts = [p for x in self.branch(v, u) for p in (self.head[x], self.tail[x])]
        return max(float(np.linalg.norm(p - o)) for p in pts)

    def along(self, parent, child) -> bool:
        """A child lying along its parent (a twist bone: head on the parent, same way)."""
        a, b = self.head[parent], self.tail[parent]
        d = b - a
        n = float(d @ d)
        if n <= 0.0:
            return False
        t = float((self.head[child] - a) @ d) / n
        off = np.linalg.norm(self.head[child] - (a + t * d))
        child_len = np.linalg.norm(self.tail[child] - self.head[child])
        if child_len >= np.sqrt(n):  # a twist bone is shorter than the bone it twists
            return False
        cdir = unit(self.tail[child] - self.head[child])
        return (
            -0.05 < t < 0.95 and off < 0.1 * np.sqrt(n) and cdir @ unit(d) > np.cos(np.radians(15))
        )

    def main_path(self, hub, first) -> list:
        """From ``first`` (a neighbour of hub) on to the farthest-reaching branch each time."""
        path, prev, cur = [first], hub, first
        while True:
            nxt = [y for y in self.nbrs[cur] if y != prev]
            if not nxt:
                return path
            best = max(nxt, key=lambda y: (self.reach(cur, y), -y))
            path.append(best)
            prev, cur = cur, best

    def size(self) -> float:
        pts = np.array([p for i in self.members for p in (self.head[i], self.tail[i])])
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def _skeleton_members(bones) -> tuple:
    """(bones to read the body from, note): the deforming ones when a rig mixes deforming
    and control bones (generated Rigify: the DEF- bones are the body), else all. When the
    deforming bones hang from control bones they form no tree, and the map falls back to
    their names (``body_map_names.by_names``)."""
    deform = [i for i, b in enumerate(bones) if b.deform]
    if 0 < len(deform) < len(bones) and len(deform) >= 10:
        return deform, f"read from the {len(deform)} deforming bones"
    return list(range(len(bones))), ""


def build_body_map(bones: list, gravity=None) -> BodyMap:
    """BodyMap of ``bones`` (RestBone, parents first). ``gravity`` (armature frame) is the
    fallback for up when the structure has no spine."""
    parts = [BonePart() for _ in bones]
    members, member_note = _skeleton_members(bones)
    notes = [member_note] if member_note else []
    up_hint = unit(-np.asarray(gravity, dtype=float)) if gravity is not None else None
    if up_hint is None or not up_hint.any():
        up_hint = np.array([0.0, 0.0, 1.0])
    if not members:
        return BodyMap(parts, fallback_frame(bones, parts, up_hint), False, notes=["no bones"])
    tree = _Tree(bones, members)
    found = _find_hubs(tree)
    if found is None:
        return by_names(bones, parts, members, up_hint, notes)
    pelvis, chest, limbs_p, limbs_c, head_branch, spine = found
    legs = [tree.main_path(pelvis, u) for u in limbs_p]
    arms = [tree.main_path(chest, u) for u in limbs_c]
    hip_pts = [_leg_hip_point(tree, p) for p in legs]
    sh_pts = [tree.head[p[0]] for p in arms]
    up = unit(np.mean(sh_pts, axis=0) - np.mean(hip_pts, axis=0))
    if not up.any():
        up = up_hint
    elif gravity is not None and up @ up_hint > np.cos(np.radians(30.0)):
        # A rig stands upright in its rest pose: gravity is the better vertical (the
        # shoulders sit a little forward of the hips).
        up = up_hint
    elif gravity is not None:
        notes.append("the rest pose does not stand upright under gravity: up from the spine")
    for i in spine:
        parts[i] = BonePart("spine", None, "primary")
    parts[spine[0]].part = "pelvis"
    leg_parts = [_read_leg(tree, p, up) for p in legs]
    forward, fnote = _forward(tree, leg_parts, up, bones, limbs_p, pelvis)
    if fnote:
        notes.append(fnote)
    left = unit(np.cross(up, forward))
    frame = BodyFrame(up, forward, left)
    centre = tree.head[pelvis]
    for path, lp in zip(legs, leg_parts, strict=True):
        side = _side(tree, path, centre, left)
        for i, part in lp.items():
            parts[i] = BonePart(part, side, "primary")
    chest_c = tree.head[chest]
    for path in arms:
        side = _side(tree, path, chest_c, left)
        for i, part in _read_arm(tree, path, up).items():
            parts[i] = BonePart(part, side, "primary")
    if head_branch is not None:
        for i, part in _read_head(tree, tree.main_path(chest, head_branch), up).items():
            parts[i] = BonePart(part, None, "primary")
    _auxiliary_parts(parts)
    _spread(bones, tree, parts)
    _name_check(bones, parts, notes)
    bm = BodyMap(parts, frame, True, notes=notes, spine=spine)
    bm.missing = missing_segments(bm)
    return bm


def _find_hubs(tree):
    """(pelvis, chest, leg branches, arm branches, head branch or None, spine path) or None."""
    size = tree.size()
    if size <= 0.0:
        return None
    long = {}
    for v in tree.members:
        br = [u for u in tree.nbrs[v] if tree.reach(v, u) >= LONG_BRANCH * size]
        if len(br) >= 3:
            long[v] = br
    if len(long) < 2:
        return None
    # Hubs next to each other (a chain of 3-way bones) are one hub: keep, per pair of hubs
    # joined by a path, the two farthest apart.
    hubs = list(long)
    best = None
    for a in hubs:
        for b in hubs:
            if a >= b:
                continue
            path = _path(tree, a, b)
            limbs_a = [u for u in long[a] if u not in path]
            limbs_b = [u for u in long[b] if u not in path]
            if len(limbs_a) < 2 or len(limbs_b) < 2:
                continue
            d = float(np.linalg.norm(tree.head[a] - tree.head[b]))
            if best is None or d > best[0]:
                best = (d, a, b, path, limbs_a, limbs_b)
    if best is None:
        return None
    _, a, b, path, limbs_a, limbs_b = best

    # The legs point away from the other hub (down from the pelvis); arms point sideways
    # or hang towards the pelvis.
    def away(h, other, limbs):
        axis = unit(tree.head[other] - tree.head[h])
        ends = [_far_point(tree, h, u) for u in limbs]
        return float(np.mean([unit(e - tree.head[h]) @ axis for e in ends]))

    if away(a, b, limbs_a) > away(b, a, limbs_b):
        a, b, limbs_a, limbs_b, path = b, a, limbs_b, limbs_a, path[::-1]
    limbs_a = _pick_pair(tree, a, limbs_a)
    limbs_b = _pick_pair(tree, b, limbs_b)
    # Head: among the chest's other branches, the one reaching farthest along the spine.
    axis = unit(tree.head[b] - tree.head[a])
    others = [u for u in tree.nbrs[b] if u not in path and u not in limbs_b]
    head = None
    if others:
        head = max(others, key=lambda u: (_far_point(tree, b, u) - tree.head[b]) @ axis)
        if (_far_point(tree, b, head) - tree.head[b]) @ axis <= 0.0:
            head = None
    return a, b, limbs_a, limbs_b, head, path


def _pick_pair(tree, hub, limbs):
    """The two limbs of a hub: when there are more (a tail, an extra limb), the two most
    alike in reach."""
    if len(limbs) <= 2:
        return limbs
    r = {u: tree.reach(hub, u) for u in limbs}
    pairs = [(abs(r[x] - r[y]), x, y) for k, x in enumerate(limbs) for y in limbs[k + 1 :]]
    _, x, y = min(pairs)
    return [x, y]


def _path(tree, a, b) -> list:
    """Bones from a to b, both included."""
    prev = {a: None}
    stack = [a]
    while stack:
        x = stack.pop()
        if x == b:
            break
        for y in tree.nbrs[x]:
            if y not in prev:
                prev[y] = x
                stack.append(y)
    out, x = [], b
    while x is not None:
        out.append(x)
        x = prev[x]
    return out[::-1]


def _far_point(tree, v, u):
    o = tree.head[v]
    pts = [p for x in tree.branch(v, u) for p in (tree.head[x], tree.tail[x])]
    return max(pts, key=lambda p: float(np.linalg.norm(p - o)))


def _joints(tree, path) -> list:
    """Joint points along a path: each bone's head, then the last bone's tail."""
    return [tree.head[i] for i in path] + [tree.tail[path[-1]]]


def _leg_hip_point(tree, path):
    lp = _read_leg(tree, path, None)
    thigh = [i for i in path if lp.get(i) == "thigh"]
    return tree.head[thigh[0]] if thigh else tree.head[path[0]]


def _read_leg(tree, path, up) -> dict:
    """{bone: part} along a leg path. Without ``up`` yet, the leg's own drop direction (hip
    to the lowest point) stands in for down."""
    pts = _joints(tree, path)
    if up is None:
        down = unit(max(pts, key=lambda p: float(np.linalg.norm(p - pts[0]))) - pts[0])
    else:
        down = -up
    depth = [float((p - pts[0]) @ down) for p in pts]
    drop = max(depth)
    out = {}
    k = 0
    # A pelvis bone: a first bone from the pelvis to the hip joint (CMU's LHipJoint,
    # MPFB's pelvis.L), short next to the rest of the leg and not in line with the next
    # bone (a twist bone splitting the thigh is in line with it).
    if len(path) >= 3:
        first = pts[1] - pts[0]
        second = pts[2] - pts[1]
        rest = sum(float(np.linalg.norm(pts[j + 1] - pts[j])) for j in range(1, len(path)))
        short = np.linalg.norm(first) < 0.35 * rest
        if short and unit(first) @ unit(second) < np.cos(np.radians(20.0)):
            out[path[0]] = "hip_bone"
            k = 1
    foot = next((j for j in range(k + 1, len(path)) if depth[j] >= (1.0 - FOOT_ZONE) * drop), None)
    run = path[k:foot] if foot is not None else path[k:]
    if run:
        lengths = np.array([np.linalg.norm(pts[j + 1] - pts[j]) for j in range(k, k + len(run))])
        cum = np.cumsum(lengths)
        if len(run) == 1:
            out[run[0]] = "thigh"
        else:
            # The knee: the inner joint nearest THIGH_SHARE of the hip-to-ankle length.
            target = THIGH_SHARE * cum[-1]
            knee = int(np.argmin(np.abs(cum[:-1] - target))) + 1
            for j, b in enumerate(run):
                out[b] = "thigh" if j < knee else "shank"
    if foot is not None:
        out[path[foot]] = "foot"
        for b in path[foot + 1 :]:
            out[b] = "toes"
    return out


def _forward(tree, leg_parts, up, bones, leg_roots, pelvis):
    """Facing: where the feet point (heel to toes), horizontal; else from names; else -Y."""
    dirs = []
    for lp in leg_parts:
        feet = [i for i, p in lp.items() if p == "foot"]
        toes = [i for i, p in lp.items() if p == "toes"]
        if feet:
            end = tree.tail[toes[-1]] if toes else tree.tail[feet[0]]
            d = end - tree.head[feet[0]]
            d = d - up * (d @ up)
            if np.linalg.norm(d) > 1e-6:
                dirs.append(unit(d))
    if dirs:
        f = unit(np.sum(dirs, axis=0))
        if f.any():
            return f, ""
    # Names: a limb named left lies on the figure's left.
    sides = []
    for u in leg_roots:
        s = parse(bones[u].name).side
        if s:
            off = tree.head[u] - tree.head[pelvis]
            sides.append(off if s == "L" else -off)
    if sides:
        left = np.sum(sides, axis=0)
        left = unit(left - up * (left @ up))
        if left.any():
            return unit(np.cross(left, up)), "facing read from the bone names (no feet)"
    f = np.array([0.0, -1.0, 0.0])
    f = unit(f - up * (f @ up))
    return f, "facing unknown (no feet, no side names): Blender's front (-Y) assumed"


def _side(tree, path, centre, left):
    p = tree.head[path[0]] if len(path) < 2 else tree.head[path[1]]
    return "L" if (p - centre) @ left >= 0.0 else "R"


def _read_arm(tree, path, up) -> dict:
    """{bone: part}: clavicle bones, upper arm, forearm, hand, fingers.

    The hand is the first bone where fingers branch off; without fingers the last bone may
    be the hand. Clavicle, elbow and (without fingers) hand are chosen together by how well
    the pieces fit de Leva's proportions."""
    pts = _joints(tree, path)
    seg = [float(np.linalg.norm(pts[j + 1] - pts[j])) for j in range(len(path))]
    hand = None
    for j, i in enumerate(path[2:], start=2):
        kids = [y for y in tree.nbrs[i] if y != path[j - 1] and not _twist(tree, i, y)]
        if len(kids) >= 2:
            hand = j
            break
    hands = [hand] if hand is not None else list(range(2, len(path) + 1))
    best = None
    for h in hands:
        m = h
        if m < 1:
            continue
        for s in range(0, max(m - 1, 1)):
            for e in range(s + 1, m) if m >= 2 else [m]:
                ua, fa = sum(seg[s:e]), sum(seg[e:m])
                if m >= 2 and (ua <= 0 or fa <= 0):
                    continue
                cost = abs(np.log(fa / ua / FOREARM_TO_UPPER_ARM)) if m >= 2 else 1.0
                if s > 0:
                    cost += 0.5 * abs(np.log(sum(seg[:s]) / ua / CLAVICLE_TO_UPPER_ARM))
                else:
                    cost += 0.3
                if hand is None:
                    if h < len(path):
                        cost += 0.5 * abs(
                            np.log(max(seg[h], 1e-9) / max(fa, 1e-9) / HAND_TO_FOREARM)
                        )
                    else:
                        cost += 0.4
                if best is None or cost < best[0]:
                    best = (cost, s, e, h)
    out = {}
    if best is None:
        return out
    _, s, e, h = best
    for j, b in enumerate(path[:h]):
        out[b] = "clavicle" if j < s else ("upper_arm" if j < e else "forearm")
    if h < len(path):
        out[path[h]] = "hand"
        for b in path[h + 1 :]:
            out[b] = "finger"
    return out


def _twist(tree, parent, child) -> bool:
    """A twist bone: a leaf lying along its parent (Unreal's upperarm_twist_01_l); a bone
    along its parent that goes on (CMU's LeftFingerBase under a zero-length hand) is not."""
    leaf = all(y == parent for y in tree.nbrs[child])
    return tree.along(parent, child) and (leaf or "twist" in tree.bones[child].name.lower())


def _is_end_helper(name) -> bool:
    key = parse(name).key
    return key.endswith("end") or key.endswith("top") or key.endswith("nub")


def _read_head(tree, path, up) -> dict:
    """Neck bones, then the head: along the branch up to where it fans out (a face), the
    bone whose tail is highest, end helpers aside."""
    cut = len(path)
    for j, i in enumerate(path):
        if len([y for y in tree.nbrs[i] if y != (path[j - 1] if j else None)]) >= 3:
            cut = j + 1
            break
    cand = [i for i in path[:cut] if not _is_end_helper(tree.bones[i].name)] or path[:1]
    head = max(cand, key=lambda i: float(tree.tail[i] @ up))
    k = path.index(head)
    out = {b: "neck" for b in path[:k]}
    out[head] = "head"
    return out


def _auxiliary_parts(parts):
    """Parts whose mass de Leva counts in another segment (pelvis bones and clavicles in the
    trunk, neck in the head, fingers in the hand, toes in the foot)."""
    for p in parts:
        if p.part in ("hip_bone", "clavicle", "neck", "finger", "toes", "face"):
            p.role = "auxiliary"


def _spread(bones, tree, parts):
    """Bones off the main paths belong to the nearest mapped ancestor's segment; control
    bones of a rig read from its deforming bones are helpers."""
    members = set(tree.members)
    for i, b in enumerate(bones):
        if parts[i].part is not None:
            continue
        j = b.parent
        while j >= 0 and parts[j].part is None:
            j = bones[j].parent
        if i not in members:
            if parts[i].role != "helper":
                parts[i].role = "helper"
                parts[i].note = "not a deforming bone"
            continue
        if j >= 0:
            src = parts[j]
            part = {"hand": "finger", "foot": "toes", "head": "face"}.get(src.part, src.part)
            parts[i] = BonePart(part, src.side, "auxiliary", f"under {bones[j].name}", True)
        else:
            parts[i].note = "outside the body (no mapped ancestor)"


def _name_check(bones, parts, notes):
    """Names that contradict the geometry are reported (geometry wins)."""
    for b, p in zip(bones, parts, strict=True):
        s = parse(b.name).side
        if p.side and s and s != p.side and p.role == "primary":
            notes.append(f"{b.name}: named {s} but lies on the figure's {p.side} side")
