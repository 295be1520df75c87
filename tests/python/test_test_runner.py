"""The test command's engine (scripts/testing/runner.py): order, prerequisites, outcomes."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

from testing import runner  # noqa: E402
from testing.runner import FAIL, PASS, SKIP, Background, Stage  # noqa: E402


def _ctx(tmp_path):
    return runner.Context(
        root=tmp_path, build=tmp_path, sanitize_dir=tmp_path, artifacts=tmp_path, jobs=1
    )


def _stage(name, outcome, calls, needs=()):
    def run(ctx):
        calls.append(name)
        if isinstance(outcome, Exception):
            raise outcome
        return outcome

    return Stage(name, run, f"the {name} stage", needs=tuple(needs))


def _results(rows):
    return {r.name: (r.outcome.status, r.outcome.note) for r in rows}


def test_failed_prerequisite_holds_back_its_dependants_only(tmp_path):
    calls = []
    stages = [
        _stage("build", runner.failed("compiler error"), calls),
        _stage("native", runner.passed(), calls, needs=["build"]),
        _stage("report", runner.passed(), calls, needs=["native"]),
        _stage("lint", runner.passed(), calls),
    ]
    rows = runner.run_stages(_ctx(tmp_path), stages, [], None, "")
    assert calls == ["build", "lint"]
    assert _results(rows) == {
        "build": (FAIL, "compiler error"),
        "native": (SKIP, "needs build, which FAILED"),
        "report": (SKIP, "needs native, which was held back"),
        "lint": (PASS, ""),
    }
    assert runner.print_summary(rows, 0.0) == 1


def test_unwanted_prerequisite_does_not_hold_back(tmp_path):
    calls = []
    stages = [
        _stage("build", runner.failed("not run anyway"), calls),
        _stage("native", runner.passed(), calls, needs=["build"]),
    ]
    rows = runner.run_stages(_ctx(tmp_path), stages, [], {"native"}, "not in --stages")
    assert calls == ["native"]
    assert _results(rows) == {"build": (SKIP, "not in --stages"), "native": (PASS, "")}


def test_a_stage_that_raises_fails_and_the_run_goes_on(tmp_path):
    calls = []
    stages = [_stage("a", ValueError("bad table"), calls), _stage("b", runner.passed(), calls)]
    rows = runner.run_stages(_ctx(tmp_path), stages, [], None, "")
    assert _results(rows) == {"a": (FAIL, "ValueError: bad table"), "b": (PASS, "")}


@pytest.mark.parametrize(
    "stages, message",
    [
        ([Stage("a", None, ""), Stage("a", None, "")], "appears twice"),
        ([Stage("a", None, "", needs=("b",)), Stage("b", None, "")], "not an earlier stage"),
    ],
)
def test_table_errors(tmp_path, stages, message):
    with pytest.raises(ValueError, match=message):
        runner.run_stages(_ctx(tmp_path), stages, [], None, "")


def test_background_starts_after_its_stage_and_stops_at_the_end(tmp_path):
    events = []
    stages = [_stage("setup", runner.passed(), events), _stage("build", runner.passed(), events)]
    bg = Background(
        "prep",
        after="setup",
        start=lambda ctx, chosen: events.append(("start", sorted(chosen))),
        stop=lambda ctx: events.append("stop"),
    )
    runner.run_stages(_ctx(tmp_path), stages, [bg], None, "")
    assert events == ["setup", ("start", ["build", "setup"]), "build", "stop"]


def test_background_after_an_unwanted_stage_starts_first(tmp_path):
    events = []
    stages = [_stage("setup", runner.passed(), events), _stage("build", runner.passed(), events)]
    bg = Background(
        "prep",
        "setup",
        lambda ctx, chosen: events.append("start"),
        lambda ctx: events.append("stop"),
    )
    runner.run_stages(_ctx(tmp_path), stages, [bg], {"build"}, "")
    assert events == ["start", "build", "stop"]


def test_the_real_table_is_consistent():
    from testing.stages import STAGES

    runner.check_table(STAGES)
    names = [st.name for st in STAGES]
    # The stages the README and CI rely on, in their order.
    expected = "setup build native bench sanitize-build sanitize-native fuzz python blender overlay"
    expected += " blender43 overlay43 blender52 overlay52"
    assert [n for n in names if n in expected.split()] == expected.split()
