"""Per-frame evaluation: cached simulation states, forward computation, the overlay cache.

Data flows one way per frame: Blender pose and keys (rig_mapping, input only) -> model
arrays -> native step -> results -> the bake (keys) and a FrameResult published on the
session (session.py) for the overlay (which draws the solved pose) and the panel. Live
evaluation never writes into the channels it reads. Fatigue depends on history, so every frame's
simulation state is cached; a frame is computed forward from the last cached frame before
it, and an input change drops cached frames from the frame it affects. The evaluators,
results, status and busy state live on the session, not here.
"""

import math
import time
from dataclasses import dataclass

import bpy
import numpy as np
from bpy.app.handlers import persistent

from . import compat, rig_mapping, scene_inputs, session, simulation_builder
from .core import armature_choice

# Per-half-joint output arrays the overlay, the bake and the reports use.
HALF_JOINT_KEYS = (
    "torque",
    "st0",
    "strength",
    "normalized_torque",
    "mht",
    "fatigue_factor",
    "recovery_factor",
    "mean_normalized_torque",
    "mdr",
    "fatigue",
    "overloaded",
    "exhausted",
)


@dataclass
class FrameResult:
    """One evaluated frame of one armature (what the overlay draws).

    Half-joint arrays have 2 n_dofs entries, h = 2d is d+, 2d+1 is d-. Positions and axes
    are in world space (Blender units), ready for drawing.
    """

    armature: str
    frame: int
    time_s: float
    outputs: dict  # the native step's dict (numpy arrays), HALF_JOINT_KEYS among them
    bone_names: list  # model bones
    dof_bone: np.ndarray  # (n_dofs,) model bone index of each dof
    dof_bone_names: list  # (n_dofs,) pose bone name of each dof
    dof_axis_labels: list  # (n_dofs,) local axis letter "X"/"Y"/"Z"
    dof_axes_world: np.ndarray  # (n_dofs, 3) unit axes at the current pose
    dof_origins_world: np.ndarray  # (n_dofs, 3) joint centres (bone heads)
    solved_pose: bool = False  # the pose came from the IK (goals), not from the keys
    bone_heads_world: np.ndarray | None = None  # (n_bones, 3) the solved skeleton
    bone_tails_world: np.ndarray | None = None

    def __getattr__(self, name):
        # fatigue, torque, strength, normalized_torque, mht, overloaded, exhausted, ...
        outputs = self.__dict__.get("outputs", {})
        if name in outputs:
            return outputs[name]
        raise AttributeError(name)


CHECKPOINT = 24  # live evaluation saves the simulation state every this many frames


def last_result(obj_or_name) -> FrameResult | None:
    """The last evaluated frame of an armature, or None (the session's result)."""
    name = obj_or_name if isinstance(obj_or_name, str) else obj_or_name.name
    return session.get().result(name)


def rig_model(obj_or_name):
    """The RigModel the current evaluator of an armature uses, or None (not evaluated yet).

    Read-only for panels and overlays: bones, dofs, masses, actions, unmapped bones,
    ``strength_notes``.
    """
    name = obj_or_name if isinstance(obj_or_name, str) else getattr(obj_or_name, "name", None)
    ev = session.get().evaluator(name) if name is not None else None
    return ev.rig if ev is not None else None


def invalidate_all() -> None:
    session.get().clear()


def invalidate_from(obj, frame: int) -> None:
    ev = session.get().evaluator(obj.name)
    if ev is not None:
        ev.drop_from(frame)


def evaluate_scene_at(scene, frame: int) -> None:
    """The scene's animation and dependencies evaluated at ``frame``, without the frame
    handlers: a missing frame is computed without re-entering the frame change handler
    (``scene.frame_set`` would call every add-on's handlers for every frame in between)."""
    scene.frame_current = frame
    scene.frame_subframe = 0.0
    bpy.context.view_layer.update()


class RigEvaluator:
    """A rig's simulation with its per-frame state cache, starting at ``start`` (f = 0)."""

    def __init__(self, obj, scene, settings, start: int, keep_states: bool = True):
        self.obj_name = obj.name
        self.settings = settings
        scene_inputs.check_settings(settings, scene)  # nan/inf/out of range: before any frame
        com_priority = int(settings.com_priority) if getattr(settings, "com_task", False) else None
        self.rig = rig_mapping.read_rig(
            obj, scene, settings.body_mass, settings.sex, com_priority=com_priority
        )
        _skeleton, self.sim, self.task_ids = simulation_builder.build(
            self.rig, settings, gravity=rig_mapping.gravity(obj)
        )
        self.start = int(start)
        fps = scene.render.fps / scene.render.fps_base
        self.dt_anim = 1.0 / fps
        self.dt_sim = float(settings.time_scale) * self.dt_anim
        self.drives_pose = bool(self.rig.tasks)
        # A bake (keep_states=False) never goes back: no saved states at all.
        self.initial_state = self.sim.save_state() if keep_states else None
        self.cache: dict = {}  # frame -> outputs
        self.states: dict = {}  # frame -> saved simulation state (every CHECKPOINT frames)
        self.sim_frame = self.start - 1  # the frame the simulation's state is at (None: unknown)
        self.native_time = 0.0
        self._load_key = None
        self.inputs = InputWatch(obj, scene, self.rig) if keep_states else None

    # -- one frame -------------------------------------------------------------------
    def step(self, frame: int, obj, scene, keep_state: bool = True) -> dict:
        """Steps the simulation over ``frame`` with the scene's inputs at that frame.

        ``keep_state``: save a checkpoint every CHECKPOINT frames (live evaluation); a bake
        computes straight through and keeps none (saving the fatigue history is costly).
        """
        prev = self.cache.get(frame - 1)
        g = rig_mapping.gravity(obj)
        # Masses and external forces may be keyed: read them every frame, hand them to the
        # core only when they change.
        forces = rig_mapping.read_load_forces(obj, scene, self.rig, g)
        key = (g, tuple(forces))
        if key != self._load_key:
            loads = [
                (ld.bone, ld.rest_point, f) for ld, f in zip(self.rig.loads, forces, strict=True)
            ]
            self.sim.set_loads(loads=loads, gravity=g, supports=self.rig.supports)
            self._load_key = key
        if not self.drives_pose or prev is None:
            prev_q = prev["angles"] if prev is not None else None
            self.sim.set_angles(rig_mapping.read_pose(obj, self.rig, prev_q))
        for tid, target in zip(
            self.task_ids, rig_mapping.read_targets(obj, scene, self.rig), strict=True
        ):
            if isinstance(target, str):  # CoM over the supports: the core keeps the target
                continue
            if target is None:
                self.sim.set_task_enabled(tid, False)
            else:
                self.sim.set_task_enabled(tid, True)
                self.sim.set_target(tid, target)
        t0 = time.perf_counter()
        out = self.sim.step(self.dt_anim, self.dt_sim)  # fresh numpy arrays every call
        if keep_state and (frame - self.start + 1) % CHECKPOINT == 0:
            self.states[frame] = self.sim.save_state()
        self.native_time += time.perf_counter() - t0
        self.sim_frame = frame
        out["time_s"] = (frame - self.start + 1) * self.dt_sim
        self.cache[frame] = out
        return out

    def drop_from(self, frame: int) -> None:
        for d in (self.cache, self.states):
            for f in [f for f in d if f >= frame]:
                del d[f]
        if self.sim_frame is not None and self.sim_frame >= frame:
            self.sim_frame = None

    def resume_point(self, frame: int) -> int:
        """The first frame to compute for ``frame``; restores the state before it.

        Only a contiguous run of cached frames from ``start`` is valid history. When the
        simulation is not already at its end (playback steps one frame at a time), the last
        checkpoint inside it is restored and the frames after it are computed again.
        """
        k = self.start - 1
        while k + 1 in self.cache and k + 1 < frame:
            k += 1
        if self.sim_frame == k:
            return k + 1
        checkpoints = [f for f in self.states if f <= k]
        if checkpoints:
            c = max(checkpoints)
            self.sim.restore_state(self.states[c])
        else:
            if self.initial_state is None:
                raise RuntimeError("this evaluator keeps no states: it cannot go back")
            c = self.start - 1
            self.sim.restore_state(self.initial_state)
        self._load_key = None
        self.sim_frame = c
        return c + 1

    def compute(self, frame: int, obj, scene) -> dict | None:
        """Outputs of ``frame``, computing forward from the last cached frame before it."""
        if frame < self.start:
            return None
        if frame in self.cache:
            return self.cache[frame]
        first = self.resume_point(frame)
        out = None
        with session.busy():
            try:
                for f in range(first, frame + 1):
                    if scene.frame_current != f:
                        evaluate_scene_at(scene, f)
                    out = self.step(f, obj, scene)
            finally:
                if scene.frame_current != frame:
                    evaluate_scene_at(scene, frame)
        return out

    # -- overlay cache -------------------------------------------------------------------
    def publish(self, frame: int, obj, out: dict) -> FrameResult:
        """The frame's FrameResult, in world space, published on the session."""
        # The step's own dof origins and axes at the solved pose: no second FK pass.
        mw = np.array(obj.matrix_world)
        inv_s = 1.0 / self.rig.scale
        origins = np.asarray(out["dof_origins"]) * inv_s
        axes = np.asarray(out["dof_axes"])
        origins_w = origins @ mw[:3, :3].T + mw[:3, 3]
        axes_w = axes @ mw[:3, :3].T
        norms = np.linalg.norm(axes_w, axis=1, keepdims=True)
        axes_w = axes_w / np.where(norms > 0, norms, 1.0)
        dof_bone = np.array(self.rig.dof_bone, dtype=int)
        heads_w = (np.asarray(out["bone_heads"]) * inv_s) @ mw[:3, :3].T + mw[:3, 3]
        tails_w = (np.asarray(out["bone_tails"]) * inv_s) @ mw[:3, :3].T + mw[:3, 3]
        res = FrameResult(
            armature=obj.name,
            frame=frame,
            time_s=float(out["time_s"]),
            outputs=out,
            bone_names=[b.name for b in self.rig.bones],
            dof_bone=dof_bone,
            dof_bone_names=[self.rig.bones[i].name for i in dof_bone],
            dof_axis_labels=[a for _, a in self.rig.dof_labels],
            dof_axes_world=axes_w,
            dof_origins_world=origins_w,
            solved_pose=self.drives_pose,
            bone_heads_world=heads_w,
            bone_tails_world=tails_w,
        )
        session.get().publish(res)
        return res


# -- input changes -> cache invalidation ------------------------------------------------
def _action_of(ob):
    adt = getattr(ob, "animation_data", None)
    return adt.action if adt is not None else None


def _key_fingerprint(action) -> dict:
    """(data path, index) -> (frames, co, handles) of every F-curve of an action."""
    out = {}
    for fc in compat.fcurves_read(action):
        kp = fc.keyframe_points
        n = len(kp)
        co = np.empty(2 * n)
        kp.foreach_get("co", co)
        hl = np.empty(2 * n)
        kp.foreach_get("handle_left", hl)
        hr = np.empty(2 * n)
        kp.foreach_get("handle_right", hr)
        ip = np.empty(n, dtype=np.int32)
        kp.foreach_get("interpolation", ip)
        out[(fc.data_path, fc.array_index)] = (co[0::2].copy(), np.concatenate((co, hl, hr)), ip)
    return out


def _first_changed_frame(old: dict, new: dict):
    """Earliest animation frame whose value may differ between two fingerprints, or None.

    A changed key changes the curve from the key before it on (interpolation and handles),
    so the frame of the previous key is returned.
    """
    first = None
    for k in set(old) | set(new):
        a, b = old.get(k), new.get(k)
        if a is not None and b is not None and len(a[0]) == len(b[0]):
            if np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2]):
                continue
            n = len(a[0])
            diff = np.nonzero(
                (a[1].reshape(3, n, 2) != b[1].reshape(3, n, 2)).any(axis=(0, 2)) | (a[2] != b[2])
            )[0]
            i = int(diff[0]) if len(diff) else 0
            frame = float(min(a[0][i], b[0][i]))
            prev = min(float(a[0][i - 1]), float(b[0][i - 1])) if i > 0 else -math.inf
        else:  # keys added or removed (or a curve): from the key before the first change
            fa = a[0] if a is not None else np.empty(0)
            fb = b[0] if b is not None else np.empty(0)
            sa, sb = set(fa.tolist()), set(fb.tolist())
            changed = sorted(sa ^ sb) or sorted(sa | sb)
            frame = changed[0] if changed else -math.inf
            before = [f for f in sorted(sa | sb) if f < frame]
            prev = before[-1] if before else -math.inf
        f = prev if prev > -math.inf else -math.inf
        first = f if first is None else min(first, f)
    return first


class InputWatch:
    """What a rig's evaluation read from the scene: actions (keys), goal and load objects.

    ``changed_from(scene, updated_ids)`` returns the first frame an edit affects (None:
    nothing relevant changed; -inf: everything).
    """

    def __init__(self, obj, scene, rig):
        self.armature = obj.name
        self.rig = rig
        self.objects = {obj.name}
        self.objects.update(t.target_object for t in rig.tasks if t.target_object)
        self.loads = {ld.name for ld in rig.loads}
        self.objects.update(self.loads)
        self.matrices = {}
        self.load_values = {}
        self.actions = {}
        self.unkeyed = {}  # the armature's un-keyed rotation channels: input, never written
        self.snapshot(scene)

    def _objects(self, scene):
        return [ob for name in self.objects if (ob := scene.objects.get(name)) is not None]

    def snapshot(self, scene) -> None:
        self.frame = scene.frame_current
        self.matrices = {ob.name: _matrix_key(ob) for ob in self._objects(scene)}
        arm = scene.objects.get(self.armature)
        self.unkeyed = rig_mapping.read_unkeyed_channels(arm, self.rig) if arm else {}
        self.load_values = {
            ob.name: rig_mapping.load_values_by_hand(ob)
            for ob in self._objects(scene)
            if ob.name in self.loads
        }
        self.actions = {}
        for ob in self._objects(scene):
            act = _action_of(ob)
            self.actions[ob.name] = (
                act.name if act else None,
                _key_fingerprint(act) if act else {},
            )

    def pose_edited(self, obj) -> bool:
        """True when an un-keyed channel differs from the snapshot: a hand edit (live
        evaluation writes no channel, so every difference is the user's)."""
        return _pose_differs(rig_mapping.read_unkeyed_channels(obj, self.rig), self.unkeyed)

    def changed_from(self, scene, updated_ids, current: int):
        first = None

        def at(frame):
            nonlocal first
            first = frame if first is None else min(first, frame)

        names = {getattr(i, "name", None) for i in updated_ids}
        if current != self.frame:
            # The frame changed since the snapshot: keyed goals and loads moved with it
            # (Blender 4.x sends that as a depsgraph update too), which is no edit. Objects
            # without keys do not move with the frame: their snapshot still tells a hand move.
            self.frame = current
            for ob in self._objects(scene):
                if _action_of(ob) is not None:
                    self.matrices[ob.name] = _matrix_key(ob)
        for ob in self._objects(scene):
            act = _action_of(ob)
            old_name, old_fp = self.actions.get(ob.name, (None, {}))
            if (act.name if act else None) != old_name:
                at(-math.inf)  # another action assigned (e.g. a bake or a switch back)
            elif act is not None and (act.name in names or ob.name in names):
                f = _first_changed_frame(old_fp, _key_fingerprint(act))
                if f is not None:
                    at(f)
            if (
                ob.name in self.loads
                and ob.name in names
                and rig_mapping.load_values_by_hand(ob) != self.load_values.get(ob.name)
            ):
                at(-math.inf)  # an un-keyed mass or force edited: every frame changes
            if ob.name == self.armature and ob.name in names and self.pose_edited(ob):
                at(-math.inf)  # an un-keyed channel posed by hand holds on every frame
            if ob.name in names and _matrix_key(ob) != self.matrices.get(ob.name):
                if ob.name == self.armature:
                    at(-math.inf)  # scale and gravity of the whole model
                else:  # a goal or load moved by hand: from here on (every frame if unkeyed)
                    at(current if act is not None else -math.inf)
        if first is not None:
            self.snapshot(scene)
        return first


POSE_TOLERANCE = 1e-6  # radians (channels are float32)


def _pose_differs(a: dict, b: dict) -> bool:
    return any(k in b and abs(v - b[k]) > POSE_TOLERANCE for k, v in a.items())


def _matrix_key(ob) -> tuple:
    if ob.type == "ARMATURE":
        return tuple(round(v, 9) for row in ob.matrix_world for v in row)
    return tuple(round(v, 9) for row in ob.matrix_basis for v in row)


def on_inputs_changed(scene, updated_ids) -> list:
    """Drops cached frames an edit affects; returns [(armature, first frame)] invalidated."""
    sess = session.get()
    done = []
    for name, ev in list(sess.evaluators.items()):
        if scene.objects.get(name) is None:
            continue
        if ev.inputs is None:
            continue
        first = ev.inputs.changed_from(scene, updated_ids, scene.frame_current)
        if first is None:
            continue
        frame = ev.start if first == -math.inf else max(ev.start, int(math.floor(first)))
        ev.drop_from(frame)
        res = sess.result(name)
        if res is not None and res.frame >= frame:
            sess.drop_result(name)
        done.append((name, frame))
        sess.status.message = f"input changed: cache dropped from frame {frame}"
    return done


@persistent
def on_depsgraph_update(scene, depsgraph=None):
    if session.get().is_busy or not session.get().evaluators:
        return
    try:
        ids = [u.id for u in depsgraph.updates] if depsgraph is not None else []
        ids = [getattr(i, "original", i) for i in ids]
        if any(isinstance(i, (bpy.types.Action, bpy.types.Object)) for i in ids):
            on_inputs_changed(scene, ids)
    except Exception as exc:  # a handler must not raise
        print(f"halfjoint: cache invalidation failed: {exc}")


def settings_of(scene):
    return scene.halfjoint


def armature_of(scene):
    """The armature the add-on works on in ``scene`` (core/armature_choice.py), or None."""
    active = bpy.context.view_layer.objects.active if bpy.context.view_layer else None
    return armature_choice.choose_armature(scene.objects, scene.halfjoint.armature, active)


def evaluator(obj, scene) -> RigEvaluator:
    ev = session.get().evaluator(obj.name)
    if ev is None:
        ev = RigEvaluator(obj, scene, settings_of(scene), scene.frame_start)
        session.get().add_evaluator(obj.name, ev)
    return ev


def evaluate_current(scene) -> FrameResult | None:
    """Evaluates the scene's armature at the current frame and shows the result."""
    status = session.get().status
    obj = armature_of(scene)
    if obj is None:
        status.error = "no armature: set one in the Fatigue sidebar tab"
        return None
    ev = evaluator(obj, scene)
    frame = scene.frame_current
    out = ev.compute(frame, obj, scene)
    if out is None:
        return None
    # One way: the solved pose is published (the overlay draws it), never written into the
    # channels the evaluation reads (docs/ADDON.md, "One-way live evaluation").
    status.error = ""
    status.message = f"frame {frame}: max fatigue {float(np.max(out['fatigue'], initial=0)):.3f}"
    return ev.publish(frame, obj, out)


@persistent
def on_frame_change(scene, depsgraph=None):
    if session.get().is_busy or not scene.halfjoint.live:
        return
    try:
        evaluate_current(scene)
    except Exception as exc:  # a handler must not raise: Blender prints and carries on
        session.get().status.error = f"evaluation failed: {exc}"
        print(f"halfjoint: {session.get().status.error}")


@persistent
def on_load(*_args):
    invalidate_all()


@persistent
def on_undo_redo(*_args):
    # Undo swaps the whole file state (actions, keys, pose, inputs) under the cache: the
    # cached frames may belong to a state that no longer exists, so they all go.
    invalidate_all()


def _handler_lists():
    h = bpy.app.handlers
    return (
        (h.frame_change_post, on_frame_change),
        (h.load_post, on_load),
        (h.depsgraph_update_post, on_depsgraph_update),
        (h.undo_post, on_undo_redo),
        (h.redo_post, on_undo_redo),
    )


def register_handlers():
    for lst, fn in _handler_lists():
        if fn not in lst:
            lst.append(fn)


def unregister_handlers():
    for lst, fn in _handler_lists():
        if fn in lst:
            lst.remove(fn)
    invalidate_all()
