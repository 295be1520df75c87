"""Finding Blender and the compiled module, and running a script in ``blender --background``."""

import glob
import os
import shutil
import signal
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def build_dir() -> str:
    b = os.environ.get("HALFJOINT_BUILD", "build")
    return b if os.path.isabs(b) else os.path.join(ROOT, b)


def ensure_module() -> str:
    """The checkout's build/python, built with scripts/build.sh when the module is absent."""
    d = os.path.join(build_dir(), "python")
    if not glob.glob(os.path.join(d, "halfjoint*.so")):
        print(
            f"halfjoint: no compiled module in {d}; building it (bash scripts/build.sh)",
            file=sys.stderr,
        )
        rc = subprocess.call(
            ["bash", os.path.join(ROOT, "scripts", "build.sh"), build_dir()], stdout=sys.stderr
        )
        if rc != 0 or not glob.glob(os.path.join(d, "halfjoint*.so")):
            raise RuntimeError(f"building the module failed (bash scripts/build.sh, exit {rc})")
    return d


def blender() -> str:
    exe = os.environ.get("HALFJOINT_BLENDER") or shutil.which("blender")
    if not exe:
        raise RuntimeError("blender not found on PATH (set HALFJOINT_BLENDER)")
    return exe


INTERRUPTED = 130  # the shell's code for a command ended by Ctrl-C (128 + SIGINT)


def run_in_blender(script: str, script_args: list, command: str = "") -> int:
    """Runs ``script`` in ``blender --background``; its exit code.

    Ctrl-C reaches Blender too (same process group): the Blender side ends with one line
    and nothing half written; here the wait is finished and the code is 130, with one line
    only if Blender did not say it already. A Blender killed by a signal is reported too.
    """
    # A pyenv interpreter running this launcher puts its own bin first on PATH, and Debian's
    # Blender then picks up the wrong Python home (no numpy): give Blender a clean PATH.
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYENV")}
    env["PATH"] = os.pathsep.join(
        p for p in env.get("PATH", "").split(os.pathsep) if ".pyenv" not in p
    )
    env["HALFJOINT_ROOT"] = ROOT
    env["HALFJOINT_BUILD"] = build_dir()
    cmd = [
        blender(),
        "--background",
        "--factory-startup",
        "--python-exit-code",
        "1",
        "--python",
        script,
        "--",
        *script_args,
    ]
    proc = subprocess.Popen(cmd, env=env)
    try:
        rc = proc.wait()
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C: no traceback either
        try:
            rc = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            rc = proc.wait()
        if rc != INTERRUPTED:
            print(f"halfjoint {command}: interrupted", file=sys.stderr)
        return INTERRUPTED
    if rc < 0:
        name = signal.Signals(-rc).name if -rc in signal.Signals.__members__.values() else -rc
        if -rc == signal.SIGINT:
            print(f"halfjoint {command}: interrupted", file=sys.stderr)
            return INTERRUPTED
        print(f"halfjoint {command}: error: Blender ended by signal {name}", file=sys.stderr)
        return 128 - rc
    return rc
