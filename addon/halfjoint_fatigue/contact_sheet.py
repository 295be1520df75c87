"""A review contact sheet: a few frames of a shot and its fatigue plot in one PNG (bpy-free).

``pick_frames`` chooses the frames worth a look: where the most fatigued half-joint peaks
and where the fatigue changes fastest (the sum over half-joints of |df/dt|), kept apart so
the sheet does not show one moment six times. ``compose`` lays them out in a grid over the
plot of the most fatigued half-joints with a cursor at each chosen frame (matplotlib when
Blender's Python has it; otherwise a plain numpy plot without text, as core/reports.py).
"""

import numpy as np

TOP = 6  # curves in the plot


def pick_frames(frames, values, count=6):
    """``count`` frames of ``frames`` (n,) given the fatigue ``values`` (n, k), in time order.

    The peak of the most fatigued half-joint first, then the frames of fastest change,
    each at least span / (2 count) from the others; the rest evenly spaced.
    """
    frames = np.asarray(frames)
    n = len(frames)
    count = max(1, min(count, n))
    if n == 0:
        return []
    worst = values.max(axis=1) if values.size else np.zeros(n)
    change = np.zeros(n)
    if n > 1 and values.size:
        change[1:] = np.abs(np.diff(values, axis=0)).sum(axis=1)
    gap = max(1, (n - 1) // (2 * count))
    chosen = [int(np.argmax(worst))]
    for i in np.argsort(-change, kind="stable"):
        if len(chosen) >= count:
            break
        if change[i] > 0 and all(abs(int(i) - c) >= gap for c in chosen):
            chosen.append(int(i))
    for i in np.linspace(0, n - 1, count + 2).astype(int)[1:-1]:
        if len(chosen) >= count:
            break
        if all(abs(int(i) - c) >= gap for c in chosen):
            chosen.append(int(i))
    return sorted(int(frames[i]) for i in chosen)


def _top_columns(values, top=TOP):
    return list(np.argsort(-values.max(axis=0), kind="stable")[:top]) if values.size else []


def compose(path, images, picked, frames, times, values, names, title=""):
    """Writes the sheet: ``images`` (one (h, w, 3) float array per picked frame, top row
    first), ``frames``/``times`` (n,), ``values`` (n, k) fatigue, ``names`` (k,) in words."""
    try:
        import matplotlib
    except ImportError:
        return _compose_plain(path, images, picked, frames, values)
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = 3 if len(images) > 4 else 2
    rows = -(-len(images) // cols)
    h, w = images[0].shape[:2]
    fig_w = 13.0
    img_h = fig_w / cols * h / w
    fig = plt.figure(figsize=(fig_w, rows * img_h + 3.6), dpi=110, facecolor="white")
    grid = fig.add_gridspec(rows + 1, cols, height_ratios=[img_h] * rows + [3.2])
    frame_list = list(frames)
    for i, (img, f) in enumerate(zip(images, picked, strict=True)):
        ax = fig.add_subplot(grid[i // cols, i % cols])
        ax.imshow(np.clip(img, 0, 1))
        t = times[frame_list.index(f)] if f in frame_list else float("nan")
        ax.set_title(f"frame {f}  t = {t:.1f} s", fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[rows, :])
    for j in _top_columns(values):
        ax.plot(times, 100.0 * values[:, j], label=names[j])
    for f in picked:
        if f in frame_list:
            ax.axvline(times[frame_list.index(f)], color="0.4", lw=0.8, ls="--")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("fatigue (%)")
    ax.set_ylim(0, 105)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small", ncol=2)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _compose_plain(path, images, picked, frames, values):
    """Without matplotlib: the frames in a grid and the curves as pixels (no text)."""
    from . import image_io

    cols = 3 if len(images) > 4 else 2
    rows = -(-len(images) // cols)
    h, w = images[0].shape[:2]
    plot_h = h
    sheet = np.ones((rows * h + plot_h, cols * w, 3), dtype=np.float32)
    for i, img in enumerate(images):
        r, c = divmod(i, cols)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = img[:, :, :3]
    plot = sheet[rows * h :]
    n = len(frames)
    xs = np.linspace(0, plot.shape[1] - 1, n).astype(int)
    for j in _top_columns(values):
        ys = ((1.0 - values[:, j]) * (plot_h - 1)).astype(int)
        plot[ys, xs] = (0.8, 0.2, 0.1)
    for f in picked:
        if f in list(frames):
            plot[:, xs[list(frames).index(f)]] = (0.5, 0.5, 0.5)
    image_io.write_png(path, sheet)
    return path
