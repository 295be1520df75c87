"""The Blender 4.3 and 5.2 stages: scripts/blender_chroot.sh driven from the test command.

The chroots (4.3 = Debian 13, 5.2 = Debian sid) are created (first run on a machine only) in
the background while the native code builds: it is mostly download and dpkg, the builds are
mostly CPU. Both at once, in parallel: measured on 2 cores beside a C++ build, from scratch,
trixie alone 4m34s and sid alone 3m31s (8m05s one after the other), both together 5m35s and
5m59s; the 4.3 stages wait for the 4.3 chroot only.

sid is a moving target: when its packages cannot be installed (blender_chroot.sh exits 75 and
says why on its UNAVAILABLE line: package missing, unmet dependencies, mirror unreachable),
the 5.2 stages are SKIP with that reason; any other failure of theirs is FAIL. The 4.3 stages
fail on any failure. The skip rules of a target (not root, not x86_64,
HALFJOINT_SKIP_BLENDER43/52, no Blender tests) are blender_chroot.sh's ``wanted``.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass

from testing.overlay import overlay_files
from testing.runner import Context, Outcome, failed, log, passed, pytest_outcome, skipped

CHROOT = "scripts/blender_chroot.sh"
EX_UNAVAILABLE = 75
TARGETS = ("4.3", "5.2")


def tag(target: str) -> str:
    return target.replace(".", "")


def stage_names(target: str) -> tuple[str, str]:
    return f"blender{tag(target)}", f"overlay{tag(target)}"


@dataclass
class Prepare:
    """One target's background ``blender_chroot.sh TARGET prepare``."""

    proc: subprocess.Popen | None
    log_path: str
    rc: int | None = None


def _prepare_log(ctx: Context, target: str) -> str:
    return str(ctx.artifacts / f"blender{tag(target)}-prepare.log")


def why_not_wanted(ctx: Context, target: str) -> str | None:
    """None when the target's stages should run, else blender_chroot.sh's reason."""
    res = subprocess.run(
        ["bash", CHROOT, target, "wanted"], cwd=ctx.root, capture_output=True, text=True
    )
    if res.returncode == 0:
        return None
    return (res.stdout + res.stderr).strip() or f"{CHROOT} {target} wanted: exit {res.returncode}"


def start_prepares(ctx: Context, chosen: set[str]) -> None:
    ctx.artifacts.mkdir(parents=True, exist_ok=True)
    for target in TARGETS:
        if not chosen & set(stage_names(target)) or why_not_wanted(ctx, target):
            continue
        path = _prepare_log(ctx, target)
        log(f"test: preparing the chroot for Blender {target} in the background (log: {path})")
        with open(path, "wb") as out:
            proc = subprocess.Popen(
                ["bash", CHROOT, target, "prepare"],
                cwd=ctx.root,
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
            )
        ctx.background[f"prepare{tag(target)}"] = Prepare(proc, path)


def stop_prepares(ctx: Context) -> None:
    """SIGTERM to a preparation still running (blender_chroot.sh unmounts on TERM)."""
    for target in TARGETS:
        prep = ctx.background.get(f"prepare{tag(target)}")
        if isinstance(prep, Prepare) and prep.proc is not None and prep.proc.poll() is None:
            prep.proc.terminate()
            prep.proc.wait()


def _wait_prepare(ctx: Context, target: str, stage: str) -> Outcome | None:
    """None when the chroot is ready; else the stage's outcome (FAIL, or SKIP for sid)."""
    prep = ctx.background.get(f"prepare{tag(target)}")
    if not isinstance(prep, Prepare):
        return None  # not started: the stage's own blender_chroot.sh call prepares
    if prep.proc is not None:
        log(f"{stage}: waiting for the background chroot preparation")
        prep.rc = prep.proc.wait()
        prep.proc = None
        with open(prep.log_path, errors="replace") as f:
            print(f.read(), end="", flush=True)
    if prep.rc == 0:
        return None
    with open(prep.log_path, errors="replace") as f:
        text = f.read()
    m = re.search(
        rf"^\[halfjoint\] blender{tag(target)}: UNAVAILABLE: (.*) \(log: .*\)$", text, re.M
    )
    if prep.rc == EX_UNAVAILABLE and m:
        return skipped(m.group(1)) if target == "5.2" else failed(m.group(1))
    return failed(f"preparing the chroot failed (log: {prep.log_path})")


def test_stage(target: str):
    """The Blender tests in the target's Blender, --background."""
    name = stage_names(target)[0]

    def run(ctx: Context) -> Outcome:
        why = why_not_wanted(ctx, target)
        if why:
            return skipped(why)
        held = _wait_prepare(ctx, target, name)
        if held:
            return held
        rc, _ = ctx.run(["bash", CHROOT, target, "test", "-q", "-ra"])
        return pytest_outcome(rc)

    return run


def overlay_stage(target: str):
    """The overlay scripts in a real window of the target's Blender."""
    name = stage_names(target)[1]

    def run(ctx: Context) -> Outcome:
        why = why_not_wanted(ctx, target)
        if why:
            return skipped(why)
        if not overlay_files(ctx.root):
            return skipped("no tests/overlay/test_*.py")
        held = _wait_prepare(ctx, target, name)
        if held:
            return held
        artifacts = ctx.artifacts / f"overlay{tag(target)}"
        rc, out = ctx.run(
            ["bash", CHROOT, target, "overlay"],
            env={"HALFJOINT_ARTIFACTS": str(artifacts)},
            capture=True,
        )
        if rc == 0:
            return passed()
        m = re.search(rf"^\[halfjoint\] blender{tag(target)}: overlay (failed: .*)$", out, re.M)
        return failed(m.group(1) if m else f"exit code {rc}")

    return run
