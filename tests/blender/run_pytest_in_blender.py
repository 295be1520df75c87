"""Run pytest inside Blender.

    blender --background --factory-startup --python-exit-code 1 \
        --python tests/blender/run_pytest_in_blender.py -- tests/blender -q

Everything after ``--`` goes to ``pytest.main``. Before that, this puts on ``sys.path``:

* ``$HALFJOINT_BUILD/python`` (the compiled ``halfjoint`` module); HALFJOINT_BUILD is a
  build directory, absolute or relative to the checkout, default ``build``;
* the add-on's parent folder: the checkout root when ``addon/`` is itself the package
  (has ``__init__.py``), else ``addon/`` (which then holds the package);
  ``HALFJOINT_ADDON_PARENT`` overrides it.

With ``HALFJOINT_COVERAGE_DATA=FILE`` the add-on's line coverage (python3-coverage) of the
run is saved to FILE (the test command's blender stage sets it).

The process exits with pytest's exit code (0 all passed, 1 failures, 5 no tests, ...).

With ``HALFJOINT_PATHS_ONLY=1`` it only sets up those paths (and, in a real window, turns
the splash screen off) and returns, so that a following ``--python FILE`` can use them:
that is how scripts/test.sh runs the viewport-overlay scripts in tests/overlay under Xvfb.
"""

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _abs(path):
    return path if os.path.isabs(path) else os.path.join(ROOT, path)


def _setup_paths():
    build = _abs(os.environ.get("HALFJOINT_BUILD", "build"))
    module_dir = os.path.join(build, "python")
    addon_dir = os.path.join(ROOT, "addon")
    addon_parent = os.environ.get("HALFJOINT_ADDON_PARENT")
    if addon_parent:
        addon_parent = _abs(addon_parent)
    elif os.path.isfile(os.path.join(addon_dir, "__init__.py")):
        addon_parent = ROOT
    else:
        addon_parent = addon_dir
    for path in (addon_parent, module_dir):  # module_dir ends up first
        if path in sys.path:
            sys.path.remove(path)
        sys.path.insert(0, path)
    os.environ["HALFJOINT_BUILD"] = build
    os.environ.setdefault("HALFJOINT_ROOT", ROOT)
    if not os.path.isdir(module_dir):
        print(f"run_pytest_in_blender: warning: {module_dir} does not exist (build first)")
    return module_dir, addon_parent


def _start_coverage():
    """Line coverage of the add-on's packages (python3-coverage) into $HALFJOINT_COVERAGE_DATA,
    started before any test imports the add-on (scripts/testing/coverage.py reads it)."""
    data_file = os.environ.get("HALFJOINT_COVERAGE_DATA")
    if not data_file:
        return None
    import coverage

    source = [os.path.join(ROOT, "addon", name) for name in ("halfjoint_fatigue", "halfjoint_cli")]
    cov = coverage.Coverage(data_file=data_file, source=source)
    cov.erase()
    cov.start()
    return cov


def main():
    module_dir, addon_parent = _setup_paths()
    if os.environ.get("HALFJOINT_PATHS_ONLY") == "1":
        import bpy

        if not bpy.app.background:
            bpy.context.preferences.view.show_splash = False
        return
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    if not argv:
        argv = [os.path.join(ROOT, "tests", "blender")]
    try:
        import bpy
        import pytest
    except ImportError as exc:
        print(f"run_pytest_in_blender: cannot import {exc.name}: {exc}")
        print("  (Debian's Blender uses the system Python: apt-get install python3-pytest)")
        sys.exit(2)
    print(
        f"run_pytest_in_blender: Blender {bpy.app.version_string}, Python "
        f"{sys.version.split()[0]}, module dir {module_dir}, add-on parent {addon_parent}"
    )
    sys.stdout.flush()
    os.chdir(ROOT)
    cov = _start_coverage()
    # No .pytest_cache in the checkout; the caller can still pass its own -p options.
    code = pytest.main(["-p", "no:cacheprovider", *argv])
    if cov is not None:
        cov.stop()
        cov.save()
    sys.stdout.flush()
    sys.stderr.flush()
    sys.exit(int(code))


main()
