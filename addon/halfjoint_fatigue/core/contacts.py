"""Foot contacts from the motion itself (bpy-free).

Input: per foot the world trajectories of two points, the heel (the ankle joint, the foot
bone's head) and the ball (the foot bone's tail, where the toes bend), in metres with +Z up,
sampled at a fixed time step. Output: per frame and foot whether it is on the floor, which
point touches, and the support phase of the frame (double, single left/right, flight).

Rule (documented in docs/ADDON.md "Foot contacts"): a point touches when it is near its
ground level and nearly still, with hysteresis so that noise around the thresholds does
not flicker:

- on  when height above ground < ``height_on``  and speed < ``speed_on``;
- off when height above ground > ``height_off`` or  speed > ``speed_off``.

A foot is in contact when its heel or its ball is. The ground level of a point type is the
low ``ground_percentile`` of its heights over the clip, the lower of the two feet (the two
feet are alike, and a foot that never touches must not get a floor of its own); the floor
height reported is the balls' level. Runs of contact shorter than ``min_contact_s`` are
dropped (a foot brushing the floor in a swing is not a support).
"""

from dataclasses import dataclass, field

import numpy as np

POINTS = ("heel", "ball")
DOUBLE, SINGLE_LEFT, SINGLE_RIGHT, FLIGHT = "double", "single_L", "single_R", "flight"
UNSUPPORTED = "unsupported"  # no foot down, but not falling: held by something else
PHASES = (DOUBLE, SINGLE_LEFT, SINGLE_RIGHT, FLIGHT, UNSUPPORTED)
G = 9.81


@dataclass
class ContactSettings:
    height_on: float = 0.04  # m above the point's ground level to touch
    height_off: float = 0.07  # m above it to leave
    speed_on: float = 0.30  # m/s below which a point near the floor is still
    speed_off: float = 0.60  # m/s above which it leaves
    smooth_s: float = 0.05  # s, moving-average window on positions before differencing
    ground_percentile: float = 2.0  # % of the clip's heights taken as a point's ground
    min_contact_s: float = 0.05  # s, shorter contact runs are dropped

    def check(self) -> None:
        for name in ("height_on", "height_off", "speed_on", "speed_off"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"contacts: {name} must be > 0, got {getattr(self, name)}")
        for off, on in (("height_off", "height_on"), ("speed_off", "speed_on")):
            if getattr(self, off) < getattr(self, on):
                raise ValueError(
                    f"contacts: {off} ({getattr(self, off)}) must not be below {on} "
                    f"({getattr(self, on)})"
                )
        if not 0.0 <= self.ground_percentile < 50.0:
            raise ValueError(
                f"contacts: ground_percentile must be in [0, 50), got {self.ground_percentile}"
            )


@dataclass
class Contacts:
    """Per-frame contacts of two feet ("L", "R")."""

    floor_z: float  # m, world height of the floor (the balls' ground level)
    ground: dict  # point type -> ground level (m)
    touching: dict  # (foot, point) -> (n,) bool
    height: dict  # (foot, point) -> (n,) m above the point's ground level
    speed: dict  # (foot, point) -> (n,) m/s
    settings: ContactSettings = field(default_factory=ContactSettings)

    def foot(self, side: str) -> np.ndarray:
        """(n,) bool: the foot is on the floor (heel or ball)."""
        return self.touching[(side, "heel")] | self.touching[(side, "ball")]

    def phases(self) -> list:
        """Support phase per frame: double, single_L, single_R or flight."""
        left, right = self.foot("L"), self.foot("R")
        out = []
        for a, b in zip(left, right, strict=True):
            out.append(DOUBLE if a and b else SINGLE_LEFT if a else SINGLE_RIGHT if b else FLIGHT)
        return out


def _smooth(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0 (edges averaged over what exists)."""
    if window <= 1 or len(x) < 3:
        return x
    k = np.ones(window)
    pad = window // 2
    num = np.apply_along_axis(lambda c: np.convolve(c, k, mode="full"), 0, x)
    den = np.convolve(np.ones(len(x)), k, mode="full")
    num, den = num[pad : pad + len(x)], den[pad : pad + len(x)]
    return num / (den[:, None] if x.ndim == 2 else den)


def point_speed(p: np.ndarray, dt: float, smooth_s: float = 0.05) -> np.ndarray:
    """(n,) speed in m/s of a (n, 3) trajectory sampled every ``dt`` s."""
    if len(p) < 2:
        return np.zeros(len(p))
    window = max(1, int(round(smooth_s / dt)))
    q = _smooth(np.asarray(p, dtype=float), window)
    v = np.gradient(q, dt, axis=0)
    return np.linalg.norm(v, axis=1)


def hysteresis(near_on, near_off, still_on, still_off) -> np.ndarray:
    """Schmitt trigger: on when near_on & still_on; stays on until not (near_off & still_off)."""
    out = np.zeros(len(near_on), dtype=bool)
    state = False
    for i in range(len(near_on)):
        if state:
            state = bool(near_off[i] and still_off[i])
        else:
            state = bool(near_on[i] and still_on[i])
        out[i] = state
    return out


def drop_short_runs(on: np.ndarray, min_len: int) -> np.ndarray:
    """``on`` with runs of True shorter than ``min_len`` samples set False."""
    out = on.copy()
    if min_len <= 1:
        return out
    i, n = 0, len(on)
    while i < n:
        if out[i]:
            j = i
            while j < n and out[j]:
                j += 1
            if j - i < min_len:
                out[i:j] = False
            i = j
        else:
            i += 1
    return out


def detect(trajectories: dict, dt: float, settings: ContactSettings | None = None) -> Contacts:
    """Contacts from ``{(foot, point): (n, 3) world positions, m}``, foot "L"/"R",
    point "heel"/"ball", sampled every ``dt`` seconds (the clip's frame time)."""
    s = settings or ContactSettings()
    s.check()
    if not dt > 0.0:
        raise ValueError(f"contacts: frame time must be > 0 s, got {dt}")
    keys = [(f, p) for f in ("L", "R") for p in POINTS]
    missing = [k for k in keys if k not in trajectories]
    if missing:
        raise ValueError(f"contacts: no trajectory for {missing}")
    n = len(trajectories[keys[0]])
    for k in keys:
        t = np.asarray(trajectories[k], dtype=float)
        if t.shape != (n, 3):
            raise ValueError(f"contacts: trajectory {k} has shape {t.shape}, expected ({n}, 3)")
        if not np.isfinite(t).all():
            raise ValueError(f"contacts: trajectory {k} is not finite")
    ground = {}
    for p in POINTS:
        levels = [np.percentile(np.asarray(trajectories[(f, p)])[:, 2], s.ground_percentile)
                  for f in ("L", "R")] if n else [0.0, 0.0]  # fmt: skip
        ground[p] = float(min(levels))
    min_len = max(1, int(round(s.min_contact_s / dt)))
    touching, height, speed = {}, {}, {}
    for k in keys:
        t = np.asarray(trajectories[k], dtype=float)
        h = t[:, 2] - ground[k[1]]
        v = point_speed(t, dt, s.smooth_s)
        on = hysteresis(h < s.height_on, h < s.height_off, v < s.speed_on, v < s.speed_off)
        touching[k] = drop_short_runs(on, min_len)
        height[k], speed[k] = h, v
    return Contacts(
        floor_z=ground["ball"],
        ground=ground,
        touching=touching,
        height=height,
        speed=speed,
        settings=s,
    )


def support_point(head, tail, heel: bool, ball: bool) -> tuple:
    """Where the floor pushes on a foot bone (rest space): the ankle end (head) for a heel
    contact, the ball end (tail) for a ball contact, the middle for both (flat foot)."""
    h, t = np.asarray(head, dtype=float), np.asarray(tail, dtype=float)
    if heel and not ball:
        return tuple(h)
    if ball and not heel:
        return tuple(t)
    return tuple(0.5 * (h + t))


def intervals(values: list, frames: list) -> list:
    """Run-length form of a per-frame label list: [{"support", "frames": [a, b]}]."""
    out = []
    for v, f in zip(values, frames, strict=True):
        if out and out[-1]["support"] == v:
            out[-1]["frames"][1] = f
        else:
            out.append({"support": v, "frames": [f, f]})
    return out


def ballistic_g(z: np.ndarray, dt: float) -> float:
    """Downward acceleration (m/s^2) of a least-squares parabola through heights ``z``."""
    t = np.arange(len(z)) * dt
    a = np.polyfit(t, np.asarray(z, dtype=float), 2)[0]
    return float(-2.0 * a)


def classify_flight(phases: list, com_z: np.ndarray, dt: float, max_flight_s: float = 1.2,
                    g_range: tuple = (0.5 * G, 1.5 * G), min_fit: int = 6) -> tuple:  # fmt: skip
    """Splits the no-foot-down runs into flight and ``unsupported``.

    A run is flight (free fall) when the centre of mass falls like a thrown body: its height
    fits a parabola with a downward acceleration within ``g_range``, and it lasts at most
    ``max_flight_s`` (a 1.2 s flight needs a 1.8 m jump). Anything else — hanging from a bar,
    sitting on a wall, lifted — is ``unsupported``: the feet carry nothing, but something
    does. Runs shorter than ``min_fit`` frames cannot be fitted and are kept as flight.
    Returns (phases, [{"frames": [i, j] (indices), "g_fit", "kind"}]).
    """
    out = list(phases)
    runs = []
    i, n = 0, len(phases)
    while i < n:
        if phases[i] != FLIGHT:
            i += 1
            continue
        j = i
        while j < n and phases[j] == FLIGHT:
            j += 1
        duration = (j - i) * dt
        g_fit = ballistic_g(com_z[i:j], dt) if j - i >= min_fit else None
        falling = g_fit is None or (g_range[0] <= g_fit <= g_range[1] and duration <= max_flight_s)
        kind = FLIGHT if falling else UNSUPPORTED
        out[i:j] = [kind] * (j - i)
        runs.append({"frames": [i, j - 1], "duration_s": duration, "g_fit": g_fit, "kind": kind})
        i = j
    return out, runs
