"""What the user is told about a rig's body map: the sidebar, the CLI and the bake report
say the same lines (bpy-free)."""

MAX_NAMES = 8  # bone names listed in one line before "... and N more"


def _names(names) -> str:
    names = list(names)
    shown = ", ".join(names[:MAX_NAMES])
    return shown + (f" ... and {len(names) - MAX_NAMES} more" if len(names) > MAX_NAMES else "")


def lines(rig) -> list:
    """Messages about ``rig`` (a RigModel): not a humanoid, segments missing, bones without
    a segment; empty for a whole humanoid with every bone mapped."""
    out = []
    if not rig.humanoid:
        out.append(
            f"armature {rig.armature!r} is not a whole humanoid (no pelvis with two legs and "
            f"chest with two arms found by structure): body parts read from the bone names, "
            f"masses per bone (de Leva's where a name says the segment)"
        )
    if rig.missing_segments:
        out.append(f"no bone carries: {_names(rig.missing_segments)} (their mass is left out)")
    if rig.unmapped:
        out.append(
            f"{len(rig.unmapped)} bone(s) carry no segment and no mass: {_names(rig.unmapped)} "
            f"(give them a mass per bone, or a segment in the Body Map panel)"
        )
    return out


def summary(rig) -> dict:
    """The body map's part of a report (summary.json)."""
    return {
        "humanoid": bool(rig.humanoid),
        "missing_segments": list(rig.missing_segments),
        "body_notes": list(rig.body_notes),
        "messages": lines(rig),
    }
