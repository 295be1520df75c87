"""Reads a zoo rig through the add-on's public path and aggregates per (joint, side).

rig_mapping.read_rig -> simulation_builder.build -> Simulation.set_loads (the rig's loads and
supports, as evaluation.py hands them) -> set_angles(read_pose) -> evaluate() (then, for
fatigue, steps with the fatigue guards off, so that the pose stays the one the statics are
for; a pose that moves anyway is an error). Torques are
muscle torques per half-joint (h = 2d is d+, 2d+1 is d-; MODEL.md section 2). For a joint
(the dofs of the first bone of a segment, zoo.Truth.first_bone) this gives

* ``actions``: the torque carried by each action label the add-on gave those half-joints;
* ``moment``: the muscle moment vector rebuilt from the dof torques and the axes they are
  about (Skeleton.torque_axes) at the
  pose (a . M = tau_m for each dof), in the figure's axes (left, forward, up): physics that
  does not depend on roll, rotation mode or labels.
"""

from dataclasses import dataclass

import bpy
import numpy as np
import zoo
from halfjoint_fatigue import rig_mapping, simulation_builder


@dataclass
class JointReading:
    bone: str
    actions: dict  # action -> torque carried (N m)
    moment: np.ndarray  # muscle moment in the figure's axes (left, forward, up), N m
    dofs: list  # per dof: (axis in figure axes, (action d+, action d-), tau_m, fatigue +, -)
    fatigue: dict  # action -> max fatigue over its half-joints (after steps)
    strength: dict  # action -> st0 of its first half-joint (N m, before fatigue)
    normalized: dict  # action -> largest normalized torque T = tau / st of its half-joints

    def top(self) -> str | None:
        """The action carrying the most torque."""
        if not self.actions:
            return None
        return max(self.actions, key=self.actions.get)

    def total(self) -> float:
        return float(sum(self.actions.values()))


class _Held:
    """The scene's settings with the fatigue guards off: the zoo holds each pose while the
    half-joints fatigue (a guard would move it away from the pose the statics are for)."""

    def __init__(self, settings):
        self._settings = settings

    def __getattr__(self, name):
        if name == "guards":
            return False
        return getattr(self._settings, name)


class Reading:
    def __init__(self, obj, truth, scene=None, steps=0, dt_sim=5.0):
        scene = scene or bpy.context.scene
        self.obj, self.truth = obj, truth
        settings = _Held(scene.halfjoint)
        self.rig = rig_mapping.read_rig(obj, scene, body_mass=zoo.BODY_MASS, sex="male")
        g = rig_mapping.gravity(obj)
        self.sk, self.sim, _ = simulation_builder.build(self.rig, settings, gravity=g)
        forces = rig_mapping.read_load_forces(obj, scene, self.rig, g)
        loads = [(ld.bone, ld.rest_point, f) for ld, f in zip(self.rig.loads, forces, strict=True)]
        self.sim.set_loads(loads=loads, gravity=g, supports=self.rig.supports)
        q = rig_mapping.read_pose(obj, self.rig)
        self.sim.set_angles(q)
        self.out = self.sim.evaluate()
        for _ in range(steps):  # fatigue under a held pose (no goals, no guards)
            self.out = self.sim.step(1.0 / 24.0, dt_sim)
        moved = float(np.max(np.abs(np.asarray(self.out.get("angles", q)) - q), initial=0.0))
        if moved > 1e-9:
            raise AssertionError(f"the held pose moved by {moved:.3g} rad during the steps")
        self.sk.set_angles(q)
        rot = np.array(obj.matrix_world)[:3, :3]
        rot = rot / np.linalg.norm(rot[:, 0])
        self.axes_world = np.asarray(self.sk.torque_axes()) @ rot.T
        self.index = {b.name: i for i, b in enumerate(self.rig.bones)}
        self.dofs_of = {}
        for d, i in enumerate(self.rig.dof_bone):
            self.dofs_of.setdefault(i, []).append(d)

    def tau(self, d) -> float:
        t = self.out["torque"]
        return float(t[2 * d] - t[2 * d + 1])

    def bone(self, name) -> JointReading:
        i = self.index[name]
        b = self.rig.bones[i]
        dofs = self.dofs_of.get(i, [])
        torque, fatigue = self.out["torque"], self.out["fatigue"]
        st0 = self.out["st0"]
        ntq = self.out["normalized_torque"]
        actions, fat, rows, strength, normalized = {}, {}, [], {}, {}
        for k, d in enumerate(dofs):
            pair = tuple(b.actions[k]) if k < len(b.actions) else ("?", "?")
            for side, h in ((0, 2 * d), (1, 2 * d + 1)):
                actions[pair[side]] = actions.get(pair[side], 0.0) + float(torque[h])
                fat[pair[side]] = max(fat.get(pair[side], 0.0), float(fatigue[h]))
                strength.setdefault(pair[side], float(st0[h]))
                normalized[pair[side]] = max(normalized.get(pair[side], 0.0), float(ntq[h]))
            rows.append(
                (
                    self.truth.body(self.axes_world[d]),
                    pair,
                    self.tau(d),
                    float(fatigue[2 * d]),
                    float(fatigue[2 * d + 1]),
                )
            )
        if dofs:
            a = self.axes_world[dofs]
            t = np.array([self.tau(d) for d in dofs])
            m, *_ = np.linalg.lstsq(a, t, rcond=None)
            moment = self.truth.body(m) if len(dofs) == 3 else np.full(3, np.nan)
        else:
            moment = np.full(3, np.nan)
        return JointReading(name, actions, moment, rows, fat, strength, normalized)

    def joint(self, joint, side=None) -> JointReading:
        seg = zoo.JOINT_SEGMENT[joint] + (f".{side}" if side else "")
        name = self.truth.first_bone(seg, self.obj)
        if name is None:
            raise AssertionError(f"the zoo rig has no bone for {seg}")
        return self.bone(name)

    def lumbar(self) -> JointReading:
        """The trunk bone turning about the lumbar landmark (L3 level)."""
        c = self.truth.points["lumbar"]
        for name, seg in self.truth.bones.items():
            if (
                seg == "trunk"
                and np.linalg.norm(np.array(self.obj.data.bones[name].head_local) - c)
                < 1e-6 / self.truth.unit
            ):
                return self.bone(name)
        raise AssertionError("no trunk bone at the lumbar landmark")

    def segment_masses(self) -> dict:
        """de Leva group ("head", "trunk", "thigh.L", ...) -> mass the add-on gave its bones;
        None -> mass on bones that are not the body."""
        out = {}
        for b in self.rig.bones:
            seg = self.truth.bones.get(b.name)
            if seg is None:
                key = None
            else:
                base, *side = seg.split(".")
                group = zoo.MASS_GROUP[base]
                key = group if group in ("head", "trunk") else f"{group}.{side[0]}"
            out[key] = out.get(key, 0.0) + float(b.mass)
        return out

    def report_text(self) -> str:
        """What the rig model says about the rig as a whole (missing segments, unmapped
        bones, notes, whatever fields the body map adds), lowercase, without the bones."""
        parts = []
        for k, v in vars(self.rig).items():
            if k in ("bones", "loads", "supports", "tasks", "armature"):
                continue
            parts.append(f"{k}={v!r}")
        return "\n".join(parts).lower()

    def bone_notes(self, name) -> str:
        b = self.rig.bones[self.index[name]]
        return " ".join(str(getattr(b, k, "")) for k in ("segment", "role", "mass_note")).lower()
