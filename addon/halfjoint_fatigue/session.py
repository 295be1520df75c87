"""The add-on's session: everything it keeps between Blender events, in one object.

The pattern is Molecular Nodes' session: one object owns the add-on's run-time state and
every module asks it instead of keeping module globals of its own. Here it holds

- ``evaluators``: armature name -> RigEvaluator (the cached simulation of a rig),
- ``results``: armature name -> FrameResult (the last evaluated frame of a rig),
- ``status``: the last message and error, for the panel and the operators,
- the busy state: ``with session.busy():`` around the add-on's own frame changes and
  writes, so that the handlers know those are no user edits.

Evaluation *publishes* a result (``publish``) and *clears* results (``drop_result``,
``clear``); the overlay and the panel *subscribe* (``subscribe``) and are called back at
once, so nothing polls and nothing depends on the order of Blender's handlers. A change of
a drawing setting is announced the same way (``announce("overlay_settings")``), so the
overlay's settings do not import the overlay.

bpy-free on purpose: it imports nothing of the add-on, so every module may import it.
"""

from contextlib import contextmanager
from dataclasses import dataclass

# Kinds of events subscribers receive: a result published, results dropped, a setting of
# the drawing changed.
PUBLISHED = "published"
CLEARED = "cleared"
OVERLAY_SETTINGS = "overlay_settings"


@dataclass
class Status:
    message: str = ""
    error: str = ""


class Session:
    def __init__(self):
        self.evaluators: dict = {}
        self.results: dict = {}
        self.status = Status()
        self._busy_depth = 0
        self._subscribers: list = []

    # -- busy ------------------------------------------------------------------------
    @contextmanager
    def busy(self):
        """The add-on itself changes frames or writes: handlers let these events pass."""
        self._busy_depth += 1
        try:
            yield self
        finally:
            self._busy_depth -= 1

    @property
    def is_busy(self) -> bool:
        return self._busy_depth > 0

    # -- evaluators --------------------------------------------------------------------
    def evaluator(self, name: str):
        return self.evaluators.get(name)

    def add_evaluator(self, name: str, evaluator) -> None:
        self.evaluators[name] = evaluator

    # -- results -----------------------------------------------------------------------
    def result(self, name: str):
        """The last published FrameResult of an armature, or None."""
        return self.results.get(name)

    def publish(self, result) -> None:
        self.results[result.armature] = result
        self.announce(PUBLISHED, result.armature)

    def drop_result(self, name: str) -> None:
        if self.results.pop(name, None) is not None:
            self.announce(CLEARED, name)

    def clear(self) -> None:
        """Every evaluator and result goes (a settings change, a file load, an undo)."""
        had = bool(self.results)
        self.evaluators.clear()
        self.results.clear()
        if had:
            self.announce(CLEARED, None)

    # -- events ------------------------------------------------------------------------
    def subscribe(self, callback) -> None:
        """``callback(kind, armature_name_or_None)`` after every event."""
        if callback not in self._subscribers:
            self._subscribers.append(callback)

    def unsubscribe(self, callback) -> None:
        if callback in self._subscribers:
            self._subscribers.remove(callback)

    def announce(self, kind: str, name=None) -> None:
        for callback in list(self._subscribers):
            try:
                callback(kind, name)
            except Exception as exc:  # one subscriber's failure must not stop the others
                print(f"halfjoint: {getattr(callback, '__name__', callback)} failed: {exc}")


_session = Session()


def get() -> Session:
    """The add-on's session (one per Blender process, alive while the add-on is loaded)."""
    return _session


def busy():
    """``with session.busy():`` — shorthand for ``get().busy()``."""
    return _session.busy()
