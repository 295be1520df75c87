"""The test command's stages, in the order they run: one ``Stage`` entry each.

Adding a stage is one entry in ``STAGES`` (name, function, one-line doc, prerequisites); the
function gets the ``Context`` (checkout, build folders, ``ctx.run``) and returns PASS, SKIP or
FAIL with a reason (runner.py: ``passed``, ``skipped``, ``failed``, ``by_exit_code``,
``pytest_outcome``).
"""

from __future__ import annotations

import os
import re

from testing import batch, chroots, overlay
from testing.package_stage import package
from testing.runner import (
    Background,
    Context,
    Outcome,
    Stage,
    by_exit_code,
    failed,
    pytest_outcome,
    skipped,
)

BLENDER_PYTEST = "tests/blender/run_pytest_in_blender.py"
CTEST_TIMEOUT = 600  # s per native test
BLENDER_TIMEOUT = 1800  # s for the whole Blender 3.4 suite
SANITIZER_REPORT = re.compile(
    r"^==[0-9]+==ERROR: |^SUMMARY: (Address|Undefined|Leak)Sanitizer|:[0-9]+:[0-9]+: runtime error: ",
    re.M,
)


def has_tests(ctx: Context, folder: str) -> bool:
    """True when ``folder`` holds pytest files (test_*.py or *_test.py), at any depth."""
    path = ctx.root / folder
    return path.is_dir() and any(
        p.is_file() for pattern in ("test_*.py", "*_test.py") for p in path.rglob(pattern)
    )


def ctest(ctx: Context, build_dir) -> tuple[int, str]:
    cmd = ["ctest", "--test-dir", build_dir, "--output-on-failure", "--no-tests=error"]
    return ctx.run([*cmd, "--timeout", str(CTEST_TIMEOUT), f"-j{ctx.jobs}"], capture=True)


def setup(ctx: Context) -> Outcome:
    return by_exit_code(ctx.run(["bash", "scripts/setup.sh"])[0])


def build(ctx: Context) -> Outcome:
    # Explicit options: the cache may hold others from scripts/main.sh (which builds the same
    # folder without tests), and the suite needs everything.
    options = ["-DHALFJOINT_BUILD_TESTS=ON", "-DHALFJOINT_BUILD_BENCHMARKS=ON"]
    options += ["-DHALFJOINT_BUILD_PYTHON=ON", "-DHALFJOINT_SANITIZE=OFF"]
    return by_exit_code(ctx.run(["bash", "scripts/build.sh", ctx.build, *options])[0])


def native(ctx: Context) -> Outcome:
    return by_exit_code(ctest(ctx, ctx.build)[0])


def bench(ctx: Context) -> Outcome:
    exe = ctx.build / "benchmarks" / "halfjoint_bench"
    if not exe.is_file():
        cache = ctx.build / "CMakeCache.txt"
        if cache.is_file() and "HALFJOINT_BUILD_BENCHMARKS:BOOL=OFF" in cache.read_text():
            return skipped(f"no {exe} (HALFJOINT_BUILD_BENCHMARKS=OFF)")
        return failed(f"no {exe}")
    # Only a smoke test: every benchmark runs briefly and must not crash.
    cmd = ["timeout", "600", exe, "--benchmark_min_time=0.01", "--benchmark_color=false"]
    return by_exit_code(ctx.run(cmd)[0])


def sanitize_build(ctx: Context) -> Outcome:
    options = [
        "-DCMAKE_BUILD_TYPE=Debug",
        "-DHALFJOINT_SANITIZE=ON",
        "-DHALFJOINT_BUILD_PYTHON=OFF",
    ]
    options += ["-DHALFJOINT_BUILD_BENCHMARKS=OFF", "-DHALFJOINT_BUILD_TESTS=ON"]
    return by_exit_code(ctx.run(["bash", "scripts/build.sh", ctx.sanitize_dir, *options])[0])


def sanitize_native(ctx: Context) -> Outcome:
    rc, out = ctest(ctx, ctx.sanitize_dir)
    # A sanitizer report always fails, even if a test somehow exited 0 after it.
    if SANITIZER_REPORT.search(out):
        return failed("sanitizer report in the output")
    return by_exit_code(rc)


def fuzz(ctx: Context) -> Outcome:
    return by_exit_code(ctx.run(["bash", "scripts/fuzz.sh"])[0])


def python(ctx: Context) -> Outcome:
    if not has_tests(ctx, "tests/python"):
        return failed("no test files in tests/python")
    env = {
        "PYTHONPATH": ":".join(
            filter(None, [str(ctx.build / "python"), os.environ.get("PYTHONPATH")])
        )
    }
    cmd = [ctx.python, "-m", "pytest", "tests/python", "-p", "no:cacheprovider", "-ra"]
    return pytest_outcome(ctx.run(cmd, env=env)[0])


def blender(ctx: Context) -> Outcome:
    if not has_tests(ctx, "tests/blender"):
        return skipped("no test files in tests/blender")
    cmd = ["timeout", str(BLENDER_TIMEOUT), "blender", "--background", "--factory-startup"]
    cmd += [
        "--python-exit-code",
        "1",
        "--python",
        BLENDER_PYTEST,
        "--",
        "tests/blender",
        "-q",
        "-ra",
    ]
    return pytest_outcome(ctx.run(cmd, env={"HALFJOINT_BUILD": str(ctx.build)})[0])


def overlay_host(ctx: Context) -> Outcome:
    files = overlay.overlay_files(ctx.root)
    if not files:
        return skipped("no tests/overlay/test_*.py")
    rc = overlay.run_files(files, ctx.artifacts / "overlay", "overlay", build=str(ctx.build))
    return by_exit_code(rc)


STAGES = [
    Stage("setup", setup, "scripts/setup.sh (installs whatever Debian package is missing)"),
    Stage("build", build, "scripts/build.sh build (Release, module + tests + benchmarks)"),
    Stage("native", native, "ctest in build/", needs=("build",)),
    Stage(
        "bench",
        bench,
        "a short smoke run of the benchmarks (crashes fail, timings don't)",
        needs=("build",),
    ),
    Stage(
        "sanitize-build",
        sanitize_build,
        "ASan+UBSan build in build-sanitize (no Python, no benchmarks)",
    ),
    Stage(
        "sanitize-native",
        sanitize_native,
        "ctest in build-sanitize; any sanitizer report fails",
        needs=("sanitize-build",),
    ),
    Stage(
        "fuzz", fuzz, "scripts/fuzz.sh: the libFuzzer harnesses, 60 s each (HALFJOINT_FUZZ_SECONDS)"
    ),
    Stage(
        "python", python, "pytest tests/python with build/python on PYTHONPATH", needs=("build",)
    ),
    Stage(
        "blender",
        blender,
        "pytest inside Blender 3.4 --background (tests/blender)",
        needs=("build",),
    ),
    Stage(
        "overlay",
        overlay_host,
        "tests/overlay/test_*.py in a real Blender 3.4 window (overlay.py)",
        needs=("build",),
    ),
    Stage(
        "batch",
        batch.stage,
        "tests/batch: batch command, Dask on localhost, Chromium",
        needs=("build",),
    ),
    Stage(
        "blender43",
        chroots.test_stage("4.3"),
        "the Blender tests on Blender 4.3 (Debian 13 chroot)",
    ),
    Stage("overlay43", chroots.overlay_stage("4.3"), "the overlay scripts in a Blender 4.3 window"),
    Stage(
        "blender52",
        chroots.test_stage("5.2"),
        "the Blender tests on Blender 5.2 (Debian sid chroot)",
    ),
    Stage("overlay52", chroots.overlay_stage("5.2"), "the overlay scripts in a Blender 5.2 window"),
    Stage(
        "package",
        package,
        "scripts/package.sh all: release zips, installed into Blender 3.4, 4.3, 5.2 and baked",
        needs=("build",),
    ),
]

# The chroots are prepared while the native code builds (chroots.py says why and what it
# costs); the chroot stages wait for their own target's preparation.
BACKGROUND = [
    Background("chroots", after="setup", start=chroots.start_prepares, stop=chroots.stop_prepares),
]
