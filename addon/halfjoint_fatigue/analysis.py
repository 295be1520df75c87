"""Analyse recorded motion: poses from the action's F-curves, contacts, statics, fatigue.

No IK and no ``frame_set``: the pose of every frame is read straight from the armature's
action (``PoseSampler``: all keys of a curve at once with ``foreach_get``, ``evaluate`` only
for curves whose keys do not fall on the analysed frames), so nothing in the file changes —
every pose channel stays bit-identical. Then the core takes all analysed frames in two
calls: the torques with each frame's supports (``halfjoint.static_muscle_torques``, the
statics of ``Simulation.step``; or the inverse dynamics below), and the fatigue path fed
with them over the clip's own time step ``step / fps`` (``halfjoint.fatigue_from_torques``:
``Simulation.step``'s split, strengths and fatigue, bit for bit, without its IK — keyed
motion needs none, and the fatigue guards must not move a recorded pose).

Support per frame (docs/ADDON.md "Foot contacts"): the feet detected on the floor
(core/contacts.py) unless the support property of a foot bone is keyed (then its keys
decide) or set by hand (then that foot is always down).

Flight (no foot down): the body is in free fall, and in a falling body gravity loads no
joint — only segment accelerations do, which the static model leaves out. Flight frames are
computed with zero gravity and no support: zero static torque, the muscles recover; they are
labelled ``flight`` in contacts.csv and counted in summary.json, never taken for a held
posture.

Dynamics (``dynamics=True``, docs/DYNAMICS.md 6): the torques include the segments'
accelerations. Angles and the root's translation of every frame in A..B go through the
Savitzky-Golay differentiator (``dynamics_window`` clip frames, cubic) and the recursive
Newton-Euler inverse dynamics with the frame's feet as supports: the ground reaction is the
rate of change of the body's momentum minus gravity, split between the feet by the statics'
rule. Those torques feed the same half-joint split, strengths and fatigue
(``halfjoint.fatigue_from_torques``; passive half-joints get no fatigue). Flight in
dynamics: no support, the ground reaction is zero, real gravity, and the torques are those
that move the limbs relative to the pelvis as the clip moves it (the pelvis's own
acceleration from the clip); they are meaningful and fatigue the muscles.

One job object serves the modal operator (``step`` some frames per timer tick, ``cancel``
on Esc) and the background path (``run``), like bake.BakeJob.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np
from mathutils import Matrix, Quaternion, Vector

from . import compat, native, rig_mapping, scene_inputs, simulation_builder
from .core import anatomical_rotation, euler, naming
from .core import contacts as contact_rules
from .core.reports import BakeRecord

SUPPORT_PROP = "halfjoint_support"  # custom property of a pose bone (keyable)
ADDON_SUPPORT_PATH = "halfjoint.support"  # the add-on's bone setting (keyable)
last_results: dict = {}  # armature name -> AnalysisResult (sidebar and viewport marks)


class AnalysisError(ValueError):
    """Motion that cannot be analysed; the message names the bone, frame or setting."""


DEFAULT_DYNAMICS_WINDOW_S = 0.1  # the default window's length in clip time (DYNAMICS.md 5)
MIN_DYNAMICS_WINDOW = 5
DYNAMICS_ORDER = 3  # cubic fits


def default_dynamics_window(fps: float) -> int:
    """The odd frame count nearest 0.1 s of clip, at least 5: 13 at 120 Hz, 11 at 100 Hz,
    5 at 30 Hz. Measured on CMU 01_01's quiet stance (120 Hz): the horizontal floor force,
    which should be ~0, scatters by 42 N rms with 9 frames, 19 N with 15, 7-18 N with 25,
    while a jump's push-off peak drops from 3.4 to 2.5 body weights (DYNAMICS.md 5)."""
    n = int(round(DEFAULT_DYNAMICS_WINDOW_S * fps))
    n += 1 - n % 2
    return max(MIN_DYNAMICS_WINDOW, n)


def check_dynamics_window(window, n_frames=None) -> int:
    """The differentiator's window (clip frames): odd, >= 5, <= the analysed frames."""
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)):
        raise AnalysisError(f"dynamics window must be a whole number of frames, got {window!r}")
    if window < MIN_DYNAMICS_WINDOW:
        raise AnalysisError(
            f"dynamics window {window} is too small: at least {MIN_DYNAMICS_WINDOW} frames "
            f"(a cubic fit needs more than 4 samples)"
        )
    if window % 2 == 0:
        raise AnalysisError(
            f"dynamics window {window} is even: it must be odd (centred on its frame)"
        )
    if n_frames is not None and window > n_frames:
        raise AnalysisError(
            f"dynamics window {window} is longer than the {n_frames} frames analysed"
        )
    return int(window)


@dataclass
class Foot:
    side: str  # "L" / "R"
    bone: int  # model bone index of the foot
    name: str


@dataclass
class AnalysisResult:
    armature: str
    frames: list  # analysed frames
    time_s: np.ndarray
    phases: list  # per analysed frame: double / single_L / single_R / flight
    touching: dict  # (side, point) -> (n,) bool at the analysed frames
    overridden: dict  # side -> "keyed" / "set" / ""
    foot_points: dict  # (side, point) -> (n, 3) world positions (Blender units)
    foot_bones: dict  # side -> bone name
    floor_z: float  # world metres
    ground: dict = field(default_factory=dict)

    def index(self, frame: int):
        if not self.frames:
            return None
        i = int(np.searchsorted(self.frames, frame, side="right")) - 1
        return i if 0 <= i < len(self.frames) else None


# ----------------------------------------------------------------------- pose reading


def _bone_path(name: str, attr: str) -> str:
    import bpy

    return f'pose.bones["{bpy.utils.escape_identifier(name)}"].{attr}'


def _curve_values(fc, frames: np.ndarray) -> np.ndarray:
    """Values of one F-curve at ``frames``: from its keys at once when that is exact."""
    kp = fc.keyframe_points
    n = len(kp)
    if n == 0:
        return np.full(len(frames), fc.evaluate(float(frames[0])) if len(frames) else 0.0)
    co = np.empty(2 * n)
    kp.foreach_get("co", co)
    x, y = co[0::2], co[1::2]
    plain = not len(fc.modifiers) and fc.extrapolation == "CONSTANT"
    if plain and n >= 1 and np.all(np.diff(x) > 0):
        ip = np.empty(n, dtype=np.int32)
        kp.foreach_get("interpolation", ip)
        # On a key any interpolation gives the key's value; between keys only LINEAR is
        # np.interp (CONSTANT is 0, LINEAR 1 in Keyframe.interpolation's items).
        at_keys = np.isin(frames, x)
        if at_keys.all() or np.all(ip[:-1] == 1):
            return np.interp(frames, x, y)
    return np.array([fc.evaluate(float(f)) for f in frames])


class PoseSampler:
    """Model angles (and root offsets) of an armature at many frames, from its action."""

    def __init__(self, obj, rig):
        self.obj = obj
        self.rig = rig
        action = obj.animation_data.action if obj.animation_data else None
        self.curves = {}
        for fc in compat.fcurves_read(action):
            if not fc.mute:
                self.curves[(fc.data_path, fc.array_index)] = fc

    def channel(self, path: str, index: int, frames: np.ndarray, current: float) -> np.ndarray:
        fc = self.curves.get((path, index))
        if fc is None:
            return np.full(len(frames), float(current))
        return _curve_values(fc, frames)

    def angles(self, frames) -> np.ndarray:
        """(n_frames, n_dofs) model angles, radians, as rig_mapping.read_pose reads them."""
        frames = np.asarray(frames, dtype=float)
        q = np.zeros((len(frames), self.rig.n_dofs))
        d = 0
        for b in self.rig.bones:
            if not b.axis_labels:
                continue
            pb = self.obj.pose.bones[b.name]
            mode = b.rotation_mode
            if mode in ("QUATERNION", "AXIS_ANGLE"):
                attr = "rotation_quaternion" if mode == "QUATERNION" else "rotation_axis_angle"
                cur = getattr(pb, attr)
                ch = np.stack(
                    [self.channel(_bone_path(b.name, attr), k, frames, cur[k]) for k in range(4)],
                    axis=1,
                )
                if b.dof_frame is None:
                    xyz = self._quaternion_euler(ch, mode, b.name, frames)
            else:
                path = _bone_path(b.name, "rotation_euler")
                cur = pb.rotation_euler
                xyz = ch = np.stack(
                    [self.channel(path, k, frames, cur[k]) for k in range(3)], axis=1
                )
            if b.dof_frame is not None:  # anatomical ball joint: rig_mapping.read_pose's rule
                if mode == "QUATERNION":
                    n = np.linalg.norm(ch, axis=1)
                    bad = np.flatnonzero(~np.isfinite(n) | (n == 0.0))
                    if len(bad):
                        raise AnalysisError(
                            f"bone {b.name!r}: rotation quaternion {tuple(ch[bad[0]])} at "
                            f"frame {frames[bad[0]]:g}"
                        )
                rot = anatomical_rotation.channel_matrices(mode, ch)
                q[:, d : d + 3] = anatomical_rotation.angles_sequence(b.dof_frame, rot)
                d += 3
                continue
            for a in b.axis_labels:
                q[:, d] = xyz[:, euler.AXIS_INDEX[a]]
                d += 1
        return q

    @staticmethod
    def _quaternion_euler(ch, mode, name, frames) -> np.ndarray:
        out = np.zeros((len(ch), 3))
        prev = None
        for i, c in enumerate(ch):
            if mode == "QUATERNION":
                quat = Quaternion(c)
                if quat.magnitude == 0.0 or not math.isfinite(quat.magnitude):
                    raise AnalysisError(
                        f"bone {name!r}: rotation quaternion {tuple(c)} at frame {frames[i]:g}"
                    )
                quat.normalize()
            else:
                axis = Vector(c[1:])
                axis = axis.normalized() if axis.length > 0.0 else Vector((0.0, 1.0, 0.0))
                quat = Matrix.Rotation(c[0], 3, axis).to_quaternion()
            e = quat.to_euler(euler.QUATERNION_ORDER, prev) if prev else quat.to_euler("XYZ")
            out[i] = tuple(e)
            prev = e
        return out

    def root_offsets(self, frames) -> np.ndarray:
        """(n_frames, n_bones, 3) translation of each bone by its root's location keys,
        metres in armature space (a root's location is in its rest frame)."""
        frames = np.asarray(frames, dtype=float)
        n_b = len(self.rig.bones)
        out = np.zeros((len(frames), n_b, 3))
        for i, b in enumerate(self.rig.bones):
            if b.parent >= 0:
                out[:, i] = out[:, b.parent]
                continue
            pb = self.obj.pose.bones[b.name]
            path = _bone_path(b.name, "location")
            loc = np.stack(
                [self.channel(path, k, frames, pb.location[k]) for k in range(3)], axis=1
            )
            rest = np.array(self.obj.data.bones[b.name].matrix_local.to_3x3())
            out[:, i] = (loc @ rest.T) * self.rig.scale
        return out


def check_finite(q: np.ndarray, offsets: np.ndarray, rig, frames) -> None:
    bad = ~np.isfinite(q)
    if bad.any():
        f, d = np.argwhere(bad)[0]
        bone, axis = rig.dof_labels[d]
        raise AnalysisError(
            f"bone {bone!r}: rotation {axis} is not a number at frame {frames[f]} ({q[f, d]})"
        )
    bad = ~np.isfinite(offsets)
    if bad.any():
        f, i, _ = np.argwhere(bad)[0]
        raise AnalysisError(
            f"bone {rig.bones[i].name!r}: location is not a number at frame {frames[f]}"
        )


# ----------------------------------------------------------------------------- feet


def find_feet(rig) -> list:
    """[Foot L, Foot R]: the topmost bone of each foot of the body map (``part`` "foot"; the
    mass segment "foot" for a rig model without parts), its side from the body map, else
    the name, else which side of the body it is on."""

    def is_foot(b):
        return (b.part == "foot") if getattr(b, "part", None) is not None else b.segment == "foot"

    feet = []
    for i, b in enumerate(rig.bones):
        if not is_foot(b) or (b.parent >= 0 and is_foot(rig.bones[b.parent])):
            continue
        side = getattr(b, "side", None) or naming.parse(b.name).side
        feet.append(Foot(side, i, b.name))
    if len(feet) != 2:
        names = [b.name for b in rig.bones]
        notes = "; ".join(getattr(rig, "body_notes", [])[:3])
        raise AnalysisError(
            f"no humanoid in armature {rig.armature!r}: {len(feet)} foot bone(s) found "
            f"({[f.name for f in feet]}), two needed for the contacts"
            + (f" (body map: {notes})" if notes else "")
            + f"; bones: {names[:40]}"
        )
    if {f.side for f in feet} != {"L", "R"}:
        # Sides by geometry: the body map's left direction (+X for a figure facing -Y).
        left = np.asarray(getattr(rig, "body_left", (1.0, 0.0, 0.0)), dtype=float)
        feet.sort(key=lambda f: -float(np.dot(rig.bones[f.bone].head, left)))
        feet[0].side, feet[1].side = "L", "R"
    feet.sort(key=lambda f: f.side)
    return feet


def _support_override(obj, sampler, foot_name, frames):
    """(kind, (n,) bool or None): a foot bone's support property keyed or set by hand."""
    import bpy

    esc = bpy.utils.escape_identifier(foot_name)
    for path in (
        f'pose.bones["{esc}"]["{SUPPORT_PROP}"]',
        f'pose.bones["{esc}"].{ADDON_SUPPORT_PATH}',
    ):
        fc = sampler.curves.get((path, 0))
        if fc is not None:
            return "keyed", _curve_values(fc, np.asarray(frames, dtype=float)) > 0.5
    if scene_inputs.is_support(obj.pose.bones[foot_name]):  # strict: "False" is an error
        return "set", np.ones(len(frames), dtype=bool)
    return "", None


# ---------------------------------------------------------------------------- the job


class AnalysisJob:
    """Analyse ``obj``'s action over frames A..B every ``frame_step`` frames."""

    def __init__(self, scene, obj, frame_start, frame_end, frame_step=1, settings=None,
                 fps=None, time_offset_s=0.0, contact_settings=None, dynamics=False,
                 dynamics_window=None):  # fmt: skip
        if obj is None or obj.type != "ARMATURE":
            raise AnalysisError("analysis needs an armature object")
        if obj.animation_data is None or obj.animation_data.action is None:
            raise AnalysisError(f"armature {obj.name!r} has no action: nothing to analyse")
        if frame_end < frame_start:
            raise AnalysisError(f"bad frame range {frame_start}:{frame_end}")
        if frame_step < 1:
            raise AnalysisError(f"frame step must be >= 1, got {frame_step}")
        self.scene, self.obj = scene, obj
        self.settings = settings or scene.halfjoint
        self.frame_start, self.frame_end, self.frame_step = (
            int(frame_start),
            int(frame_end),
            int(frame_step),
        )
        self.fps = float(fps or scene.render.fps / scene.render.fps_base)
        self.time_offset_s = float(time_offset_s)
        self.contact_settings = contact_settings or contact_rules.ContactSettings()
        self.all_frames = list(range(self.frame_start, self.frame_end + 1))
        self.frames = self.all_frames[:: self.frame_step]
        self.dynamics = bool(dynamics)
        self.dynamics_window = None
        if self.dynamics:
            w = dynamics_window or default_dynamics_window(self.fps)  # None / 0: the default
            self.dynamics_window = check_dynamics_window(w, len(self.all_frames))
        self.series = None  # (frames, n_half_joints) arrays of every output, from start()
        self.next_index = 0
        self.timings = {}
        self.result = None

    @property
    def progress(self) -> float:
        return self.next_index / len(self.frames)

    @property
    def done(self) -> bool:
        return self.next_index >= len(self.frames)

    # -- reading and contacts (all frames at once) ------------------------------------
    def start(self) -> None:
        t0 = time.perf_counter()
        if native.load() is None:
            raise AnalysisError(native.error)
        s = self.settings
        self.rig = rig_mapping.read_rig(self.obj, self.scene, s.body_mass, s.sex)
        for b in self.rig.bones:
            if np.linalg.norm(np.subtract(b.tail, b.head)) < 1e-6:
                raise AnalysisError(f"bone {b.name!r} has zero length: no segment direction")
        self.feet = find_feet(self.rig)
        self.gravity = rig_mapping.gravity(self.obj)
        self.skeleton, self.sim, _ = simulation_builder.build(self.rig, s, gravity=self.gravity)
        sampler = PoseSampler(self.obj, self.rig)
        t1 = time.perf_counter()
        q_all = sampler.angles(self.all_frames)
        offsets = sampler.root_offsets(self.all_frames)
        check_finite(q_all, offsets, self.rig, self.all_frames)
        t2 = time.perf_counter()
        self.foot_points = self._foot_points(q_all, offsets)
        dt = 1.0 / self.fps
        metres = {k: v * self._unit for k, v in self.foot_points.items()}
        self.contacts = contact_rules.detect(metres, dt, self.contact_settings)
        keep = np.arange(0, len(self.all_frames), self.frame_step)
        self.q = q_all[keep]
        self.touching = {k: v[keep] for k, v in self.contacts.touching.items()}
        self.overridden = {}
        for foot in self.feet:
            kind, values = _support_override(self.obj, sampler, foot.name, self.frames)
            self.overridden[foot.side] = kind
            if values is not None:
                self.touching[(foot.side, "heel")] = values.copy()
                self.touching[(foot.side, "ball")] = values.copy()
        self.extra_supports = [
            sp for sp in self.rig.supports if sp[0] not in {f.bone for f in self.feet}
        ]
        if len(self.extra_supports) > 0:
            raise AnalysisError(
                "supports on bones other than the feet ("
                + ", ".join(self.rig.bones[b].name for b, _ in self.extra_supports)
                + ") are not analysed: clear their support setting"
            )
        self.supports = [self._supports_at(k) for k in range(len(self.frames))]
        self.phases = []
        for k in range(len(self.frames)):
            left = self.touching[("L", "heel")][k] or self.touching[("L", "ball")][k]
            right = self.touching[("R", "heel")][k] or self.touching[("R", "ball")][k]
            self.phases.append(
                contact_rules.DOUBLE if left and right
                else contact_rules.SINGLE_LEFT if left
                else contact_rules.SINGLE_RIGHT if right
                else contact_rules.FLIGHT
            )  # fmt: skip
        self.dt = self.frame_step / self.fps
        # No foot down: flight only if the centre of mass falls freely (core/contacts.py).
        com_z = self.com_world[keep][:, 2] * self._unit
        self.phases, self.airborne = contact_rules.classify_flight(self.phases, com_z, self.dt)
        self.supports = [() if p in (contact_rules.FLIGHT, contact_rules.UNSUPPORTED) else sp
                         for p, sp in zip(self.phases, self.supports, strict=True)]  # fmt: skip
        self.timings["setup_s"] = t1 - t0
        self.timings["read_poses_s"] = t2 - t1
        t3 = time.perf_counter()
        self.timings["contacts_s"] = t3 - t2
        self._t_loop = time.perf_counter()
        self._cpu_loop = time.process_time()
        if self.dynamics:
            self._dynamics(q_all, offsets, keep)
        else:
            self._statics()
        self.timings["native_s"] = time.perf_counter() - t3

    def _statics(self) -> None:
        """Static torques (MODEL.md 2) and their fatigue, all analysed frames at once: the
        core's statics over the frames with each frame's supports, then Simulation.step's
        fatigue path (the same functions, the same bits, without its IK: the pose is the
        clip's). Flight: free fall, no gravity load on any joint (module docstring);
        unsupported: gravity, the body held at its root (where else is unknown)."""
        hj = native.load()
        supports = [[(b, tuple(p)) for b, p in sup] for sup in self.supports]
        out = hj.static_muscle_torques(
            self.skeleton,
            self.q,
            supports,
            gravity=tuple(float(c) for c in self.gravity),
            split=str(getattr(self.settings, "support_split", "resultant")),
        )
        tau = out["muscle_torque"]
        flight = np.array([p == contact_rules.FLIGHT for p in self.phases], dtype=bool)
        tau[flight] = 0.0  # zero gravity and no support: no load at all
        self.static = out
        self.series = hj.fatigue_from_torques(self.sim, self.q, tau, self.dt)

    def _dynamics(self, q_all, offsets, keep) -> None:
        """Torques with the segments' accelerations and their fatigue, all frames at once
        (module docstring; docs/DYNAMICS.md 6)."""
        hj = native.load()
        roots = [i for i, b in enumerate(self.rig.bones) if b.parent < 0]
        for i in roots[1:]:
            if not np.allclose(offsets[:, i], offsets[:, roots[0]], atol=1e-9):
                raise AnalysisError(
                    f"--dynamics: root bones {self.rig.bones[roots[0]].name!r} and "
                    f"{self.rig.bones[i].name!r} move apart; the dynamics needs one moving root"
                )
        dt_clip = 1.0 / self.fps
        # Every clip frame of A..B through the differentiator (then the analysed ones kept):
        # the window is in clip frames whatever --step is. Euler angles unwrapped first (a
        # 2 pi jump would read as a huge velocity).
        w, order = self.dynamics_window, DYNAMICS_ORDER
        ang = hj.smooth_derivatives(np.unwrap(q_all, axis=0), dt_clip, w, order)
        root = hj.smooth_derivatives(offsets[:, roots[0]], dt_clip, w, order)
        q = np.ascontiguousarray(ang["value"][keep])
        supports = [[(b, tuple(p)) for b, p in sup] for sup in self.supports]
        out = hj.inverse_dynamics(
            self.skeleton,
            q,
            np.ascontiguousarray(ang["velocity"][keep]),
            np.ascontiguousarray(ang["acceleration"][keep]),
            gravity=tuple(float(c) for c in self.gravity),  # flight too: the root falls
            supports_per_frame=supports,
            split=str(getattr(self.settings, "support_split", "resultant")),
            rest_points=True,  # the support points are on the rest feet (contacts.py)
            root_velocity=np.ascontiguousarray(root["velocity"][keep]),
            root_acceleration=np.ascontiguousarray(root["acceleration"][keep]),
        )
        self.dynamic = out
        self.series = hj.fatigue_from_torques(self.sim, q, out["muscle_torque"], self.dt)

    def ground_reaction_world(self) -> np.ndarray:
        """(n, 3) dynamic ground force per analysed frame, newtons, world axes."""
        mw = np.array(self.obj.matrix_world)[:3, :3]
        rot = mw / np.linalg.norm(mw, axis=0)  # directions only: the object's scale left out
        return np.asarray(self.dynamic["ground_force"]) @ rot.T

    def _foot_shares(self) -> np.ndarray:
        """(n, 2) share of the ground reaction on the left and right foot."""
        shares = np.asarray(self.dynamic["support_shares"])
        out = np.zeros((len(self.supports), 2))
        side = {f.bone: 0 if f.side == "L" else 1 for f in self.feet}
        for k, sup in enumerate(self.supports):
            for j, (bone, _) in enumerate(sup):
                out[k, side[bone]] = shares[k, j]
        return out

    def half_joint_series(self, key: str) -> np.ndarray:
        """(analysed frames so far, n_half_joints) of one output (evaluation.HALF_JOINT_KEYS)."""
        if self.series is None:  # cancelled
            return np.zeros((0, 2 * self.rig.n_dofs))
        return np.asarray(self.series[key][: self.next_index], dtype=float)

    @property
    def _unit(self) -> float:
        u = self.scene.unit_settings
        return float(u.scale_length or 1.0) if u.system != "NONE" else 1.0

    def _foot_points(self, q_all, offsets) -> dict:
        """World heel/ball trajectories (Blender units) of both feet, every frame."""
        sk = self.skeleton
        idx = [f.bone for f in self.feet]
        heads = np.zeros((len(q_all), 2, 3))
        tails = np.zeros((len(q_all), 2, 3))
        com = np.zeros((len(q_all), 3))
        for k, q in enumerate(q_all):
            sk.set_angles(q)
            heads[k] = sk.heads()[idx]
            tails[k] = sk.tails()[idx]
            com[k] = sk.center_of_mass()
        heads += offsets[:, idx]
        tails += offsets[:, idx]
        com += offsets[:, 0]  # the first root's translation (parents come first)
        mw = np.array(self.obj.matrix_world)
        inv_s = 1.0 / self.rig.scale

        def world(p):
            return (p * inv_s) @ mw[:3, :3].T + mw[:3, 3]

        out = {}
        for j, foot in enumerate(self.feet):
            out[(foot.side, "heel")] = world(heads[:, j])
            out[(foot.side, "ball")] = world(tails[:, j])
        self.com_world = world(com)
        return out

    def _supports_at(self, k) -> tuple:
        out = []
        for foot in self.feet:
            heel = bool(self.touching[(foot.side, "heel")][k])
            ball = bool(self.touching[(foot.side, "ball")][k])
            if heel or ball:
                b = self.rig.bones[foot.bone]
                out.append((foot.bone, contact_rules.support_point(b.head, b.tail, heel, ball)))
        return tuple(out)

    # -- the core, frame after frame -----------------------------------------------------
    def step(self, n_frames: int = 1) -> bool:
        """Advances the frames handed out (the numbers are computed at once in start():
        a 3,600-frame clip takes ~0.1 s of native time)."""
        self.next_index = min(len(self.frames), self.next_index + n_frames)
        return self.done

    def cancel(self) -> None:
        self.series = None

    def finish(self) -> AnalysisResult:
        self.timings["loop_s"] = time.perf_counter() - self._t_loop
        self.timings["loop_cpu_s"] = time.process_time() - self._cpu_loop  # contention-proof
        n = self.n_done
        self.result = AnalysisResult(
            armature=self.obj.name,
            frames=list(self.frames[:n]),
            time_s=self.time_s[:n],
            phases=self.phases[:n],
            touching={k: v[:n] for k, v in self.touching.items()},
            overridden=dict(self.overridden),
            foot_points={k: v[:: self.frame_step][:n] for k, v in self.foot_points.items()},
            foot_bones={f.side: f.name for f in self.feet},
            floor_z=self.contacts.floor_z,
            ground=dict(self.contacts.ground),
        )
        last_results[self.obj.name] = self.result
        return self.result

    @property
    def n_done(self) -> int:
        """Analysed frames with outputs."""
        return self.next_index if self.series is not None else 0

    def run(self, report=print, every: int = 500) -> AnalysisResult:
        self.start()
        n = len(self.frames)
        while not self.done:
            self.step(min(every, n - self.next_index))
            if report:
                report(
                    f"halfjoint analyze: {self.next_index}/{n} frames ({100 * self.progress:.0f}%)"
                )
        return self.finish()

    @property
    def time_s(self) -> np.ndarray:
        """The clip's time of each analysed frame (s): frame_start at ``time_offset_s``."""
        return (
            self.time_offset_s
            + (np.asarray(self.frames, dtype=float) - self.frame_start) / self.fps
        )

    # -- reports ------------------------------------------------------------------------
    def record(self) -> BakeRecord:
        from . import evaluation

        arrays = {}
        have = self.series if self.series is not None else {}
        for key in evaluation.HALF_JOINT_KEYS:
            if key in have:
                arrays[key] = self.half_joint_series(key)
        s = self.settings
        rig = self.rig
        settings = {
            "armature": self.obj.name,
            "frames": [self.frame_start, self.frame_end],
            "step": self.frame_step,
            "fps": self.fps,
            "dt_s": self.dt,
            "time": "clip time: time_s = time of the frame in the clip; fatigue steps dt = step / fps",
            "body_mass_kg": float(s.body_mass),
            "sex": s.sex,
            "percentile": float(s.percentile),
            "n_dofs": rig.n_dofs,
            "segment_masses_kg": {b.name: float(b.mass) for b in rig.bones},
            "unmapped_bones": rig.unmapped,
            "missing_segments": list(rig.missing_segments),
            "strength_actions": {
                f"{b}:{a}{side}": act
                for (b, a, side), act in zip(
                    rig.half_joint_labels(),
                    [x for bone in rig.bones for pair in bone.actions for x in pair],
                    strict=True,
                )
            },
            "strength_notes": list(rig.strength_notes),
            "model": {
                **simulation_builder.sim_options(s, False),
                "shoulder_torques": simulation_builder.shoulder_torques(s),
            },
            "flight": "free fall: zero gravity load, no support (static torques 0, muscles recover)",
            "unsupported": "no foot down, not falling: gravity, the body held at its root bone",
            "timings_s": dict(self.timings),
            "torques": self._torque_note(),
        }
        if self.dynamics:
            settings["dynamics"] = self.dynamics_summary()
        n = self.n_done
        return BakeRecord(
            frames=list(self.frames[:n]),
            time_s=self.time_s[:n],
            half_joints=rig.half_joint_labels(),
            arrays=arrays,
            settings=settings,
        )

    def _torque_note(self) -> str:
        if not self.dynamics:
            return "static (MODEL.md 2): weights and the floor, segment accelerations ignored"
        return (
            "dynamic (docs/DYNAMICS.md): inverse dynamics with the segments' accelerations, "
            f"Savitzky-Golay window {self.dynamics_window} clip frames, order {DYNAMICS_ORDER}"
        )

    def dynamics_summary(self) -> dict:
        """What --dynamics adds to summary.json: the settings and the ground reaction."""
        n = self.n_done
        g = self.ground_reaction_world()[:n]
        weight = float(np.linalg.norm(self.gravity)) * float(sum(b.mass for b in self.rig.bones))
        supported = np.array([bool(sp) for sp in self.supports[:n]], dtype=bool)
        vertical = g[:, 2]
        return {
            "window_frames": self.dynamics_window,
            "window_s": self.dynamics_window / self.fps,
            "order": DYNAMICS_ORDER,
            "differentiator": "Savitzky-Golay over every clip frame of the range, angles "
            "unwrapped; the root's translation by the same fit",
            "split": str(getattr(self.settings, "support_split", "resultant")),
            "ground_reaction": "rate of change of the body's momentum minus gravity, split "
            "between the feet in contact by the statics' rule; zero with no foot down",
            "flight": "no support, zero ground reaction, gravity and the clip's pelvis "
            "acceleration: the torques that move the limbs, fed to the fatigue",
            "body_weight_n": weight,
            "ground_force_z_n": {
                "mean_supported": float(vertical[supported].mean()) if supported.any() else 0.0,
                "max": float(vertical.max()) if n else 0.0,
                "min": float(vertical.min()) if n else 0.0,
            },
            "tipping_frames": int(np.count_nonzero(np.asarray(self.dynamic["tipping"])[:n])),
        }

    def contacts_summary(self) -> dict:
        r = self.result
        counts = {p: r.phases.count(p) for p in contact_rules.PHASES}
        return {
            "feet": {side: name for side, name in r.foot_bones.items()},
            "floor_z_m": r.floor_z,
            "ground_levels_m": r.ground,
            "overridden": r.overridden,
            "frames_by_support": counts,
            "flight_frames": counts["flight"],
            "unsupported_frames": counts["unsupported"],
            "airborne_runs": [
                dict(run, frames=[r.frames[run["frames"][0]], r.frames[run["frames"][1]]])
                for run in self.airborne
                if run["frames"][1] < len(r.frames)
            ],
            "intervals": contact_rules.intervals(r.phases, r.frames),
            "per_frame": r.phases,
            "settings": dict(self.contact_settings.__dict__),
        }

    def contacts_rows(self) -> list:
        """Rows of contacts.csv: one per analysed frame."""
        r = self.result
        mw_unit = self._unit
        if self.dynamics:
            ground = self.ground_reaction_world()
            shares = self._foot_shares()
        rows = []
        for k, f in enumerate(r.frames):
            row = [f, f"{r.time_s[k]:.9g}", r.phases[k]]
            for side in ("L", "R"):
                heel = bool(r.touching[(side, "heel")][k])
                ball = bool(r.touching[(side, "ball")][k])
                row += [int(heel or ball), int(heel), int(ball)]
                for p in ("heel", "ball"):
                    row.append(f"{r.foot_points[(side, p)][k][2] * mw_unit:.5f}")
            if self.dynamics:
                row += [f"{v:.6g}" for v in ground[k]]
                row += [f"{v:.6g}" for v in shares[k]]
            rows.append(row)
        return rows

    @property
    def contact_columns(self) -> list:
        """contacts.csv's header: the dynamic ground reaction and its split with --dynamics."""
        extra = DYNAMIC_CONTACT_COLUMNS if self.dynamics else []
        return CONTACT_COLUMNS + extra


CONTACT_COLUMNS = [
    "frame", "time_s", "support",
    "left_contact", "left_heel", "left_ball", "left_heel_z_m", "left_ball_z_m",
    "right_contact", "right_heel", "right_ball", "right_heel_z_m", "right_ball_z_m",
]  # fmt: skip
DYNAMIC_CONTACT_COLUMNS = [
    "ground_fx_n", "ground_fy_n", "ground_fz_n", "left_share", "right_share",
]  # fmt: skip
