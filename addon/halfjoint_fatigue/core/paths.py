"""Where the checkout and its build live: one rule, one environment variable (no bpy).

``HALFJOINT_BUILD`` names the build folder (default ``build``; a relative path is taken
from the checkout root); the compiled module is in its ``python`` folder.
``HALFJOINT_ROOT`` overrides the checkout root (e.g. the checkout's path inside a chroot).
"""

import os

BUILD_ENV = "HALFJOINT_BUILD"
ROOT_ENV = "HALFJOINT_ROOT"
DEFAULT_BUILD = "build"


def checkout_root() -> str:
    # addon/halfjoint_fatigue/core/paths.py -> the checkout root.
    here = os.path.dirname(os.path.abspath(__file__))
    return os.environ.get(ROOT_ENV) or os.path.dirname(os.path.dirname(os.path.dirname(here)))


def build_dir() -> str:
    build = os.environ.get(BUILD_ENV) or DEFAULT_BUILD
    return build if os.path.isabs(build) else os.path.join(checkout_root(), build)


def module_dir() -> str:
    """The folder holding the compiled ``halfjoint`` module."""
    return os.path.join(build_dir(), "python")
