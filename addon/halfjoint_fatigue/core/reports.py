"""Bake reports: fatigue.csv, summary.json and fatigue.png (bpy-free), written atomically.

Input is a ``BakeRecord``: per frame and half-joint arrays as the native step returns them,
plus labels. The CSV has one row per frame and half-joint, the columns fixed (docs/ADDON.md).

Reports are complete or absent: ``write_reports`` (any command's files: bake, analyze,
render) writes into a temporary folder next to the output folder and moves the files into
place only when every one is complete, so a failure or a Ctrl-C midway leaves the folder as
it was. ``check_out_dir`` is the check before computing: the folder can be created and
written, and holds no earlier reports unless the caller was told to overwrite them
(``--force``). numpy is optional at import: the command-line launchers import this module
for those checks under any Python.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field

try:  # the launchers may run under a Python without numpy: they only check folders
    import numpy as np
except ImportError:  # pragma: no cover - the report writers need it and say so
    np = None

REPORT_NAMES = ("fatigue.csv", "summary.json", "fatigue.png")
TMP_PREFIX = ".halfjoint-tmp-"  # temporary folders of unfinished reports start with this


class ReportError(Exception):
    """A report folder that cannot be used (one line, names the folder and why)."""


CSV_COLUMNS = [
    "frame",
    "time_s",
    "bone",
    "dof",
    "side",
    "torque_nm",
    "strength_nm",
    "normalized_torque",
    "mht_s",
    "fatigue",
]


@dataclass
class BakeRecord:
    frames: list  # animation frame numbers
    time_s: np.ndarray  # (n_frames,) simulated time at the end of each frame's step
    half_joints: list  # [(bone, dof_label, side)] side "+" / "-", h = 2d (+), 2d+1 (-)
    arrays: dict  # name -> (n_frames, n_half_joints) or (n_frames, n_dofs)
    tasks: list = field(default_factory=list)  # task names
    task_errors: np.ndarray | None = None  # (n_frames, n_tasks)
    settings: dict = field(default_factory=dict)


def write_csv(rec: BakeRecord, path: str) -> None:
    a = rec.arrays
    cols = [a["torque"], a["strength"], a["normalized_torque"], a["mht"], a["fatigue"]]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for i, frame in enumerate(rec.frames):
            t = f"{rec.time_s[i]:.6g}"
            for h, (bone, dof, side) in enumerate(rec.half_joints):
                w.writerow(
                    [frame, t, bone, dof, side, *(f"{c[i, h]:.9g}" for c in cols)],
                )


def summary(rec: BakeRecord) -> dict:
    fatigue = rec.arrays["fatigue"]
    exhausted = rec.arrays.get("exhausted")
    hjs = []
    for h, (bone, dof, side) in enumerate(rec.half_joints):
        f = fatigue[:, h]
        hit = np.nonzero(exhausted[:, h] > 0.5 if exhausted is not None else f >= 1.0)[0]
        hjs.append(
            {
                "bone": bone,
                "dof": dof,
                "side": side,
                "peak_fatigue": float(f.max()) if len(f) else 0.0,
                "final_fatigue": float(f[-1]) if len(f) else 0.0,
                "peak_normalized_torque": float(rec.arrays["normalized_torque"][:, h].max())
                if len(f)
                else 0.0,
                "time_to_exhaustion_s": float(rec.time_s[hit[0]]) if len(hit) else None,
            }
        )
    tasks = []
    for k, name in enumerate(rec.tasks):
        err = rec.task_errors[-1, k] if rec.task_errors is not None and len(rec.frames) else None
        tasks.append({"task": name, "final_error": None if err is None else float(err)})
    return {
        "frames": [rec.frames[0], rec.frames[-1]] if rec.frames else [],
        "n_frames": len(rec.frames),
        "simulated_time_s": float(rec.time_s[-1]) if len(rec.frames) else 0.0,
        "half_joints": hjs,
        "tasks": tasks,
        "tipping_frames": tipping_frames(rec),
        "settings": rec.settings,
        "module_version": module_version(),
    }


def module_version():
    """The version of the compiled module that computed the record (None: not imported)."""
    return getattr(sys.modules.get("halfjoint"), "__version__", None)


def tipping_frames(rec: BakeRecord) -> list:
    """Frames whose two-foot split point lies beyond a foot (MODEL.md 2: the pose would tip
    over; the torques are those of the clamped split), with the unclamped t."""
    import numpy as np

    tipping = rec.arrays.get("tipping")
    if tipping is None:
        return []
    import numpy as np  # here, not at the top: the launchers import this module without numpy

    t = rec.arrays.get("support_t_unclamped")
    return [
        {"frame": rec.frames[i], "t_unclamped": None if t is None else float(t[i])}
        for i in np.nonzero(np.asarray(tipping) > 0.5)[0]
    ]


def write_json(rec: BakeRecord, path: str) -> None:
    with open(path, "w") as fh:
        json.dump(summary(rec), fh, indent=2)
        fh.write("\n")


def write_png(rec: BakeRecord, path: str, top: int = 6) -> None:
    """Fatigue curves of the ``top`` most fatigued half-joints (matplotlib, Agg)."""
    try:
        import matplotlib
    except ImportError:  # e.g. Debian 13's Blender chroot: a plain plot, no labels
        _write_png_plain(rec, path, top)
        return

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fatigue = rec.arrays["fatigue"]
    order = np.argsort(-fatigue.max(axis=0))[:top] if fatigue.size else []
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    for h in order:
        bone, dof, side = rec.half_joints[h]
        ax.plot(rec.time_s, fatigue[:, h], label=f"{bone} {dof}{side}")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("fatigue f")
    ax.set_ylim(0.0, 1.05)
    ax.set_title("Most fatigued half-joints")
    if len(order):
        ax.legend(loc="upper left", fontsize="small")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_all(rec: BakeRecord, out_dir: str, force: bool = True) -> dict:
    """The bake's three reports into ``out_dir``, atomically: {"csv"|"json"|"png": path}.

    ``force=False`` refuses to replace earlier reports (the CLI without ``--force``); the
    add-on's export operator overwrites, as a file-save dialog does.
    """
    written = write_reports(
        out_dir,
        {
            "fatigue.csv": lambda p: write_csv(rec, p),
            "summary.json": lambda p: write_json(rec, p),
            "fatigue.png": lambda p: write_png(rec, p),
        },
        force=force,
    )
    return dict(zip(("csv", "json", "png"), (written[n] for n in REPORT_NAMES), strict=True))


def _existing_ancestor(path: str) -> str:
    p = path
    while not os.path.exists(p):
        parent = os.path.dirname(p)
        if parent == p:
            break
        p = parent
    return p


def check_out_dir(out_dir: str, names=REPORT_NAMES, force: bool = False) -> None:
    """Raises ReportError unless ``out_dir`` can receive ``names``: checked by really making
    (and removing) a folder where the temporary one will go (``os.access`` says yes to root
    on a read-only place), and refusing earlier reports of those names unless ``force``."""
    if not out_dir:
        raise ReportError("the output folder is empty ('')")
    out_dir = os.path.abspath(out_dir)
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise ReportError(f"{out_dir} exists and is not a folder")
    if os.path.isdir(out_dir):
        there = [n for n in names if os.path.lexists(os.path.join(out_dir, n))]
        if there and not force:
            raise ReportError(
                f"{out_dir} already holds {', '.join(there)}: pass --force to overwrite them"
            )
        probe_in = out_dir
    else:
        probe_in = _existing_ancestor(out_dir)
        if not os.path.isdir(probe_in):
            raise ReportError(f"cannot create {out_dir}: {probe_in} is not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=TMP_PREFIX, dir=probe_in))
    except OSError as exc:
        raise ReportError(f"cannot write in {probe_in}: {exc.strerror or exc}") from None


def write_reports(out_dir: str, writers: dict, force: bool = False) -> dict:
    """Writes ``{file name: writer(path)}`` into ``out_dir`` atomically; {name: final path}.

    The files are written into a temporary folder on the same file system (inside
    ``out_dir`` when it exists, else next to it) and moved into place when all are done:
    a new folder is renamed into place whole; into an existing one each file is moved with
    ``os.replace``. Any failure, a Ctrl-C included, removes the temporary folder and leaves
    ``out_dir`` as it was.
    """
    check_out_dir(out_dir, tuple(writers), force)
    out_dir = os.path.abspath(out_dir)
    exists = os.path.isdir(out_dir)
    if not exists:
        os.makedirs(os.path.dirname(out_dir), exist_ok=True)
    base = out_dir if exists else os.path.dirname(out_dir)
    tmp = tempfile.mkdtemp(prefix=TMP_PREFIX + ("" if exists else os.path.basename(out_dir)),
                           dir=base)  # fmt: skip
    try:
        for name, write in writers.items():
            write(os.path.join(tmp, name))
        if not exists:
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; a folder as mkdir would
            os.rename(tmp, out_dir)
            tmp = None
        else:
            for name in writers:
                os.replace(os.path.join(tmp, name), os.path.join(out_dir, name))
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return {name: os.path.join(out_dir, name) for name in writers}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_COLOURS = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
]


def _write_png_plain(rec: BakeRecord, path: str, top: int, w: int = 640, h: int = 360) -> None:
    """Curves without matplotlib: white canvas, frame, one coloured line per half-joint."""
    import struct
    import zlib

    img = np.full((h, w, 3), 255, dtype=np.uint8)
    x0, x1, y0, y1 = 40, w - 10, h - 30, 10
    img[y1:y0, x0] = img[y1:y0, x1] = 0
    img[y0, x0:x1] = img[y1, x0:x1] = 0
    fatigue = rec.arrays["fatigue"]
    t = np.asarray(rec.time_s, dtype=float)
    if fatigue.size and len(t) > 1:
        span = (t[-1] - t[0]) or 1.0
        for k, hj in enumerate(np.argsort(-fatigue.max(axis=0))[:top]):
            xs = x0 + (t - t[0]) / span * (x1 - x0)
            ys = y0 - np.clip(fatigue[:, hj], 0, 1) * (y0 - y1)
            dense = np.linspace(0, len(t) - 1, 4 * w)
            px = np.interp(dense, np.arange(len(t)), xs).astype(int)
            py = np.interp(dense, np.arange(len(t)), ys).astype(int)
            img[np.clip(py, 0, h - 1), np.clip(px, 0, w - 1)] = _COLOURS[k % len(_COLOURS)]
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    with open(path, "wb") as fh:
        fh.write(b"\x89PNG\r\n\x1a\n")
        fh.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        fh.write(chunk(b"IDAT", zlib.compress(raw, 6)))
        fh.write(chunk(b"IEND", b""))
