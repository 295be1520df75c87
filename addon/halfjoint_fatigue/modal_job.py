"""The modal loop of an operator that runs a frame job in a window (bake, analysis).

A job has ``start()``, ``step(n) -> done``, ``cancel()``, ``progress`` (0..1), ``next_index``
and ``frames``. ``ModalJob`` runs it a few frames per timer tick with a progress bar and a
status line; Esc cancels. The operator mixes it in before ``bpy.types.Operator``, defines
``frames_per_tick`` and the three texts, and ``finished(context, job)`` for the end.
"""


class ModalJob:
    job_name = "job"  # "Halfjoint <job_name>: i/n frames (Esc cancels)"
    cancelled_text = "cancelled"
    failed_text = "failed"  # "<failed_text>: <error>"

    _job = None
    _timer = None

    def finished(self, context, job):
        """The job is done (the timer, progress bar and status line are gone already)."""
        raise NotImplementedError

    def begin_modal(self, context, job):
        """Run ``job`` (started already) from a window timer; the operator's invoke returns this."""
        self._job = job
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.001, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        job = self._job
        if event.type == "ESC":
            job.cancel()
            self._end(context)
            self.report({"INFO"}, self.cancelled_text)
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"RUNNING_MODAL"}
        try:
            if job.step(self.frames_per_tick):
                self._end(context)
                self.finished(context, job)
                return {"FINISHED"}
        except Exception as exc:  # any failure of a step: the job undoes itself, Blender goes on
            job.cancel()
            self._end(context)
            self.report({"ERROR"}, f"{self.failed_text}: {exc}")
            return {"CANCELLED"}
        context.window_manager.progress_update(int(100 * job.progress))
        context.workspace.status_text_set(
            f"Halfjoint {self.job_name}: {job.next_index}/{len(job.frames)} frames (Esc cancels)"
        )
        return {"RUNNING_MODAL"}
