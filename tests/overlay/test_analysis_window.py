"""Analyse Animation in a REAL Blender window (Xvfb): modal with progress, Esc, the marks.

    xvfb-run -a -s "-screen 0 1280x720x24" blender --factory-startup --enable-event-simulate \
        --python-exit-code 1 --python tests/overlay/test_analysis_window.py

1. started as the UI starts it (``INVOKE_DEFAULT``) the operator runs modally over several
   timer ticks and leaves every pose channel and the frame as they were;
2. an Esc while it computes cancels it: no new result;
3. the viewport draws a ring under each foot point in contact (contacts_overlay's own draw
   handler) at a standing frame, none in a flight frame.
"""

import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import window_harness as wh  # noqa: E402

CLIP = "/usr/share/assimp/models/BVH/01_01.bvh"
state = {}


def _pose(obj):
    return [(pb.name, tuple(pb.location), tuple(pb.rotation_euler)) for pb in obj.pose.bones]


def setup():
    pass


def load():
    # In a timer, with the window up: the BVH importer needs a window context.
    from halfjoint_fatigue import motion_import

    with open(CLIP) as fh:
        lines = fh.read().splitlines()
    i = lines.index("MOTION")
    path = os.path.join(wh.ARTIFACTS, "analysis_window_clip.bvh")
    with open(path, "w") as fh:
        fh.write(
            "\n".join(
                lines[: i + 1] + ["Frames: 480", "Frame Time: .0083333"] + lines[i + 3 : i + 483]
            )
            + "\n"
        )
    info = motion_import.import_bvh(path)
    obj = bpy.data.objects[info.armature]
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = info.frame_start, info.frame_end
    wh.view3d()[0].view_layer.objects.active = obj  # the window's view layer
    state["obj"] = obj.name
    bpy.context.scene.frame_set(50)
    state["pose"] = _pose(obj)


def _invoke(**kw):
    window, area, region = wh.view3d()
    with bpy.context.temp_override(window=window, area=area, region=region):
        return bpy.ops.halfjoint.analyse_animation("INVOKE_DEFAULT", **kw)


def start_modal():
    from halfjoint_fatigue import analysis

    analysis.last_results.clear()
    # Count the job's steps: one per modal timer tick. (The harness's own polls say nothing
    # about that: a fast machine finishes all ticks before the first poll.)
    steps = state["steps"] = []
    original = state["original_step"] = analysis.AnalysisJob.step

    def counted_step(job, n_frames=1):
        steps.append(n_frames)
        return original(job, n_frames)

    analysis.AnalysisJob.step = counted_step
    r = _invoke(frames_per_tick=50)
    wh.check(r == {"RUNNING_MODAL"}, f"Analyse Animation runs modally ({r})")


def wait_modal():
    from halfjoint_fatigue import analysis

    if state["obj"] not in analysis.last_results:
        return False
    analysis.AnalysisJob.step = state["original_step"]
    res = analysis.last_results[state["obj"]]
    wh.check(len(res.frames) == 480, f"all 480 frames analysed ({len(res.frames)})")
    steps = state["steps"]
    wh.check(
        len(steps) >= 10 and set(steps) == {50},
        f"over several modal ticks, 50 frames each ({len(steps)} steps: {sorted(set(steps))})",
    )
    obj = bpy.data.objects[state["obj"]]
    wh.check(_pose(obj) == state["pose"], "pose channels unchanged")
    wh.check(bpy.context.scene.frame_current == 50, "current frame unchanged")
    state["result"] = res
    return True


def start_and_escape():
    r = _invoke(frames_per_tick=1)
    wh.check(r == {"RUNNING_MODAL"}, "second run modal")
    window = bpy.context.window_manager.windows[0]
    window.event_simulate(type="ESC", value="PRESS")
    window.event_simulate(type="ESC", value="RELEASE")


def after_escape():
    from halfjoint_fatigue import analysis

    wh.check(analysis.last_results.get(state["obj"]) is state["result"], "Esc: no new result")


def show_standing():
    res = state["result"]
    f = next(f for f, p in zip(res.frames, res.phases, strict=True) if p == "double" and f > 20)
    bpy.context.scene.frame_set(f)
    from halfjoint_fatigue import contacts_overlay

    state["draws"] = contacts_overlay.stats["draws"]
    _, area, _ = wh.view3d()
    area.tag_redraw()


def check_marks():
    from halfjoint_fatigue import contacts_overlay

    s = contacts_overlay.stats
    if s["draws"] <= state["draws"]:
        _, area, _ = wh.view3d()
        area.tag_redraw()
        return False
    wh.check(s["error"] == "", f"draw without error ({s['error']})")
    n = len(contacts_overlay.marks(bpy.context.scene))
    wh.check(2 <= n <= 4 and s["segments"] == n * contacts_overlay.RING_SEGMENTS,
             f"{n} rings drawn ({s['segments']} segments)")  # fmt: skip
    return True


def flight_has_no_marks():
    from halfjoint_fatigue import contacts_overlay

    res = state["result"]
    flights = [f for f, p in zip(res.frames, res.phases, strict=True) if p == "flight" and f > 20]
    if flights:
        bpy.context.scene.frame_set(flights[len(flights) // 2])
        wh.check(contacts_overlay.marks(bpy.context.scene) == [], "no marks in flight")
    wh.finish()


wh.start(
    setup,
    [
        load,
        start_modal,
        wait_modal,
        start_and_escape,
        after_escape,
        show_standing,
        check_marks,
        flight_has_no_marks,
    ],
)
