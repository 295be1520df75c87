"""Bake a frame range: solved rotations into a NEW action, fatigue as keyed properties.

One job object serves the modal operator (``step`` a few frames per timer tick, ``cancel``
on Esc) and the background path (``run``). Stepping only computes; nothing in the file
changes until ``finish`` writes everything at once, so a cancelled or failed bake leaves
the file as it was (``finish`` rolls back what it created if writing fails).
"""

import contextlib
import time

import numpy as np
from rna_prop_ui import rna_idprop_ui_create

from . import compat, evaluation, pose_writer, rig_mapping, session
from .core import body_map_messages
from .core.reports import BakeRecord

SOURCE_KEY = "hj_source_action"  # on the baked action: the original action's name
MUTED_KEY = "hj_muted_ik"  # on the baked action: "bone|constraint;..." muted by the bake
last_records: dict = {}  # armature name -> BakeRecord of its last finished bake (export)
LINEAR = 1  # index of 'LINEAR' in Keyframe.interpolation's items
# On the baked action: the un-keyed channel values the bake started from. The baked keys
# leave their last values in those channels; switching back to the original puts these back.
UNKEYED_POSE_KEY = "hj_user_pose"

# Output array -> custom property prefix, and the setting that asks for it.
PROPERTY_KEYS = (
    ("fatigue", "hj_fatigue_", None),
    ("torque", "hj_torque_", "bake_torque"),
    ("strength", "hj_strength_", "bake_strength"),
    ("normalized_torque", "hj_normalized_torque_", "bake_normalized_torque"),
)


def property_name(prefix: str, axis: str, side: str) -> str:
    return f"{prefix}{axis}{side}"


class BakeJob:
    def __init__(self, scene, obj, frame_start: int, frame_end: int, settings=None):
        if obj is None or obj.type != "ARMATURE":
            raise ValueError("bake needs an armature object")
        if frame_end < frame_start:
            raise ValueError(f"bad frame range {frame_start}:{frame_end}")
        self.scene = scene
        self.obj = obj
        self.frame_start = int(frame_start)
        self.frame_end = int(frame_end)
        self.settings = settings or scene.halfjoint
        self.frames = list(range(self.frame_start, self.frame_end + 1))
        self.outputs = []
        self.next_index = 0
        self.evaluator = None
        self.action = None
        self.t_start = 0.0
        self.timings = {}
        # The session is busy from start() to cancel()/finish(): the bake's frame changes and
        # writes are no user edits (it spans the modal operator's timer ticks).
        self._busy = contextlib.ExitStack()

    @property
    def progress(self) -> float:
        return self.next_index / len(self.frames)

    @property
    def done(self) -> bool:
        return self.next_index >= len(self.frames)

    def start(self) -> None:
        self.t_start = time.perf_counter()
        self._frame_before = self.scene.frame_current
        self._pose_before = _snapshot_pose(self.obj)
        self.evaluator = evaluation.RigEvaluator(
            self.obj, self.scene, self.settings, self.frame_start, keep_states=False
        )
        self.rig = self.evaluator.rig
        # The un-keyed channels the bake starts from, kept on the baked action: switching
        # back to the original puts them back (the baked keys leave their last values there).
        self._user_pose = rig_mapping.read_unkeyed_channels(self.obj, self.rig)
        self._busy.enter_context(session.busy())
        # Blender's own IK would be solved on every frame_set for nothing: the goals are
        # tasks now. Muted while computing, restored by cancel/finish.
        self._ik_muted = []
        for bone, con in rig_mapping.ik_constraints(self.obj, self.rig):
            c = self.obj.pose.bones[bone].constraints[con]
            if not c.mute:
                c.mute = True
                self._ik_muted.append(c)

    def step(self, n_frames: int = 1) -> bool:
        """Computes up to ``n_frames`` more frames; True when all are done."""
        ev = self.evaluator
        for _ in range(n_frames):
            if self.done:
                break
            f = self.frames[self.next_index]
            self.scene.frame_set(f)
            self.outputs.append(ev.step(f, self.obj, self.scene, keep_state=False))
            self.next_index += 1
        return self.done

    def _restore_scene(self) -> None:
        for c in getattr(self, "_ik_muted", ()):
            c.mute = False
        self._ik_muted = []
        self.scene.frame_set(self._frame_before)
        _restore_pose(self.obj, self._pose_before)
        self._busy.close()

    def cancel(self) -> None:
        """Leaves the file as before ``start``: nothing was written yet."""
        self._restore_scene()
        self.outputs = []

    def finish(self):
        """Writes the new action and keyed properties; returns it (or raises, rolled back)."""
        t0 = time.perf_counter()
        created_props = []
        muted = []
        adt = self.obj.animation_data
        original = adt.action if adt is not None else None
        try:
            self._restore_scene()
            self.action = self._write_action(original, created_props)
            for bone, con in rig_mapping.ik_constraints(self.obj, self.rig):
                c = self.obj.pose.bones[bone].constraints[con]
                if not c.mute:
                    c.mute = True  # the baked rotations already reach the goals
                    muted.append(f"{bone}|{con}")
            self.action[MUTED_KEY] = ";".join(muted)
            compat.assign_action(self.obj, self.action)
        except Exception:
            for bone, name in created_props:
                del self.obj.pose.bones[bone][name]
            for item in muted:
                bone, con = item.split("|", 1)
                self.obj.pose.bones[bone].constraints[con].mute = False
            if self.action is not None:
                import bpy

                bpy.data.actions.remove(self.action)
                self.action = None
            compat.assign_action(self.obj, original) if adt is not None else None
            raise
        finally:
            self._busy.close()
        self.timings["write_s"] = time.perf_counter() - t0
        self.timings["total_s"] = time.perf_counter() - self.t_start
        self.timings["native_s"] = self.evaluator.native_time
        rec = self.record()
        rec.settings["timings_s"] = dict(self.timings)
        last_records[self.obj.name] = rec
        return self.action

    def run(self, report=print, every: int = 50):
        """Synchronous bake (background mode): progress lines on stdout."""
        self.start()
        n = len(self.frames)
        try:
            while not self.done:
                self.step(min(every, n - self.next_index))
                if report:
                    report(
                        f"halfjoint bake: {self.next_index}/{n} frames ({100 * self.progress:.0f}%)"
                    )
        except BaseException:
            self.cancel()
            raise
        return self.finish()

    # -- writing ---------------------------------------------------------------------
    def _write_action(self, original, created_props):
        import bpy

        name = f"{original.name if original else self.obj.name}.halfjoint"
        if original is not None:
            action = original.copy()
            action.name = name
        else:
            action = compat.new_action(name, self.obj)
        action[SOURCE_KEY] = original.name if original is not None else ""
        action[UNKEYED_POSE_KEY] = self._user_pose
        if original is not None:
            original.use_fake_user = True  # kept in the file while the baked one is assigned
        self.action = action
        frames = np.array(self.frames, dtype=float)
        angles = np.array([o["angles"] for o in self.outputs])
        rig = self.rig
        # The copy keeps the original's curves; the ones the bake writes are replaced (one
        # pass over the curves, not one per written channel).
        existing = {}
        for fc in compat.fcurves_read(action):
            existing.setdefault(fc.data_path, []).append(fc)

        def replace(path):
            for fc in existing.pop(path, ()):
                compat.fcurves(action).remove(fc)

        if getattr(self.settings, "bake_pose", True):
            conv = pose_writer.PoseConverter(rig, pose_writer.base_values(self.obj, rig))
            values = conv.frames_values(angles)
            for i, vals in values.items():
                b = rig.bones[i]
                attr, n = pose_writer.channel_of(b)
                path = f'pose.bones["{bpy.utils.escape_identifier(b.name)}"].{attr}'
                replace(path)
                for k in range(n):
                    _keys(compat.new_fcurve(action, path, k, b.name), frames, vals[:, k])
        labels = rig.half_joint_labels()
        for key, prefix, option in PROPERTY_KEYS:
            if option and not getattr(self.settings, option, False):
                continue
            data = np.array([o[key] for o in self.outputs], dtype=float)
            for h, (bone, axis, side) in enumerate(labels):
                prop = property_name(prefix, axis, side)
                pb = self.obj.pose.bones[bone]
                if prop not in pb.keys():
                    rna_idprop_ui_create(pb, prop, default=0.0, description=f"halfjoint {key}")
                    created_props.append((bone, prop))
                path = f'pose.bones["{bpy.utils.escape_identifier(bone)}"]["{prop}"]'
                replace(path)
                _keys(compat.new_fcurve(action, path, 0, bone), frames, data[:, h])
        return action

    def record(self) -> BakeRecord:
        """The bake's numbers for the reports (CSV, JSON, PNG)."""
        arrays = {}
        for key in (*evaluation.HALF_JOINT_KEYS, "tipping", "support_t_unclamped"):
            if self.outputs and key in self.outputs[0]:
                arrays[key] = np.array([o[key] for o in self.outputs], dtype=float)
        task_errors = None
        if self.outputs and "task_errors" in self.outputs[0]:
            task_errors = np.array([o["task_errors"] for o in self.outputs], dtype=float)
        s = self.settings
        settings = {
            "armature": self.obj.name,
            "frames": [self.frame_start, self.frame_end],
            "fps": 1.0 / self.evaluator.dt_anim,
            "time_scale": float(s.time_scale),
            "body_mass_kg": float(s.body_mass),
            "sex": s.sex,
            "percentile": float(s.percentile),
            "n_dofs": self.rig.n_dofs,
            "n_tasks": len(self.rig.tasks),
            "loads": [
                {"object": ld.name, "bone": self.rig.bones[ld.bone].name, "mass_kg": ld.mass_kg}
                for ld in self.rig.loads
            ],
            "unmapped_bones": self.rig.unmapped,
            "body_map": body_map_messages.summary(self.rig),
            "strength_actions": {
                f"{b}:{a}{side}": act
                for (b, a, side), act in zip(
                    self.rig.half_joint_labels(),
                    [x for bone in self.rig.bones for pair in bone.actions for x in pair],
                    strict=True,
                )
            },
            "strength_notes": list(self.rig.strength_notes),
        }
        from .simulation_builder import shoulder_torques, sim_options

        settings["model"] = sim_options(s, bool(self.rig.tasks))
        settings["model"]["shoulder_torques"] = shoulder_torques(s)
        return BakeRecord(
            frames=list(self.frames[: len(self.outputs)]),
            time_s=np.array([o["time_s"] for o in self.outputs], dtype=float),
            half_joints=self.rig.half_joint_labels(),
            arrays=arrays,
            tasks=[t.name for t in self.rig.tasks],
            task_errors=task_errors,
            settings=settings,
        )


def _keys(fc, frames, values) -> None:
    """Fast path: all keys of one F-curve at once, linear so keys evaluate exactly."""
    n = len(frames)
    kp = fc.keyframe_points
    kp.add(n)
    co = np.empty(2 * n)
    co[0::2] = frames
    co[1::2] = values
    kp.foreach_set("co", co)
    kp.foreach_set("interpolation", np.full(n, LINEAR, dtype=np.int32))
    fc.update()


def _snapshot_pose(obj) -> list:
    return [
        (
            pb.name,
            tuple(pb.location),
            tuple(pb.rotation_quaternion),
            tuple(pb.rotation_euler),
            tuple(pb.rotation_axis_angle),
            tuple(pb.scale),
        )
        for pb in obj.pose.bones
    ]


def _restore_pose(obj, snap) -> None:
    for name, loc, quat, eul, aa, scale in snap:
        pb = obj.pose.bones[name]
        pb.location, pb.rotation_quaternion, pb.rotation_euler = loc, quat, eul
        pb.rotation_axis_angle, pb.scale = aa, scale


def use_original_action(obj) -> None:
    """Switches a baked armature back to its source action (the original, never modified)."""
    import bpy

    adt = obj.animation_data
    if adt is None or adt.action is None:
        return
    current = adt.action
    if SOURCE_KEY not in current.keys():
        return
    for item in filter(None, str(current.get(MUTED_KEY, "")).split(";")):
        bone, con = item.split("|", 1)
        pb = obj.pose.bones.get(bone)
        if pb is not None and con in pb.constraints:
            pb.constraints[con].mute = False
    compat.assign_action(obj, bpy.data.actions.get(current[SOURCE_KEY]))
    user = current.get(UNKEYED_POSE_KEY)
    if user is not None:
        pose_writer.write_channels(obj, user.to_dict())
