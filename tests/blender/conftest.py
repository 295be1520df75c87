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
    import halfjoint

    if not hasattr(halfjoint, "Simulation"):
        # The native Simulation binding is not built yet: a test-only stand-in keeps the
        # bpy side testable. It is never shipped and is skipped once the real one exists.
        import stand_in_simulation

        stand_in_simulation.install(halfjoint)
    addon_utils.enable(ADDON, default_set=True, handle_error=_raise)


_enable()


@pytest.fixture(autouse=True)
def empty_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    from halfjoint_fatigue import evaluation

    evaluation.invalidate_all()
    yield bpy.context.scene
    evaluation.invalidate_all()
