"""The engine of the test command: runs a table of stages, times them, prints the summary.

A stage is one entry of ``stages.STAGES``: a name, a one-line doc, the stages it needs and a
function ``run(ctx) -> Outcome``. Every wanted stage runs even when an earlier one failed,
except that a stage whose prerequisite FAILED (or was itself held back) is SKIP with that
reason: its result would only repeat the failure. A prerequisite that is not wanted
(``--stages``) does not hold anything back: the developer asked for a stage on the build
already there.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

PASS, SKIP, FAIL = "PASS", "SKIP", "FAIL"


@dataclass(frozen=True)
class Outcome:
    status: str  # PASS, SKIP or FAIL
    note: str = ""


def passed(note: str = "") -> Outcome:
    return Outcome(PASS, note)


def skipped(note: str) -> Outcome:
    return Outcome(SKIP, note)


def failed(note: str) -> Outcome:
    return Outcome(FAIL, note)


def by_exit_code(rc: int, note: str = "") -> Outcome:
    """0 is PASS; anything else FAIL with ``note`` (default: the exit code)."""
    if rc == 0:
        return passed(note)
    return failed(note or f"exit code {rc}")


def pytest_outcome(rc: int) -> Outcome:
    """pytest's exit code: 0 ok; 5 = no tests collected, a failure where tests are expected."""
    if rc == 5:
        return failed("pytest collected no tests")
    return by_exit_code(rc)


@dataclass(frozen=True)
class Stage:
    name: str
    run: Callable[[Context], Outcome]
    doc: str
    needs: tuple[str, ...] = ()


@dataclass(frozen=True)
class Background:
    """Work started in the background once stage ``after`` has run (at once if that stage is
    not wanted): ``start(ctx, chosen)`` starts it, ``stop(ctx)`` ends whatever still runs when
    the test command exits. The stages that need its result wait for it themselves."""

    name: str
    after: str
    start: Callable[[Context, set[str]], None]
    stop: Callable[[Context], None]


@dataclass
class Context:
    """What every stage may use: the checkout, the build folders, a command runner."""

    root: Path
    build: Path
    sanitize_dir: Path
    artifacts: Path
    jobs: int
    python: str = "/usr/bin/python3"
    results: dict[str, Outcome] = field(default_factory=dict)
    # Background jobs (e.g. the chroots' preparation) keyed by name; see chroots.py.
    background: dict[str, object] = field(default_factory=dict)

    def run(
        self,
        cmd: Sequence[str | os.PathLike],
        env: dict[str, str] | None = None,
        capture: bool = False,
        stdin_null: bool = True,
    ) -> tuple[int, str]:
        """Run ``cmd`` in the checkout with ``env`` added to ours; its output goes to ours.

        With ``capture`` the output is also returned (stdout and stderr as one text, line by
        line as it comes, so a long stage still shows progress).
        """
        full_env = {**os.environ, **(env or {})}
        stdin = subprocess.DEVNULL if stdin_null else None
        argv = [str(a) for a in cmd]
        if not capture:
            sys.stdout.flush()
            return subprocess.run(argv, cwd=self.root, env=full_env, stdin=stdin).returncode, ""
        lines = []
        with subprocess.Popen(
            argv,
            cwd=self.root,
            env=full_env,
            stdin=stdin,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            errors="replace",
        ) as proc:
            assert proc.stdout is not None
            for line in proc.stdout:
                sys.stdout.write(line)
                lines.append(line)
            rc = proc.wait()
        sys.stdout.flush()
        return rc, "".join(lines)


def log(msg: str) -> None:
    print(f"[halfjoint] {msg}", flush=True)


def header(name: str) -> None:
    print(f"\n==================== {name} ====================", flush=True)


def fmt_secs(secs: float) -> str:
    s = int(round(secs))
    return f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


def quote(cmd: Sequence[str | os.PathLike]) -> str:
    return shlex.join(str(a) for a in cmd)


@dataclass
class Row:
    name: str
    outcome: Outcome
    secs: float
    held_back: bool = False  # SKIP because a prerequisite failed


def check_table(stages: Sequence[Stage]) -> None:
    """Names unique; every prerequisite an earlier stage (so the table's order is the run's)."""
    seen: set[str] = set()
    for st in stages:
        if st.name in seen:
            raise ValueError(f"stage {st.name!r} appears twice in the table")
        for need in st.needs:
            if need not in seen:
                raise ValueError(f"stage {st.name!r} needs {need!r}, which is not an earlier stage")
        seen.add(st.name)


def run_stages(
    ctx: Context,
    stages: Sequence[Stage],
    backgrounds: Sequence[Background],
    wanted: set[str] | None,
    why_unwanted: str,
) -> list[Row]:
    """Run every stage of ``stages`` in order (``wanted`` None: all of them)."""
    check_table(stages)
    names = {st.name for st in stages}
    chosen = names if wanted is None else wanted & names
    pending = list(backgrounds)
    try:
        return _run(ctx, stages, chosen, why_unwanted, pending)
    finally:
        for bg in backgrounds:
            if bg not in pending:
                bg.stop(ctx)


def _start_due(ctx: Context, chosen: set[str], pending: list[Background], done: str | None):
    for bg in list(pending):
        if bg.after == done or (done is None and bg.after not in chosen):
            pending.remove(bg)
            bg.start(ctx, chosen)


def _run(ctx, stages, chosen, why_unwanted, pending) -> list[Row]:
    rows: dict[str, Row] = {}
    _start_due(ctx, chosen, pending, None)
    for st in stages:
        if st.name in chosen:
            rows[st.name] = _run_one(ctx, st, chosen, rows)
            _start_due(ctx, chosen, pending, st.name)
        else:
            rows[st.name] = Row(st.name, skipped(why_unwanted), 0.0)
    return [rows[st.name] for st in stages]


def _run_one(ctx: Context, st: Stage, chosen: set[str], rows: dict[str, Row]) -> Row:
    blocker = next(
        (
            n
            for n in st.needs
            if n in chosen and (rows[n].outcome.status == FAIL or rows[n].held_back)
        ),
        None,
    )
    if blocker:
        why = "FAILED" if rows[blocker].outcome.status == FAIL else "was held back"
        log(f"stage {st.name}: SKIP (needs {blocker}, which {why})")
        return Row(st.name, skipped(f"needs {blocker}, which {why}"), 0.0, held_back=True)
    header(f"stage: {st.name}")
    t0 = time.monotonic()
    try:
        outcome = st.run(ctx)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a bug in the stage itself is that stage's failure
        traceback.print_exc()
        outcome = failed(f"{type(exc).__name__}: {exc}")
    secs = time.monotonic() - t0
    ctx.results[st.name] = outcome
    note = f" ({outcome.note})" if outcome.note else ""
    log(f"stage {st.name}: {outcome.status} in {fmt_secs(secs)}{note}")
    return Row(st.name, outcome, secs)


def print_summary(rows: Sequence[Row], total_secs: float) -> int:
    """One line per stage; returns the number of FAIL."""
    header("summary")
    for r in rows:
        print(f"  {r.outcome.status:<4}  {r.name:<16} {fmt_secs(r.secs):>7}  {r.outcome.note}")
    failures = sum(r.outcome.status == FAIL for r in rows)
    total = fmt_secs(total_secs)
    if failures:
        log(f"test: {failures} stage(s) FAILED (total {total})")
    else:
        log(f"test: all stages passed (total {total})")
    sys.stdout.flush()
    return failures
