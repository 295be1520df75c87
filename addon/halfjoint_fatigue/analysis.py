"""Analyse recorded motion: poses from the action's F-curves, contacts, statics, fatigue.

No IK and no ``frame_set``: the pose of every frame is read straight from the armature's
action (``PoseSampler``: all keys of a curve at once with ``foreach_get``, ``evaluate`` only
for curves whose keys do not fall on the analysed frames), so nothing in the file changes —
every pose channel stays bit-identical. Then, per analysed frame, the core is handed that
frame's supports (``Simulation.set_loads``, only when they change) and angles and steps the
fatigue over the clip's own time step (``step / fps``).

Support per frame (docs/ADDON.md "Foot contacts"): the feet detected on the floor
(core/contacts.py) unless the support property of a foot bone is keyed (then its keys
decide) or set by hand (then that foot is always down).

Flight (no foot down): the body is in free fall, and in a falling body gravity loads no
joint — only segment accelerations do, which the static model leaves out. Flight frames are
computed with zero gravity and no support: zero static torque, the muscles recover; they are
labelled ``flight`` in contacts.csv and counted in summary.json, never taken for a held
posture.

One job object serves the modal operator (``step`` some frames per timer tick, ``cancel``
on Esc) and the background path (``run``), like bake.BakeJob.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np
from mathutils import Matrix, Quaternion, Vector

from . import compat, native, rig_mapping, scene_inputs, simulation_builder
from .core import contacts as contact_rules
from .core import anatomical_rotation, euler, naming
from .core.reports import BakeRecord

SUPPORT_PROP = "halfjoint_support"  # custom property of a pose bone (keyable)
ADDON_SUPPORT_PATH = "halfjoint.support"  # the add-on's bone setting (keyable)
last_results: dict = {}  # armature name -> AnalysisResult (sidebar and viewport marks)


class AnalysisError(ValueError):
    """Motion that cannot be analysed; the message names the bone, frame or setting."""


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
                 fps=None, time_offset_s=0.0, contact_settings=None):  # fmt: skip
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
        self.outputs = []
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
        self._load_key = None
        self.timings["setup_s"] = t1 - t0
        self.timings["read_poses_s"] = t2 - t1
        self.timings["contacts_s"] = time.perf_counter() - t2
        self.timings["native_s"] = 0.0
        self._t_loop = time.perf_counter()
        self._cpu_loop = time.process_time()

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
        sim = self.sim
        zero = (0.0, 0.0, 0.0)
        t_native = 0.0
        for _ in range(n_frames):
            if self.done:
                break
            k = self.next_index
            sup = self.supports[k]
            flight = self.phases[k] == contact_rules.FLIGHT
            if (sup, flight) != self._load_key:
                # Flight: free fall, no gravity load on the joints (module docstring);
                # unsupported: gravity, held at the root (where else is unknown).
                g = zero if flight else self.gravity
                sim.set_loads(loads=[], gravity=g, supports=list(sup))
                self._load_key = (sup, flight)
            t0 = time.perf_counter()
            sim.set_angles(self.q[k])
            self.outputs.append(sim.step(self.dt, self.dt))
            t_native += time.perf_counter() - t0
            self.next_index += 1
        self.timings["native_s"] += t_native
        return self.done

    def cancel(self) -> None:
        self.outputs = []

    def finish(self) -> AnalysisResult:
        self.timings["loop_s"] = time.perf_counter() - self._t_loop
        self.timings["loop_cpu_s"] = time.process_time() - self._cpu_loop  # contention-proof
        n = len(self.outputs)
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
        for key in evaluation.HALF_JOINT_KEYS:
            if self.outputs and key in self.outputs[0]:
                arrays[key] = np.array([o[key] for o in self.outputs], dtype=float)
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
            "model": simulation_builder.sim_options(s, False),
            "flight": "free fall: zero gravity load, no support (static torques 0, muscles recover)",
            "unsupported": "no foot down, not falling: gravity, the body held at its root bone",
            "timings_s": dict(self.timings),
        }
        n = len(self.outputs)
        return BakeRecord(
            frames=list(self.frames[:n]),
            time_s=self.time_s[:n],
            half_joints=rig.half_joint_labels(),
            arrays=arrays,
            settings=settings,
        )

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
        rows = []
        for k, f in enumerate(r.frames):
            row = [f, f"{r.time_s[k]:.9g}", r.phases[k]]
            for side in ("L", "R"):
                heel = bool(r.touching[(side, "heel")][k])
                ball = bool(r.touching[(side, "ball")][k])
                row += [int(heel or ball), int(heel), int(ball)]
                for p in ("heel", "ball"):
                    row.append(f"{r.foot_points[(side, p)][k][2] * mw_unit:.5f}")
            rows.append(row)
        return rows


CONTACT_COLUMNS = [
    "frame", "time_s", "support",
    "left_contact", "left_heel", "left_ball", "left_heel_z_m", "left_ball_z_m",
    "right_contact", "right_heel", "right_ball", "right_heel_z_m", "right_ball_z_m",
]  # fmt: skip
