"""The analysis reports, complete or absent: fatigue.csv, summary.json, fatigue.png (the
bake's, core/reports.py), contacts.csv, and optionally review.mp4.

Everything is written into a temporary folder next to ``out`` and moved into place at the
end; a failure removes the temporary folder and leaves ``out`` as it was.
"""

import csv
import io
import json
import os
import shutil
import tempfile

import numpy as np

from .core import reports


class ReportError(ValueError):
    """The reports could not be written (the message names the folder)."""


def _summary(job, info) -> dict:
    rec = job.record()
    out = reports.summary(rec)
    out["clip"] = info.as_dict() if info is not None else {}
    out["contacts"] = job.contacts_summary()
    out["flight_frames"] = out["contacts"]["flight_frames"]
    return rec, out


def write_fatigue_csv(rec, path: str) -> None:
    """reports.write_csv's file, byte for byte (tested), ~5x faster: one %-format per
    frame over all its half-joints (a 3,600-frame clip of 186 half-joints is 670,000 rows;
    one format call per frame moves the loop into C)."""
    labels = []
    for bone, dof, side in rec.half_joints:  # quoted as csv quotes them
        buf = io.StringIO()
        csv.writer(buf).writerow([bone, dof, side])
        labels.append(buf.getvalue()[:-2].replace("%", "%%") + ",")
    a = rec.arrays
    stack = np.stack(
        [a["torque"], a["strength"], a["normalized_torque"], a["mht"], a["fatigue"]], axis=2
    )
    parts = [lab + "%.9g,%.9g,%.9g,%.9g,%.9g\r\n" for lab in labels]
    with open(path, "w", newline="") as fh:
        fh.write(",".join(reports.CSV_COLUMNS) + "\r\n")
        for i, frame in enumerate(rec.frames):
            pre = f"{frame},{rec.time_s[i]:.6g},"  # digits, '.', 'e', '-': no '%'
            fh.write((pre + pre.join(parts)) % tuple(stack[i].ravel().tolist()))


def write_into(job, info, folder: str) -> list:
    rec, summ = _summary(job, info)
    paths = []
    p = os.path.join(folder, "fatigue.csv")
    write_fatigue_csv(rec, p)
    paths.append(p)
    p = os.path.join(folder, "summary.json")
    with open(p, "w") as fh:
        json.dump(summ, fh, indent=2)
        fh.write("\n")
    paths.append(p)
    p = os.path.join(folder, "fatigue.png")
    reports.write_png(rec, p)
    paths.append(p)
    p = os.path.join(folder, "contacts.csv")
    with open(p, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(job.contact_columns)
        w.writerows(job.contacts_rows())
    paths.append(p)
    return paths


def write_reports(job, info, out: str, video=None) -> list:
    """Writes every report into ``out`` at once; returns the final paths."""
    out = os.path.abspath(out)
    parent = os.path.dirname(out)
    if os.path.exists(out) and not os.path.isdir(out):
        raise ReportError(f"{out} exists and is not a folder")
    try:
        os.makedirs(parent, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=f".{os.path.basename(out)}.tmp-", dir=parent)
    except OSError as exc:
        raise ReportError(
            f"cannot write the reports next to {out}: {exc.strerror or exc}"
        ) from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp's 0700 is for the temporary name only
        names = [os.path.basename(p) for p in write_into(job, info, tmp)]
        if video:
            from . import analysis_video

            mp4 = analysis_video.render(job, tmp, video)
            names += [os.path.basename(mp4), "review.png"]
        old = None
        if os.path.isdir(out):
            old = tempfile.mkdtemp(prefix=f".{os.path.basename(out)}.old-", dir=parent)
            os.rename(out, os.path.join(old, "previous"))
        os.rename(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ReportError(f"cannot write the reports into {out}: {exc}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [os.path.join(out, n) for n in names]
