"""The overlay contract: each tests/overlay/test_*.py in a real Blender window under Xvfb.

This is the one place that says how a window test runs, for the host's Blender (the test
command's ``overlay`` stage) and for a chroot's (scripts/blender_chroot.sh TARGET overlay,
which calls this file's command line). Per FILE:

    xvfb-run -a -s "-screen 0 1280x720x24" [LAUNCHER...] blender --factory-startup \\
      --enable-event-simulate --python-exit-code 1 \\
      --python tests/blender/run_pytest_in_blender.py --python FILE

with HALFJOINT_PATHS_ONLY=1 (so that ``import halfjoint`` and the add-on work in FILE and it
can send events with ``Window.event_simulate``; Xvfb has no real input anyway) and
HALFJOINT_BUILD (the build folder), HALFJOINT_ROOT and HALFJOINT_ARTIFACTS (a folder for
screenshots) set. FILE must quit Blender itself (e.g. from a ``bpy.app.timers`` callback),
with exit code 0 on success and non-zero on failure; one that runs longer than
HALFJOINT_OVERLAY_TIMEOUT (300 s) fails. LAUNCHER is empty on the host; for a chroot it is
``bash scripts/blender_chroot.sh TARGET _overlay-one``, which runs the rest of the line inside
the chroot with the chroot's paths for those variables (the checkout at /srv/halfjoint).
The output of each file goes to ARTIFACTS/<file>.log; a failure prints its last 40 lines.

    /usr/bin/python3 scripts/testing/overlay.py --label L --artifacts DIR \\
        [--launcher "CMD ..."] [FILE...]

Exit code 0 all passed, 1 a file failed, 5 no files. The last line on failure is
``[halfjoint] L: overlay failed: FILE...`` (the test command reads it).
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUNNER = "tests/blender/run_pytest_in_blender.py"
XVFB = ["xvfb-run", "-a", "-s", "-screen 0 1280x720x24"]
NO_FILES = 5


def blender_window_command(file: str) -> list[str]:
    """Blender in a real window, set up by the pytest runner's paths, running ``file``."""
    return [
        "blender",
        "--factory-startup",
        "--enable-event-simulate",
        "--python-exit-code",
        "1",
        "--python",
        RUNNER,
        "--python",
        file,
    ]


def overlay_files(root: Path = ROOT) -> list[str]:
    """tests/overlay/test_*.py, relative to the checkout, sorted."""
    folder = root / "tests" / "overlay"
    if not folder.is_dir():
        return []
    return sorted(f"tests/overlay/{p.name}" for p in folder.glob("test_*.py") if p.is_file())


def _say(label: str, msg: str) -> None:
    print(f"[halfjoint] {label}: {msg}", flush=True)


def run_files(
    files: list[str],
    artifacts: Path,
    label: str,
    launcher: list[str] | None = None,
    build: str | None = None,
) -> int:
    """Run each file by the contract above; 0 when all pass."""
    if not files:
        _say(label, "no tests/overlay/test_*.py")
        return NO_FILES
    artifacts.mkdir(parents=True, exist_ok=True)
    timeout = os.environ.get("HALFJOINT_OVERLAY_TIMEOUT", "300")
    env = {**os.environ, "HALFJOINT_ARTIFACTS": str(artifacts), "HALFJOINT_PATHS_ONLY": "1"}
    env.setdefault("HALFJOINT_ROOT", str(ROOT))
    if build is not None:
        env["HALFJOINT_BUILD"] = build
    failures = []
    for file in files:
        log = artifacts / f"{Path(file).stem}.log"
        _say(label, f"overlay: {file} (log: {log})")
        cmd = [
            "timeout",
            "-k",
            "10",
            timeout,
            *XVFB,
            *(launcher or []),
            *blender_window_command(file),
        ]
        with open(log, "wb") as out:
            rc = subprocess.run(
                cmd,
                cwd=ROOT,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
            ).returncode
        if rc == 0:
            _say(label, f"overlay: PASS {file}")
            continue
        failures.append(file)
        why = ", timed out" if rc == 124 else ""
        _say(label, f"overlay: FAIL {file} (exit code {rc}{why}); last lines of {log}:")
        for line in log.read_text(errors="replace").splitlines()[-40:]:
            print(f"    {line}")
    _say(
        label,
        f"overlay: {len(files) - len(failures)} passed, {len(failures)} failed (screenshots in {artifacts})",
    )
    if failures:
        _say(label, f"overlay failed: {' '.join(failures)}")
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--label", default="overlay", help="prefix of the log lines")
    parser.add_argument(
        "--artifacts", type=Path, required=True, help="folder for logs and screenshots"
    )
    parser.add_argument("--launcher", default="", help="command put before blender (quoted)")
    parser.add_argument("files", nargs="*", help="default: tests/overlay/test_*.py")
    args = parser.parse_args(argv)
    files = args.files or overlay_files()
    return run_files(files, args.artifacts.resolve(), args.label, shlex.split(args.launcher))


if __name__ == "__main__":
    sys.exit(main())
