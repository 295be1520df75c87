"""The body map's data: parts, rest bones, the map and its frame (bpy-free).

``body_map`` fills a ``BodyMap`` from the structure, ``body_map_names`` from the bone names
(rigs that are not whole humanoids), ``body_map_overrides`` applies the map stored on an
armature; ``anthropometry`` puts de Leva's masses over it.
"""

from dataclasses import dataclass, field

import numpy as np

# part -> (mass segment, the joint a rotation of the bone turns)
PARTS = {
    "pelvis": ("trunk", "root"),
    "spine": ("trunk", "trunk"),
    "hip_bone": ("trunk", "pelvis"),  # pelvis to hip joint (LHipJoint, pelvis.L)
    "neck": ("head", "neck"),
    "head": ("head", "neck"),
    "face": ("head", "face"),  # jaw, eyes, face bones under the head
    "clavicle": ("trunk", "clavicle"),
    "upper_arm": ("upper_arm", "shoulder"),
    "forearm": ("forearm", "elbow"),
    "hand": ("hand", "wrist"),
    "finger": ("hand", "finger"),
    "thigh": ("thigh", "hip"),
    "shank": ("shank", "knee"),
    "foot": ("foot", "ankle"),
    "toes": ("foot", "toe"),
}
PRIMARY_PARTS = (
    "pelvis",
    "spine",
    "head",
    "upper_arm",
    "forearm",
    "hand",
    "thigh",
    "shank",
    "foot",
)
LIMB_PARTS = ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")


@dataclass
class RestBone:
    name: str
    parent: int  # index of an earlier bone, -1 for a root
    head: tuple  # rest, armature space, metres
    tail: tuple
    deform: bool = True


@dataclass
class BonePart:
    part: str | None = None  # a key of PARTS, None: not part of the body
    side: str | None = None  # "L", "R" or None
    role: str = "unmapped"  # primary | auxiliary | helper | unmapped
    note: str = ""
    attached: bool = False  # hangs from a segment off its main path (twist bone, breast, face)

    @property
    def segment(self):
        return PARTS[self.part][0] if self.part else None

    @property
    def joint(self):
        return PARTS[self.part][1] if self.part else None


@dataclass
class BodyFrame:
    up: np.ndarray
    forward: np.ndarray
    left: np.ndarray


@dataclass
class BodyMap:
    bones: list  # BonePart per input bone
    frame: BodyFrame
    humanoid: bool
    missing: list = field(default_factory=list)  # "thigh.L", ...: no bone carries it
    notes: list = field(default_factory=list)  # what was uncertain, and why
    spine: list = field(default_factory=list)  # bone indices, pelvis first

    def summary(self) -> dict:
        """{"thigh.L": [bone indices], ...} for the primary parts found."""
        out = {}
        for i, b in enumerate(self.bones):
            if b.role == "primary" and b.part in PRIMARY_PARTS:
                out.setdefault(label(b.part, b.side), []).append(i)
        return out


def label(part, side):
    return f"{part}.{side}" if side else part


def unit(v):
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    return v / n if n > 1e-12 else np.zeros(3)


def missing_segments(bm) -> list:
    have = set(bm.summary())
    want = ["pelvis", "head"] + [f"{p}.{s}" for p in LIMB_PARTS for s in ("L", "R")]
    return [w for w in want if w not in have]
