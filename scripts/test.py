#!/usr/bin/python3
"""The test command of halfjoint (CI runs it through .ci/run and scripts/test.sh):

    bash scripts/test.sh [--stages "build native"] [--list]
    /usr/bin/python3 scripts/test.py ...          (the same, once Python is installed)

Every stage of scripts/testing/stages.py runs, in the table's order, even when one fails; a
stage whose prerequisite FAILED is SKIP with that reason. A summary with one PASS/FAIL/SKIP
line per stage (time, reason) closes the run; the exit code is 1 when any stage failed.
``--list`` prints the table (name, prerequisites, what it does).

Env knobs (for developers; CI sets none):
  HALFJOINT_STAGES="build native"   run only these stages (others are SKIP); --stages wins
  HALFJOINT_BUILD=build              HALFJOINT_SANITIZE_DIR=build-sanitize
  HALFJOINT_ARTIFACTS=tests/artifacts   logs and screenshots of the Blender stages
  HALFJOINT_SKIP_BLENDER43=1         no Debian 13 / Blender 4.3 stages (blender43, overlay43)
  HALFJOINT_SKIP_BLENDER52=1         no Debian sid / Blender 5.2 stages (blender52, overlay52)
  HALFJOINT_OVERLAY_TIMEOUT=300      seconds per overlay script (scripts/testing/overlay.py)
  HALFJOINT_FUZZ_SECONDS=60          seconds per fuzz harness (scripts/fuzz.sh)
  HALFJOINT_CHROOT_43, HALFJOINT_CHROOT_52, ...   see scripts/blender_chroot.sh

Where things are said once: the overlay contract in scripts/testing/overlay.py, the chroots'
background preparation and sid's SKIP rule in scripts/testing/chroots.py, each stage's
command in scripts/testing/stages.py.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from testing import runner  # noqa: E402
from testing.stages import BACKGROUND, STAGES  # noqa: E402

# Sanitizers: every report is fatal, leaks included, with a stack trace.
ASAN_OPTIONS = ":".join(
    [
        "halt_on_error=1",
        "abort_on_error=0",
        "detect_leaks=1",
        "print_stacktrace=1",
        "strict_string_checks=1",
        "detect_stack_use_after_return=1",
        "check_initialization_order=1",
        "strict_init_order=1",
    ]
)
UBSAN_OPTIONS = "halt_on_error=1:print_stacktrace=1:report_error_type=1"


def _folder(root: Path, var: str, default: str) -> Path:
    path = Path(os.environ.get(var) or default)
    return path if path.is_absolute() else root / path


def _list_stages() -> None:
    for st in STAGES:
        needs = f" (needs {', '.join(st.needs)})" if st.needs else ""
        print(f"  {st.name:<16} {st.doc}{needs}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="halfjoint's test command", epilog="env knobs: see scripts/test.py's docstring"
    )
    parser.add_argument("--stages", help='only these stages, e.g. "build native" (commas work too)')
    parser.add_argument("--list", action="store_true", help="print the stage table and exit")
    args = parser.parse_args(argv)
    if args.list:
        _list_stages()
        return 0

    root = Path(os.environ.get("HALFJOINT_ROOT") or Path(__file__).resolve().parents[1])
    os.environ["HALFJOINT_ROOT"] = str(root)
    os.environ["ASAN_OPTIONS"] = ASAN_OPTIONS
    os.environ["UBSAN_OPTIONS"] = UBSAN_OPTIONS
    os.environ["PYTHONDONTWRITEBYTECODE"] = "1"
    os.chdir(root)

    picked, why = args.stages, "not in --stages"
    if picked is None and os.environ.get("HALFJOINT_STAGES"):
        picked, why = os.environ["HALFJOINT_STAGES"], "not in HALFJOINT_STAGES"
    wanted = set(picked.replace(",", " ").split()) if picked is not None else None
    unknown = sorted((wanted or set()) - {st.name for st in STAGES})
    if unknown:
        parser.error(f"unknown stage(s): {' '.join(unknown)} (--list shows them)")

    ctx = runner.Context(
        root=root,
        build=_folder(root, "HALFJOINT_BUILD", "build"),
        sanitize_dir=_folder(root, "HALFJOINT_SANITIZE_DIR", "build-sanitize"),
        artifacts=_folder(root, "HALFJOINT_ARTIFACTS", "tests/artifacts"),
        jobs=len(os.sched_getaffinity(0)) or 2,
    )
    runner.log(
        f"test: checkout {root}, build dirs {ctx.build} and {ctx.sanitize_dir}, {ctx.jobs} jobs"
    )
    t0 = time.monotonic()
    rows = runner.run_stages(ctx, STAGES, BACKGROUND, wanted, why)
    return 1 if runner.print_summary(rows, time.monotonic() - t0) else 0


if __name__ == "__main__":
    sys.exit(main())
