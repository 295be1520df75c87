"""Operator "Analyse Animation" (``halfjoint.analyse_animation``) and its sidebar panel.

Analyses the active armature's action over the scene's frame range (analysis.AnalysisJob):
modal in a window (progress bar, Esc cancels, nothing in the file changes either way),
synchronous in ``--background``. The result (contacts per frame, the reports' record) is
kept in ``analysis.last_results``; the panel shows the contacts at the current frame and
contacts_overlay.py marks the feet in contact in the viewport.
"""

import bpy

from . import analysis, native
from .core import armature_choice
from .modal_job import ModalJob

last_jobs: dict = {}  # armature name -> finished AnalysisJob (export, panel)


def _armature(context):
    """The active armature (the operator analyses it), else the add-on's one rule
    (core/armature_choice.py: the armature named in the settings, the scene's only one)."""
    obj = context.active_object
    if obj is not None and obj.type == "ARMATURE":
        return obj
    props = getattr(context.scene, "halfjoint", None)
    return armature_choice.choose_armature(context.scene.objects, getattr(props, "armature", None))


class HALFJOINT_OT_analyse_animation(ModalJob, bpy.types.Operator):
    """Analyse the active armature's animation: foot contacts, static (or, with Dynamics,
    inverse-dynamics) torques and fatigue in the clip's own time, without changing the pose
    or the action"""

    bl_idname = "halfjoint.analyse_animation"
    bl_label = "Analyse Animation"

    frame_step: bpy.props.IntProperty(name="Step", default=1, min=1, description="Every N-th frame")
    frames_per_tick: bpy.props.IntProperty(name="Frames per tick", default=200, min=1)
    dynamics: bpy.props.BoolProperty(
        name="Dynamics",
        default=False,
        description="Torques with the segments' accelerations (inverse dynamics) instead of "
        "the static ones; the ground reaction from the body's momentum",
    )
    dynamics_window: bpy.props.IntProperty(
        name="Dynamics window",
        default=0,
        min=0,
        description="Frames of the smoothing differentiator (odd, at least 5); 0: the odd "
        "number nearest 0.1 s of the clip (13 at 120 fps)",
    )

    job_name, cancelled_text, failed_text = "analysis", "analysis cancelled", "analysis failed"

    @classmethod
    def poll(cls, context):
        return _armature(context) is not None

    def _make_job(self, context):
        scene = context.scene
        return analysis.AnalysisJob(
            scene, _armature(context), scene.frame_start, scene.frame_end, self.frame_step,
            dynamics=self.dynamics, dynamics_window=self.dynamics_window,
        )  # fmt: skip

    def _done(self, job):
        job.finish()
        last_jobs[job.obj.name] = job
        n = len(job.result.frames)
        flight = job.result.phases.count("flight")
        kind = "dynamics" if job.dynamics else "statics"
        self.report({"INFO"}, f"analysed {n} frames of {job.obj.name} ({kind}; {flight} in flight)")

    def execute(self, context):
        if native.load() is None:
            self.report({"ERROR"}, native.error)
            return {"CANCELLED"}
        try:
            job = self._make_job(context)
            job.start()
            while not job.done:
                job.step(500)
                print(f"halfjoint analyse: {job.next_index}/{len(job.frames)} frames")
        except (ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._done(job)
        return {"FINISHED"}

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        if native.load() is None:
            self.report({"ERROR"}, native.error)
            return {"CANCELLED"}
        try:
            job = self._make_job(context)
            job.start()
        except (ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self.begin_modal(context, job)

    def finished(self, context, job):
        self._done(job)
        for area in context.screen.areas if context.screen else ():
            area.tag_redraw()


class HALFJOINT_PT_contacts(bpy.types.Panel):
    """Foot contacts of the last analysis at the current frame."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Fatigue"
    bl_label = "Motion Analysis"
    bl_idname = "HALFJOINT_PT_contacts"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        row = layout.row(align=True)
        row.operator(HALFJOINT_OT_analyse_animation.bl_idname)
        row.operator(HALFJOINT_OT_analyse_animation.bl_idname, text="Dynamics").dynamics = True
        obj = _armature(context)
        res = analysis.last_results.get(obj.name) if obj is not None else None
        if res is None:
            layout.label(text="No analysis yet")
            return
        frame = context.scene.frame_current
        i = res.index(frame)
        if i is None:
            layout.label(text=f"Frame {frame}: outside the analysed frames")
            return
        col = layout.column(align=True)
        col.label(text=f"Frame {res.frames[i]}  t = {res.time_s[i]:.3f} s  {res.phases[i]}")
        for side in ("L", "R"):
            heel = bool(res.touching[(side, "heel")][i])
            ball = bool(res.touching[(side, "ball")][i])
            state = (
                "heel + ball" if heel and ball else "heel" if heel else "ball" if ball else "off"
            )
            how = {"keyed": " (keyed support)", "set": " (support set)"}.get(
                res.overridden.get(side), ""
            )
            col.label(
                text=f"{res.foot_bones[side]}: {state}{how}",
                icon="CHECKBOX_HLT" if heel or ball else "CHECKBOX_DEHLT",
            )
        col.label(text=f"Floor at z = {res.floor_z:.3f} m")
        layout.label(text="Override: key the foot bone's Support")


CLASSES = (HALFJOINT_OT_analyse_animation, HALFJOINT_PT_contacts)
