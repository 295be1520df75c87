"""Blender test fixtures: the add-on enabled once, an empty scene per test."""

import os
import sys

import addon_utils
import bpy
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
ADDON = "halfjoint_fatigue"

for p in (os.path.join(ROOT, "addon"), HERE):
    if p not in sys.path:
        sys.path.insert(0, p)


def _raise(exc):
    raise exc


def _enable():
    # The tests run against the real compiled module: without it they fail (not skip).
    from halfjoint_fatigue.core import paths

    build = paths.build_dir()
    try:
        import halfjoint
    except ImportError as exc:
        raise RuntimeError(
            f"the compiled module 'halfjoint' is not importable ({exc}) from {build}/python: "
            "build it with `bash scripts/build.sh` (or set HALFJOINT_BUILD to a build dir)"
        ) from exc
    missing = [n for n in ("Skeleton", "StrengthModel", "Simulation") if not hasattr(halfjoint, n)]
    if missing:
        raise RuntimeError(
            f"halfjoint at {halfjoint.__file__} lacks {', '.join(missing)}: it is out of date, "
            "rebuild it with `bash scripts/build.sh`"
        )
    addon_utils.enable(ADDON, default_set=True, handle_error=_raise)


_enable()


@pytest.fixture(autouse=True)
def empty_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    from halfjoint_fatigue import evaluation

    evaluation.invalidate_all()
    yield bpy.context.scene
    evaluation.invalidate_all()
