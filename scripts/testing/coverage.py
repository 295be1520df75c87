"""Line coverage of the native core and the add-on, measured by stages that run anyway.

  native/src   gcovr over the sanitizer build (HALFJOINT_COVERAGE=ON: --coverage) after its
               ctest run (stage sanitize-native); no extra build, no extra test run
  add-on       python3-coverage: the python stage runs pytest under ``coverage run``, the
               blender stage starts coverage inside Blender 3.4 before the add-on is imported
               (tests/blender/run_pytest_in_blender.py, HALFJOINT_COVERAGE_DATA)

The coverage stage prints one summary line per area and, when every area was measured in
this run, writes them into docs/COVERAGE.md between its markers (the rest of that file, the
explanation of the lines never reached, is prose). Reports: ARTIFACTS/coverage/.
"""

from __future__ import annotations

import datetime
import io
import platform
import re
import shutil
from pathlib import Path

from testing.runner import PASS, Context, Outcome, failed, log, passed

ADDON_SOURCES = ("addon/halfjoint_fatigue", "addon/halfjoint_cli")
DOC = Path("docs/COVERAGE.md")
BEGIN, END = (
    "<!-- coverage summary: written by the test command -->",
    "<!-- end of coverage summary -->",
)


def folder(ctx: Context) -> Path:
    path = ctx.artifacts / "coverage"
    path.mkdir(parents=True, exist_ok=True)
    return path


def python_data(ctx: Context, stage: str) -> Path:
    """The coverage data file a Python stage (python, blender) writes."""
    return folder(ctx) / f"{stage}.coverage"


def forget_native_counts(ctx: Context) -> None:
    """Remove the sanitizer build's old .gcda counters, so the run measures itself only."""
    for gcda in ctx.sanitize_dir.rglob("*.gcda"):
        gcda.unlink()


def _native_line(ctx: Context) -> str | None:
    if ctx.results.get("sanitize-native", Outcome("")).status != PASS:
        return None
    if shutil.which("gcovr") is None:
        raise RuntimeError("gcovr is not installed (bash scripts/setup.sh)")
    out = folder(ctx) / "native.txt"
    cmd = [
        "gcovr",
        "--root",
        ctx.root,
        "--filter",
        re.escape(str(ctx.root / "native" / "src") + "/"),
    ]
    cmd += ["--txt", out, "--print-summary", ctx.sanitize_dir]
    rc, text = ctx.run(cmd, capture=True)
    m = re.search(r"^lines: ([0-9.]+)% \((\d+) out of (\d+)\)", text, re.M)
    if rc != 0 or m is None:
        raise RuntimeError(f"gcovr failed (exit code {rc})")
    log(f"coverage: native/src per file, lines never reached: {out}")
    return f"native/src (C++, native tests in the sanitizer build): {m.group(1)}% of lines ({m.group(2)} of {m.group(3)})"


def _python_line(ctx: Context, stages: tuple[str, ...], what: str) -> str | None:
    files = [python_data(ctx, s) for s in stages]
    if any(
        ctx.results.get(s, Outcome("")).status != PASS or not f.is_file()
        for s, f in zip(stages, files, strict=True)
    ):
        return None
    import coverage  # python3-coverage; imported here so the other stages never need it

    cov = coverage.Coverage(data_file=None)
    data = cov.get_data()
    for f in files:
        part = coverage.CoverageData(basename=str(f))
        part.read()
        data.update(part)
    include = [str(Path(ctx.root, s, "*")) for s in ADDON_SOURCES]
    with open(folder(ctx) / f"addon-{'-'.join(stages)}.txt", "w") as txt:
        cov.report(file=txt, include=include, show_missing=True, skip_covered=True)
    totals = _totals(cov, include)
    return f"add-on (Python, {what}): {totals[0]:.1f}% of lines ({totals[1]} of {totals[2]})"


def _totals(cov, include) -> tuple[float, int, int]:
    """(percent, covered, statements) of the files in ``include``."""
    text = io.StringIO()
    cov.report(file=text, include=include)
    m = re.search(r"^TOTAL\s+(\d+)\s+(\d+)\s+(\d+)%", text.getvalue(), re.M)
    if m is None:
        raise RuntimeError("coverage report has no TOTAL line")
    statements, missed = int(m.group(1)), int(m.group(2))
    covered = statements - missed
    return 100.0 * covered / max(statements, 1), covered, statements


def _write_doc(ctx: Context, lines: list[str]) -> None:
    path = ctx.root / DOC
    text = path.read_text() if path.is_file() else f"# Coverage\n\n{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        raise RuntimeError(f"{DOC} lacks the summary markers")
    when = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    block = [
        BEGIN,
        "",
        f"Measured {when} on {platform.node() or 'this machine'} by `bash scripts/test.sh`:",
        "",
    ]
    block += [f"- {line}" for line in lines] + ["", END]
    head, rest = text.split(BEGIN, 1)
    path.write_text(head + "\n".join(block) + rest.split(END, 1)[1])
    log(f"coverage: summary written to {DOC}")


def coverage_stage(ctx: Context) -> Outcome:
    areas = {
        "native": _native_line(ctx),
        "python": _python_line(ctx, ("python",), "tests/python"),
        "blender": _python_line(ctx, ("blender",), "Blender 3.4 tests"),
        "both": _python_line(ctx, ("python", "blender"), "tests/python and Blender 3.4 together"),
    }
    measured = [line for line in areas.values() if line]
    for line in measured:
        print(f"  coverage: {line}")
    if not measured:
        return failed("nothing measured: run sanitize-native, python or blender with it")
    missing = [k for k, v in areas.items() if v is None]
    if missing:
        log(f"coverage: {DOC} not updated (not measured in this run: {', '.join(missing)})")
        return passed(f"partial: {len(measured)} of {len(areas)} areas")
    _write_doc(ctx, measured)
    return passed()
