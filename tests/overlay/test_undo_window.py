"""The bake operator in a REAL Blender window (Xvfb): modal run, Esc, undo and redo.

    xvfb-run -a -s "-screen 0 1280x720x24" blender --factory-startup --enable-event-simulate \
        --python-exit-code 1 --python tests/overlay/test_undo_window.py

(scripts/test.sh runs it with the other window tests.) In ``--background`` modal operators
never run and ``ed.undo`` has no window to work in, so this is where the UI contract of the
bake is checked on the sample arm scene (its IK goal makes the bake solve the pose):

1. the bake started as the UI starts it (``INVOKE_DEFAULT``) runs modally; an Esc pressed
   while it computes (``Window.event_simulate``, hence ``--enable-event-simulate``) cancels
   it and leaves every action, key, pose channel and property bit-identical;
2. a bake run to the end assigns a new action and keyed fatigue properties; Edit > Undo
   gives back the file exactly as before it (the baked action gone), Redo the bake again;
3. live evaluation works after the undo (its cache was dropped, not left stale).
"""

import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import window_harness as wh  # noqa: E402

SCENE = os.path.join(wh.ROOT, "sample_scenes", "arm_lift.blend")
RIG = "ArmRig"
BAKE_END = 72  # frames 1..72 for the bake run to the end
calls = {"step": 0, "cancel": 0, "finish": 0}
state = {}


def instrument_bake_job():
    """Counts BakeJob.step/cancel/finish calls (the real methods still run)."""
    from halfjoint_fatigue import bake

    for name in calls:
        real = getattr(bake.BakeJob, name)

        def counted(self, *args, _real=real, _name=name, **kwargs):
            calls[_name] += 1
            return _real(self, *args, **kwargs)

        setattr(bake.BakeJob, name, counted)


def _value(v):
    for attr in ("to_dict", "to_list"):
        if hasattr(v, attr):
            return getattr(v, attr)()
    return v


def fingerprint():
    """Everything a bake may touch, exactly (raw key bytes, not rounded values)."""
    from halfjoint_fatigue import compat

    arm = bpy.data.objects[RIG]
    adt = arm.animation_data
    actions = {}
    for a in bpy.data.actions:
        curves = []
        for fc in compat.fcurves_read(a):
            kp = fc.keyframe_points
            arrays = []
            for prop, size in (("co", 2), ("handle_left", 2), ("handle_right", 2)):
                buf = np.empty(size * len(kp), dtype=np.float32)
                kp.foreach_get(prop, buf)
                arrays.append(buf.tobytes())
            ip = np.empty(len(kp), dtype=np.int32)
            kp.foreach_get("interpolation", ip)
            curves.append((fc.data_path, fc.array_index, *arrays, ip.tobytes()))
        props = {k: repr(_value(a[k])) for k in a.keys()}
        actions[a.name] = (sorted(curves), a.use_fake_user, props)
    pose = []
    for pb in arm.pose.bones:
        channels = (
            pb.location,
            pb.rotation_quaternion,
            pb.rotation_euler,
            pb.rotation_axis_angle,
            pb.scale,
        )
        pose.append(
            (
                pb.name,
                np.array([v for c in channels for v in c], dtype=np.float32).tobytes(),
                {k: repr(_value(pb[k])) for k in pb.keys()},
                tuple(c.mute for c in pb.constraints),
            )
        )
    return {
        "assigned": adt.action.name if adt is not None and adt.action is not None else None,
        "actions": actions,
        "pose": pose,
        "armature_props": {k: repr(_value(arm[k])) for k in arm.keys()},
        "objects": sorted(o.name for o in bpy.data.objects),
        "frame": bpy.context.scene.frame_current,
    }


def differences(a, b) -> list:
    return [k for k in a if a[k] != b.get(k)]


def _ctx():
    window, area, region = wh.view3d()
    return bpy.context.temp_override(window=window, area=area, region=region)


# --------------------------------------------------------------------------- steps
def setup():
    bpy.ops.wm.open_mainfile(filepath=SCENE)
    scene = bpy.context.scene
    scene.halfjoint.armature = bpy.data.objects[RIG]
    # Live evaluation on, as an animator works: the bake and the undo must cope with its
    # cache and with the solved pose it shows.
    scene.halfjoint.live = True
    scene.frame_set(30)
    instrument_bake_job()


def step_start_long_bake():
    state["before"] = fingerprint()
    scene = bpy.context.scene
    with _ctx():
        rc = bpy.ops.halfjoint.bake(
            "INVOKE_DEFAULT",
            frame_start=scene.frame_start,
            frame_end=scene.frame_end,
            frames_per_tick=1,
        )
    wh.check(rc == {"RUNNING_MODAL"}, f"the bake runs modally in the UI ({rc})")


def step_press_esc_while_computing():
    if calls["step"] < 2:
        return False  # let it compute a few frames first
    window = wh.view3d()[0]
    window.event_simulate(type="ESC", value="PRESS")
    window.event_simulate(type="ESC", value="RELEASE")
    state["steps_at_esc"] = calls["step"]
    return True


def step_check_cancelled():
    if calls["cancel"] == 0 and calls["finish"] == 0:
        return False
    n_frames = bpy.context.scene.frame_end - bpy.context.scene.frame_start + 1
    wh.check(calls["cancel"] == 1 and calls["finish"] == 0, f"Esc cancelled the bake ({calls})")
    wh.check(
        0 < state["steps_at_esc"] < n_frames,
        f"it was cancelled mid-way ({state['steps_at_esc']} of {n_frames} frames computed)",
    )
    diff = differences(state["before"], fingerprint())
    wh.check(not diff, f"after Esc everything is bit-identical (differs: {diff})")
    return True


def step_start_short_bake():
    calls.update(step=0, cancel=0, finish=0)
    with _ctx():
        rc = bpy.ops.halfjoint.bake(
            "INVOKE_DEFAULT", frame_start=1, frame_end=BAKE_END, frames_per_tick=8
        )
    wh.check(rc == {"RUNNING_MODAL"}, f"the second bake runs modally ({rc})")


def step_check_baked():
    if calls["finish"] == 0 and calls["cancel"] == 0:
        return False
    arm = bpy.data.objects[RIG]
    action = arm.animation_data.action
    wh.check(calls["finish"] == 1, f"the bake finished ({calls})")
    wh.check(
        action is not None and action.name.endswith(".halfjoint"),
        f"a new action is assigned ({action.name if action else None})",
    )
    fatigue_props = [k for pb in arm.pose.bones for k in pb.keys() if k.startswith("hj_fatigue_")]
    wh.check(len(fatigue_props) > 0, f"keyed fatigue properties ({len(fatigue_props)})")
    state["baked"] = fingerprint()
    state["baked_action"] = action.name if action else None
    wh.check(differences(state["before"], state["baked"]) != [], "the bake changed the file")
    return True


def step_undo():
    from halfjoint_fatigue import session

    bpy.context.scene.frame_set(40)  # live: the cache holds frames computed with the bake
    wh.check(bool(session.get().evaluators), "live evaluation has a cache before the undo")
    with _ctx():
        rc = bpy.ops.ed.undo()
    wh.check(rc == {"FINISHED"}, f"Edit > Undo ran ({rc})")


def step_check_undone():
    from halfjoint_fatigue import session

    wh.check(not session.get().evaluators, "undo dropped the evaluation cache")
    bpy.context.scene.frame_set(state["before"]["frame"])
    diff = differences(state["before"], fingerprint())
    wh.check(not diff, f"undo gives back the file bit-identical (differs: {diff})")
    wh.check(
        state["baked_action"] not in bpy.data.actions,
        f"the baked action {state['baked_action']!r} is gone after undo",
    )


def step_redo():
    with _ctx():
        rc = bpy.ops.ed.redo()
    wh.check(rc == {"FINISHED"}, f"Edit > Redo ran ({rc})")


def step_check_redone():
    diff = differences(state["baked"], fingerprint())
    wh.check(not diff, f"redo gives back the bake (differs: {diff})")
    with _ctx():
        bpy.ops.ed.undo()


def step_live_after_undo():
    from halfjoint_fatigue import evaluation, session

    scene = bpy.context.scene
    wh.check(
        fingerprint()["assigned"] == state["before"]["assigned"], "undone again: original action"
    )
    scene.halfjoint.live = True
    scene.frame_set(100)
    res = evaluation.last_result(bpy.data.objects[RIG])
    wh.check(
        res is not None and res.frame == 100 and float(np.max(res.fatigue)) > 0.0,
        f"live evaluation after undo (frame {getattr(res, 'frame', None)}, "
        f"error {session.get().status.error!r})",
    )


def main():
    if not bpy.app.use_event_simulate:
        wh.die(2, "run Blender with --enable-event-simulate (Esc is simulated)")
    wh.start(
        setup,
        [
            step_start_long_bake,
            step_press_esc_while_computing,
            step_check_cancelled,
            step_start_short_bake,
            step_check_baked,
            step_undo,
            step_check_undone,
            step_redo,
            step_check_redone,
            step_live_after_undo,
            wh.finish,
        ],
        delay=0.3,
    )


main()
