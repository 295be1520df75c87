#!/usr/bin/env python3
"""The paper's arm case study (Rodriguez, Boulic & Meziat, section 5), rerunnable.

A 2-dof sagittal arm (shoulder and elbow flexion/extension; 50th-percentile male de Leva
segments of a 73 kg body, shared/data/anthropometry.md) holds a load in the hand while a
one-dimensional reach task keeps the hand at a fixed height, which leaves one degree of
redundancy. Strengths: Chaffin's shoulder and Tsunoda's elbow (the project's strength table).
The same hold is simulated with the fatigue guards of MODEL.md 5.2 off and on.

    /usr/bin/python3 scripts/arm_case_study.py --out DIR

writes DIR/arm_guards_off.csv, DIR/arm_guards_on.csv and DIR/arm_case_study.png.
docs/ARM_CASE_STUDY.md describes the setup and the result.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)

try:
    import halfjoint  # noqa: F401
except ImportError:  # the module built in the repository
    for build in ("build/python", "build-ik/python"):
        path = os.path.join(REPO, build)
        if os.path.isdir(path) and path not in sys.path:
            sys.path.insert(0, path)
            try:
                import halfjoint  # noqa: F401

                break
            except ImportError:
                sys.path.remove(path)
import numpy as np  # noqa: E402

import halfjoint as hj  # noqa: E402

DEG = math.pi / 180.0
BODY_MASS = 73.0  # kg, de Leva's male reference subject
# de Leva 1996, male: mass % of body mass, CoM % from the proximal end, length (m).
UPPER_ARM = (2.71, 57.72, 0.2817)
FOREARM = (1.62, 45.74, 0.2689)
HAND = (0.61, 79.00, 0.0862)
HALF_JOINTS = ("shoulder_flexion", "shoulder_extension", "elbow_flexion", "elbow_extension")

# The setup used by docs/ARM_CASE_STUDY.md and tests/python/test_arm_case_study.py.
DEFAULTS = dict(
    load_kg=2.0,  # held in the hand
    hand_height=-0.25,  # m: the reach task, hand centre height relative to the shoulder
    start_deg=(60.0, 60.0),  # shoulder, elbow flexion at the start
    minutes=15.0,  # simulated holding time
    dt_sim=5.0,  # simulated seconds per frame (the guard relieves beta x per frame)
    fps=24.0,  # animation frames per second (the joint speed limit acts per frame)
)


def make_arm():
    """Skeleton with the arm hanging along -Z at rest; flexion about -X (forward is -Y)."""
    sk = hj.Skeleton()
    flex = (-1.0, 0.0, 0.0)  # positive angles flex forward: d+ = flexion, d- = extension
    l1, l2, l3 = UPPER_ARM[2], FOREARM[2], HAND[2]
    sk.add_bone(
        "upper_arm",
        -1,
        (0, 0, 0),
        (0, 0, -l1),
        [flex],
        limits=[(-60 * DEG, 180 * DEG)],
        mass=UPPER_ARM[0] / 100 * BODY_MASS,
        com=UPPER_ARM[1] / 100,
    )
    sk.add_bone(
        "forearm",
        0,
        (0, 0, -l1),
        (0, 0, -l1 - l2),
        [flex],
        limits=[(0.0, 150 * DEG)],
        mass=FOREARM[0] / 100 * BODY_MASS,
        com=FOREARM[1] / 100,
    )
    sk.add_bone(
        "hand",
        1,
        (0, 0, -l1 - l2),
        (0, 0, -l1 - l2 - l3),
        [],
        mass=HAND[0] / 100 * BODY_MASS,
        com=HAND[1] / 100,
    )
    return sk


def hand_point():
    """The hand's centre of mass in rest armature space: where the load and the task act."""
    l1, l2, l3 = UPPER_ARM[2], FOREARM[2], HAND[2]
    return (0.0, 0.0, -l1 - l2 - HAND[1] / 100 * l3)


def make_strength(sk):
    """Chaffin shoulder and Tsunoda elbow (shared/data/strength.md), 50th-percentile male."""
    st = hj.StrengthModel(sk)
    st.set_population(sex="male", percentile=50.0)
    for h, action in enumerate(HALF_JOINTS):
        st.assign(h, action)
    return st


def run(
    guards,
    load_kg=DEFAULTS["load_kg"],
    hand_height=DEFAULTS["hand_height"],
    start_deg=DEFAULTS["start_deg"],
    minutes=DEFAULTS["minutes"],
    dt_sim=DEFAULTS["dt_sim"],
    fps=DEFAULTS["fps"],
    **options,
):
    """Simulates the hold; returns a dict of per-frame numpy arrays."""
    sk = make_arm()
    options.setdefault("comfort", False)
    sim = hj.Simulation(sk, make_strength(sk), guards=guards, **options)
    p = hand_point()
    sim.set_loads(loads=[("hand", p, (0.0, 0.0, -9.81 * load_kg))])
    sim.set_angles(np.array(start_deg) * DEG)
    # One row: the hand's height. Its forward distance is free (the redundancy).
    reach = sim.add_position_task(
        "hand", p, 0, target=(0.0, 0.0, hand_height), axes=(False, False, True), tolerance=1e-3
    )
    # Reach the posture first (no time passes to speak of), then hold.
    for _ in range(int(2 * fps)):
        sim.step(1.0 / fps, 1e-6)
    frames = int(round(minutes * 60.0 / dt_sim))
    keys = ("angles", "torque", "strength", "normalized_torque", "fatigue")
    rec = {k: [] for k in keys}
    rec["time"], rec["reach_error"], rec["guards"] = [], [], []
    for _ in range(frames):
        out = sim.step(1.0 / fps, dt_sim)
        for k in keys:
            rec[k].append(out[k])
        rec["time"].append(out["time"])
        rec["reach_error"].append(out["task_errors"][reach])
        rec["guards"].append(len(out["active_guards"]))
    return {k: np.asarray(v) for k, v in rec.items()}


def hand_xy(angles):
    """(forward, up) positions of shoulder, elbow, wrist and hand tip for plotting."""
    q1, q2 = angles
    l1, l2, l3 = UPPER_ARM[2], FOREARM[2], HAND[2]
    # Flexion about -X from hanging: direction (forward, up) = (sin q, -cos q).
    d1 = np.array([math.sin(q1), -math.cos(q1)])
    d2 = np.array([math.sin(q1 + q2), -math.cos(q1 + q2)])
    pts = [np.zeros(2), l1 * d1, l1 * d1 + l2 * d2, l1 * d1 + (l2 + l3) * d2]
    return np.array(pts)


LIMITS = np.array([[-60.0, 180.0], [0.0, 150.0]]) * DEG


def feasible(r):
    """Frames where no dof sits at a joint limit. The guards outrank the reach task, so once
    the relief has pushed a dof onto its limit the reach can no longer be kept exactly."""
    a = r["angles"][:, :, None]
    return (np.abs(a - LIMITS[None]) > 1e-9).all(axis=(1, 2))


def summary(r):
    """Peak fatigue of the most fatigued half-joint and when it is first reached."""
    peaks = r["fatigue"].max(axis=0)
    h = int(np.argmax(peaks))
    i = int(np.argmax(r["fatigue"][:, h] >= peaks[h] - 1e-12))
    return dict(
        half_joint=HALF_JOINTS[h], peak=float(peaks[h]), time=float(r["time"][i]), peaks=peaks
    )


def write_csv(path, r):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        header = ["time_s", "shoulder_deg", "elbow_deg"]
        for name in HALF_JOINTS:
            header += [
                f"torque_{name}",
                f"strength_{name}",
                f"normalized_torque_{name}",
                f"fatigue_{name}",
            ]
        header += ["reach_error_m", "active_guards"]
        w.writerow(header)
        for i in range(len(r["time"])):
            row = [
                f"{r['time'][i]:.3f}",
                f"{r['angles'][i, 0] / DEG:.4f}",
                f"{r['angles'][i, 1] / DEG:.4f}",
            ]
            for h in range(4):
                row += [
                    f"{r['torque'][i, h]:.5f}",
                    f"{r['strength'][i, h]:.5f}",
                    f"{r['normalized_torque'][i, h]:.6f}",
                    f"{r['fatigue'][i, h]:.6f}",
                ]
            row += [f"{r['reach_error'][i]:.3e}", str(int(r["guards"][i]))]
            w.writerow(row)


def plot(path, off, on):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(12, 8.5))
    colours = ("tab:red", "tab:orange", "tab:blue", "tab:cyan")
    for k, (r, title) in enumerate(((off, "guards off"), (on, "guards on"))):
        a = ax[0, k]
        for h, name in enumerate(HALF_JOINTS):
            a.plot(r["time"] / 60, r["fatigue"][:, h], color=colours[h], label=name)
        s = summary(r)
        a.plot(
            [s["time"] / 60],
            [s["peak"]],
            "k*",
            ms=12,
            label=f"peak {s['peak']:.2f} at {s['time'] / 60:.1f} min",
        )
        a.axhline(0.6, color="grey", ls=":", lw=1, label="f_guard 0.6")
        a.set(
            title=f"Half-joint fatigue, {title}",
            xlabel="simulated time (min)",
            ylabel="fatigue level f",
            ylim=(-0.02, 1.05),
        )
        a.legend(fontsize=8, loc="upper left")
    a = ax[1, 0]
    for r, ls, title in ((off, "--", "off"), (on, "-", "on")):
        a.plot(r["time"] / 60, r["angles"][:, 0] / DEG, "k" + ls, label=f"shoulder, guards {title}")
        a.plot(r["time"] / 60, r["angles"][:, 1] / DEG, "m" + ls, label=f"elbow, guards {title}")
    a.set(title="Posture (flexion angles)", xlabel="simulated time (min)", ylabel="degrees")
    a.legend(fontsize=8)
    a = ax[1, 1]
    n = len(on["time"])
    for i, shade in zip(
        np.linspace(0, n - 1, 5).astype(int), np.linspace(0.25, 1.0, 5), strict=True
    ):
        for r, c in ((off, (0.6, 0.6, 0.6)), (on, (0.1, 0.3, 0.9))):
            pts = hand_xy(r["angles"][i])
            a.plot(pts[:, 0], pts[:, 1], "-o", color=c, alpha=shade, ms=3)
    a.axhline(DEFAULTS["hand_height"], color="green", ls=":", lw=1, label="reach task: hand height")
    a.plot([], [], color=(0.6, 0.6, 0.6), label="guards off")
    a.plot([], [], color=(0.1, 0.3, 0.9), label="guards on (darker = later)")
    a.set(
        title="Arm posture over the hold (sagittal plane)",
        xlabel="forward (m)",
        ylabel="up (m)",
        aspect="equal",
    )
    a.legend(fontsize=8, loc="lower left")
    fig.suptitle(
        f"Arm case study: {DEFAULTS['load_kg']:.0f} kg in the hand, hand height held, "
        "Chaffin shoulder / Tsunoda elbow strengths"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--minutes", type=float, default=DEFAULTS["minutes"])
    ap.add_argument("--dt", type=float, default=DEFAULTS["dt_sim"], help="simulated s per frame")
    ap.add_argument("--load", type=float, default=DEFAULTS["load_kg"], help="kg in the hand")
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    runs = {}
    for guards in (False, True):
        r = run(guards, load_kg=args.load, minutes=args.minutes, dt_sim=args.dt)
        name = "on" if guards else "off"
        write_csv(os.path.join(args.out, f"arm_guards_{name}.csv"), r)
        runs[name] = r
        s = summary(r)
        print(
            f"guards {name:3s}: most fatigued {s['half_joint']}, peak {s['peak']:.3f} at "
            f"{s['time'] / 60:.2f} min; final angles "
            f"{r['angles'][-1, 0] / DEG:.1f} / {r['angles'][-1, 1] / DEG:.1f} deg; "
            f"max reach error while no dof is at a limit: "
            f"{r['reach_error'][feasible(r)].max():.2e} m"
        )
    if not args.no_plot:
        plot(os.path.join(args.out, "arm_case_study.png"), runs["off"], runs["on"])
    return runs


if __name__ == "__main__":
    main()
