"""Operators under ``bpy.ops.halfjoint.*``: evaluate, bake (modal / background), switch action."""

import bpy

from . import bake, evaluation, native, session
from .modal_job import ModalJob


def _armature(context):
    return evaluation.armature_of(context.scene)


def _need_native(op) -> bool:
    if native.load() is None:
        op.report({"ERROR"}, native.error)
        return False
    return True


class HALFJOINT_OT_evaluate(bpy.types.Operator):
    """Evaluate fatigue at the current frame (computing forward from the cache)"""

    bl_idname = "halfjoint.evaluate"
    bl_label = "Evaluate Fatigue"

    def execute(self, context):
        if not _need_native(self):
            return {"CANCELLED"}
        try:
            res = evaluation.evaluate_current(context.scene)
        except (ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if res is None:
            self.report({"WARNING"}, session.get().status.error or "frame before the start")
        return {"FINISHED"}


class HALFJOINT_OT_invalidate(bpy.types.Operator):
    """Drop every cached frame (recompute from the start)"""

    bl_idname = "halfjoint.invalidate"
    bl_label = "Reset Fatigue Cache"

    def execute(self, context):
        evaluation.invalidate_all()
        return {"FINISHED"}


class HALFJOINT_OT_bake(ModalJob, bpy.types.Operator):
    """Bake solved rotations into a new action and fatigue into keyed bone properties"""

    bl_idname = "halfjoint.bake"
    bl_label = "Bake Fatigue"
    bl_options = {"REGISTER", "UNDO"}

    frame_start: bpy.props.IntProperty(name="Start", default=-1, description="-1: scene start")
    frame_end: bpy.props.IntProperty(name="End", default=-1, description="-1: scene end")
    frames_per_tick: bpy.props.IntProperty(name="Frames per tick", default=10, min=1)

    job_name = "bake"
    cancelled_text = "bake cancelled; nothing changed"
    failed_text = "bake failed, nothing changed"

    def _make_job(self, context):
        scene = context.scene
        a = scene.frame_start if self.frame_start < 0 else self.frame_start
        b = scene.frame_end if self.frame_end < 0 else self.frame_end
        return bake.BakeJob(scene, _armature(context), a, b)

    def execute(self, context):
        # Background / scripted: synchronous, progress lines on stdout.
        if not _need_native(self):
            return {"CANCELLED"}
        try:
            job = self._make_job(context)
            job.run(report=print)
        except (ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"baked {len(job.frames)} frames into {job.action.name}")
        return {"FINISHED"}

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        if not _need_native(self):
            return {"CANCELLED"}
        try:
            job = self._make_job(context)
            job.start()
        except (ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self.begin_modal(context, job)

    def finished(self, context, job):
        job.finish()
        self.report({"INFO"}, f"baked {len(job.frames)} frames into {job.action.name}")


class HALFJOINT_OT_use_original_action(bpy.types.Operator):
    """Switch the armature back to the action the bake started from"""

    bl_idname = "halfjoint.use_original_action"
    bl_label = "Use Original Action"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = _armature(context)
        if obj is None:
            return {"CANCELLED"}
        bake.use_original_action(obj)
        evaluation.invalidate_all()
        return {"FINISHED"}


class HALFJOINT_OT_export_report(bpy.types.Operator):
    """Write fatigue.csv, summary.json and fatigue.png of the last bake to a folder"""

    bl_idname = "halfjoint.export_report"
    bl_label = "Export Report"

    directory: bpy.props.StringProperty(name="Folder", subtype="DIR_PATH")

    @classmethod
    def poll(cls, context):
        obj = _armature(context)
        return obj is not None and obj.name in bake.last_records

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        from .core import reports

        obj = _armature(context)
        rec = bake.last_records.get(obj.name) if obj is not None else None
        if rec is None:
            self.report({"ERROR"}, "no bake to export: bake first")
            return {"CANCELLED"}
        if not self.directory:
            self.report({"ERROR"}, "choose a folder")
            return {"CANCELLED"}
        out = bpy.path.abspath(self.directory)
        try:
            paths = reports.write_all(rec, out)
        except OSError as exc:
            self.report({"ERROR"}, f"cannot write the report: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"wrote {', '.join(sorted(paths.values()))}")
        return {"FINISHED"}


CLASSES = (
    HALFJOINT_OT_evaluate,
    HALFJOINT_OT_invalidate,
    HALFJOINT_OT_bake,
    HALFJOINT_OT_use_original_action,
    HALFJOINT_OT_export_report,
)
