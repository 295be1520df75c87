"""The compiled ``halfjoint`` module, imported once; why it is missing when it is.

The add-on registers without it (the panel and the console say why and how to build it).
"""

import os
import sys

from .core import paths

BUILD_COMMAND = "bash scripts/build.sh"

module = None
error = ""


def _checkout_build_dirs():
    # The add-on runs from the checkout: its build folder (core/paths.py).
    return [paths.module_dir()]


def load():
    """Imports ``halfjoint``; returns it or None (then ``error`` says why)."""
    global module, error
    if module is not None:
        return module
    try:
        import halfjoint as hj
    except ImportError:
        for d in _checkout_build_dirs():
            if os.path.isdir(d) and d not in sys.path:
                sys.path.insert(0, d)
        try:
            import halfjoint as hj
        except ImportError as exc:
            error = (
                f"compiled module 'halfjoint' not importable ({exc}); Python "
                f"{sys.version_info.major}.{sys.version_info.minor}. Build it in the checkout "
                f"with: {BUILD_COMMAND}"
            )
            return None
    missing = [n for n in ("Skeleton", "Simulation") if not hasattr(hj, n)]
    if missing:
        error = (
            f"module 'halfjoint' at {getattr(hj, '__file__', '?')} lacks {', '.join(missing)}; "
            f"rebuild it with: {BUILD_COMMAND}"
        )
        return None
    module = hj
    error = ""
    return module


def require():
    hj = load()
    if hj is None:
        raise RuntimeError(error)
    return hj
