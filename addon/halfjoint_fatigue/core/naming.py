"""Bone-name normalization shared by the anthropometry and strength mappings.

Rigs name the same bone many ways: Rigify metarig (``upper_arm.L``), generated Rigify
(``DEF-upper_arm.L.001``, ``ORG-...``), Mixamo (``mixamorig:LeftForeArm``) and the common
``_l/_r`` and ``Left/Right`` styles. ``parse`` reduces a name to a lowercase key without
separators, a side and the rig-layer prefix, so one keyword table serves all of them.
"""

import re
from dataclasses import dataclass

_PREFIX = re.compile(r"^(mixamorig\d*:|(?P<layer>DEF|ORG|MCH)[-_.])", re.IGNORECASE)
# Side at the end, optionally followed by a Blender duplicate/segment number (.001).
_SIDE_SUFFIX = re.compile(r"[._\s-](?P<side>[LRlr])(?P<num>[._]\d+)?$")
_SIDE_WORD = re.compile(r"(?P<side>left|right)", re.IGNORECASE)
_SIDE_PREFIX = re.compile(r"^(?P<side>[LRlr])[._]")
_NUMBER = re.compile(r"(?P<num>\d+)$")


@dataclass(frozen=True)
class ParsedName:
    key: str  # lowercase, no separators, no side, no trailing number: "upperarm"
    side: str | None  # "L", "R" or None
    index: int | None  # trailing number ("spine.003" -> 3), None when absent
    layer: str  # "DEF", "ORG", "MCH" or "" (metarig / plain rigs)


def parse(name: str) -> ParsedName:
    layer = ""
    m = _PREFIX.match(name)
    if m:
        layer = (m.group("layer") or "").upper()
        name = name[m.end() :]
    side = None
    m = _SIDE_SUFFIX.search(name)
    if m:
        side = m.group("side").upper()
        name = name[: m.start()] + (m.group("num") or "")
    else:
        m = _SIDE_PREFIX.match(name)
        if m:
            side = m.group("side").upper()
            name = name[m.end() :]
        else:
            m = _SIDE_WORD.search(name)
            if m:
                side = "L" if m.group("side").lower() == "left" else "R"
                name = name[: m.start()] + name[m.end() :]
    key = re.sub(r"[._\s:-]", "", name).lower()
    index = None
    m = _NUMBER.search(key)
    if m:
        index = int(m.group("num"))
        key = key[: m.start()]
    return ParsedName(key=key, side=side, index=index, layer=layer)
