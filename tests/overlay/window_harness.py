"""What the real-window tests in tests/overlay share: paths, checks, timer steps, watchdog.

A window test is a script Blender runs in a real window (Xvfb): its work happens in
``bpy.app.timers`` callbacks so that the window draws and handles events in between, and it
ends Blender itself with ``finish()`` (exit code 0 = pass). An exception inside a timer
would hang Blender, so every step runs under a guard that exits with code 1 instead.
"""

import os
import sys
import threading
import traceback

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.environ.get("HALFJOINT_ROOT") or os.path.dirname(os.path.dirname(HERE))
ARTIFACTS = os.environ.get("HALFJOINT_ARTIFACTS") or os.path.join(
    ROOT, "tests", "artifacts", "overlay"
)

failures = []


def _abs(path):
    return path if os.path.isabs(path) else os.path.join(ROOT, path)


def setup_paths():
    """The add-on and the compiled module on sys.path (also when run without the runner)."""
    build = _abs(os.environ.get("HALFJOINT_BUILD", "build"))
    for p in (os.path.join(ROOT, "addon"), os.path.join(build, "python")):
        if p not in sys.path:
            sys.path.insert(0, p)
    os.environ.setdefault("HALFJOINT_BUILD", build)
    bpy.context.preferences.view.show_splash = False


def enable_addon():
    import addon_utils

    def _raise(exc):
        raise exc

    addon_utils.enable("halfjoint_fatigue", default_set=True, handle_error=_raise)


def die(code, message):
    print(f"{os.path.basename(sys.argv[-1])}: {message}")
    sys.stdout.flush()
    os._exit(code)


def check(cond, message) -> bool:
    print(("PASS " if cond else "FAIL ") + message)
    if not cond:
        failures.append(message)
    return bool(cond)


def finish():
    die(1 if failures else 0, f"{len(failures)} failure(s)" if failures else "all passed")


def view3d():
    """(window, area, region) of the biggest 3D view of the first window."""
    window = bpy.context.window_manager.windows[0]
    area = max(
        (a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height
    )
    region = next(r for r in area.regions if r.type == "WINDOW")
    return window, area, region


def run_steps(steps, delay=0.5, first_interval=1.5, max_polls=600):
    """Runs the steps from a timer, one per tick, so that the window works in between.

    A step that returns ``False`` is polled: called again on the next tick, up to
    ``max_polls`` times (then the test fails); any other return value moves on.
    """
    queue = list(steps)
    polls = [0]

    def tick():
        try:
            if not queue:
                return None
            done = queue[0]()
            if done is False:
                polls[0] += 1
                if polls[0] > max_polls:
                    die(1, f"step {getattr(queue[0], '__name__', queue[0])} never completed")
                return 0.1
            polls[0] = 0
            queue.pop(0)
            return delay
        except Exception:  # an exception in a timer hangs Blender: fail loudly instead
            traceback.print_exc()
            die(1, "step failed")

    bpy.app.timers.register(tick, first_interval=first_interval, persistent=True)


def start(setup, steps, watchdog_seconds=240, **run_options):
    """Checks for a window, arms the watchdog, runs ``setup()`` then the steps."""
    if bpy.app.background:
        die(2, "needs a window: run under xvfb-run without --background")
    threading.Timer(watchdog_seconds, die, (3, "watchdog: timed out")).start()
    try:
        setup_paths()
        os.makedirs(ARTIFACTS, exist_ok=True)
        enable_addon()
        setup()
    except Exception:
        traceback.print_exc()
        die(1, "setup failed")
    run_steps(steps, **run_options)
