"""The add-on's session (addon/halfjoint_fatigue/session.py, bpy-free): the busy state
nests, results reach every subscriber at once, and one failing subscriber stops no other."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "addon"))
from halfjoint_fatigue import session as session_module  # noqa: E402


class Result:
    def __init__(self, armature, frame):
        self.armature, self.frame = armature, frame


def test_busy_nests_and_ends_on_error():
    s = session_module.Session()
    assert not s.is_busy
    with s.busy():
        with s.busy():
            assert s.is_busy
        assert s.is_busy  # the outer block still holds it
    assert not s.is_busy
    try:
        with s.busy():
            raise RuntimeError("a failed frame")
    except RuntimeError:
        pass
    assert not s.is_busy


def test_publish_reaches_subscribers_in_order_of_events():
    s = session_module.Session()
    seen = []
    s.subscribe(lambda kind, name: seen.append((kind, name, s.result("Rig"))))
    r = Result("Rig", 12)
    s.publish(r)
    assert seen == [(session_module.PUBLISHED, "Rig", r)]  # the result is there already
    s.drop_result("Rig")
    s.drop_result("Rig")  # nothing left: no second event
    assert seen[1:] == [(session_module.CLEARED, "Rig", None)]
    s.clear()  # no results: nothing to announce
    assert len(seen) == 2


def test_clear_drops_evaluators_and_results():
    s = session_module.Session()
    s.add_evaluator("Rig", object())
    s.publish(Result("Rig", 3))
    events = []
    s.subscribe(lambda kind, name: events.append(kind))
    s.clear()
    assert s.evaluator("Rig") is None and s.result("Rig") is None
    assert events == [session_module.CLEARED]


def test_a_failing_subscriber_stops_no_other(capsys):
    s = session_module.Session()
    got = []

    def broken(kind, name):
        raise ValueError("broken subscriber")

    s.subscribe(broken)
    s.subscribe(lambda kind, name: got.append(name))
    s.publish(Result("Rig", 1))
    assert got == ["Rig"]
    assert "broken subscriber" in capsys.readouterr().out
    s.unsubscribe(broken)
    s.publish(Result("Rig", 2))
    assert got == ["Rig", "Rig"]
