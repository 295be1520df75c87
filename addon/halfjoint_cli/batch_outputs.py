"""Which bytes of a shot's outputs are the same wherever and whenever it ran.

Measured on this machine (docs/BATCH.md "Byte-identical outputs"): fatigue.csv,
contacts.csv, fatigue.png (matplotlib's PNG carries only a "Software" text chunk, no date)
and shot.json (no sizes or hashes: those are in logs/NAME.run.json) are identical byte for byte between runs, processes and workers. summary.json
is too, except the values that are wall-clock measurements of the run itself: those are the
keys below, and the comparison replaces their values (only those) by a fixed mark before
comparing the bytes. Nothing else is exempt: a path, a date or a float that differs fails.
"""

import json
import os

# summary.json keys whose values are wall-clock timings of the run (seconds measured).
TIMING_KEYS = ("timings_s",)
MARK = "<wall-clock timing>"


def _mask(doc):
    if isinstance(doc, dict):
        return {k: (MARK if k in TIMING_KEYS else _mask(v)) for k, v in doc.items()}
    if isinstance(doc, list):
        return [_mask(v) for v in doc]
    return doc


def comparable_bytes(path: str) -> bytes:
    """The file's bytes, with summary.json's timing values masked (its layout kept: the
    file is re-serialised as the reports write it, indent 2, and must round-trip)."""
    with open(path, "rb") as fh:
        raw = fh.read()
    if os.path.basename(path) != "summary.json":
        return raw
    doc = json.loads(raw)
    if (json.dumps(doc, indent=2) + "\n").encode() != raw:
        return raw  # not in the writers' layout: compared as it is
    return (json.dumps(_mask(doc), indent=2) + "\n").encode()


def shot_files(folder: str) -> dict:
    """{relative path: comparable bytes} of every file in a shot folder."""
    out = {}
    for base, _dirs, files in os.walk(folder):
        for f in files:
            p = os.path.join(base, f)
            out[os.path.relpath(p, folder)] = comparable_bytes(p)
    return out
