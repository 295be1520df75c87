"""Bake reports: fatigue.csv, summary.json and fatigue.png (bpy-free).

Input is a ``BakeRecord``: per frame and half-joint arrays as the native step returns them,
plus labels. The CSV has one row per frame and half-joint, the columns fixed by issue 4.
"""

import csv
import json
import os
from dataclasses import dataclass, field

import numpy as np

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
    }


def tipping_frames(rec: BakeRecord) -> list:
    """Frames whose two-foot split point lies beyond a foot (MODEL.md 2: the pose would tip
    over; the torques are those of the clamped split), with the unclamped t."""
    tipping = rec.arrays.get("tipping")
    if tipping is None:
        return []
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


def write_all(rec: BakeRecord, out_dir: str) -> dict:
    os.makedirs(out_dir, exist_ok=True)
    paths = {
        "csv": os.path.join(out_dir, "fatigue.csv"),
        "json": os.path.join(out_dir, "summary.json"),
        "png": os.path.join(out_dir, "fatigue.png"),
    }
    write_csv(rec, paths["csv"])
    write_json(rec, paths["json"])
    write_png(rec, paths["png"])
    return paths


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
