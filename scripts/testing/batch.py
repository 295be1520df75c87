"""The ``batch`` stage: tests/batch (the batch command locally, on a Dask cluster on
localhost, its report in headless Chromium; docs/BATCH.md "Tests and cost", ~2-4 min).

PASS when every test passed with every engine there; SKIP with the reason when the tests
passed but python3-distributed, chromium or node was missing (their tests skip, each with
its reason in pytest's -ra summary); FAIL otherwise.
"""

from __future__ import annotations

import shutil
import subprocess

from testing.runner import PASS, Context, Outcome, failed, pytest_outcome, skipped


def _missing(ctx: Context) -> list[str]:
    have_dask = subprocess.run(
        [ctx.python, "-c", "import distributed"], capture_output=True, check=False
    ).returncode == 0  # fmt: skip
    return [
        what
        for what, ok in (
            ("python3-distributed (the Dask engine test)", have_dask and shutil.which("dask")),
            ("chromium (the report page test)", shutil.which("chromium")),
            ("node (the Flamenco job type test)", shutil.which("node")),
        )
        if not ok
    ]


def stage(ctx: Context) -> Outcome:
    if not (ctx.root / "tests" / "batch").is_dir():
        return failed("no tests/batch")
    missing = _missing(ctx)
    cmd = [ctx.python, "-m", "pytest", "tests/batch", "-p", "no:cacheprovider", "-ra"]
    out = pytest_outcome(ctx.run(cmd, env={"HALFJOINT_BUILD": str(ctx.build)})[0])
    if out.status == PASS and missing:
        return skipped(f"passed, but without {', '.join(missing)}: those tests were skipped")
    return out
