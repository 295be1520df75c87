"""The compiled ``halfjoint`` module, imported once; where it came from, or why it is missing.

The add-on registers without it (the panel and the console say why and how to get it).
Where the module is looked for, first match wins (docs/PACKAGING.md, "Where the add-on finds
its module"):

1. ``$HALFJOINT_BUILD/python`` when ``HALFJOINT_BUILD`` is set: a developer's explicit build
   (core/paths.py; the tests and the command line set it);
2. the add-on's own ``compiled/`` folder: the legacy add-on zip (Blender 3.4+) carries the
   module there, one file per Python version;
3. ``sys.path`` as Blender set it up: an extension's wheels (Blender 4.2+ installs the wheels
   listed in blender_manifest.toml into its site-packages), or a module on ``PYTHONPATH``;
4. the checkout's default build folder ``build/python`` when the add-on runs from a checkout.
"""

import glob
import importlib
import os
import sys
import sysconfig

from .core import paths

BUILD_COMMAND = "bash scripts/build.sh"
BUNDLED_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "compiled")

module = None
error = ""
source = ""  # where the loaded module came from, for the sidebar and the console


def _candidates():
    """(label, folder or None for sys.path) in the order above."""
    found = []
    if os.environ.get(paths.BUILD_ENV):
        found.append((f"{paths.BUILD_ENV} build", paths.module_dir()))
    found.append(("the add-on's compiled/ folder", BUNDLED_DIR))
    found.append(("sys.path (extension wheels)", None))
    if not os.environ.get(paths.BUILD_ENV):
        found.append(("the checkout's build", paths.module_dir()))
    return found


def _files_in(folder):
    return sorted(os.path.basename(f) for f in glob.glob(os.path.join(folder, "halfjoint*.so")))


def _module_file():
    """This Python's file name of the module, e.g. halfjoint.cpython-313-x86_64-linux-gnu.so."""
    return "halfjoint" + (sysconfig.get_config_var("EXT_SUFFIX") or ".so")


def _why_not(folder, exc):
    if not os.path.isdir(folder):
        return "absent"
    files = _files_in(folder)
    if not files:
        return "no halfjoint*.so"
    wanted = _module_file()
    if wanted not in files:
        return f"holds {', '.join(files)}, none of them {wanted} (this Python's)"
    return f"holds {wanted}, which does not load: {exc}"


def _import_from(folder):
    """Imports ``halfjoint`` from ``folder`` only (None: from sys.path as it is)."""
    if folder is None:
        return importlib.import_module("halfjoint")
    if not os.path.isfile(os.path.join(folder, _module_file())):
        # Not here: an import would find a copy elsewhere on sys.path under this label.
        raise ImportError(f"no {_module_file()}")
    sys.path.insert(0, folder)
    try:
        return importlib.import_module("halfjoint")
    except ImportError:
        sys.path.remove(folder)
        raise


def version():
    """The loaded module's version ("?" for a build older than its ``__version__``)."""
    return getattr(module, "__version__", "?") if module is not None else ""


def load():
    """Imports ``halfjoint``; returns it or None (then ``error`` says why)."""
    global module, error, source
    if module is not None:
        return module
    tried = []
    hj = sys.modules.get("halfjoint")  # imported before by someone else: that copy is in use
    if hj is not None:
        source = f"imported before: {os.path.dirname(getattr(hj, '__file__', '?'))}"
    for label, folder in _candidates() if hj is None else ():
        try:
            hj = _import_from(folder)
        except ImportError as exc:
            if folder is None:
                tried.append(f"{label}: {exc}")
            else:
                tried.append(f"{label} {folder}: {_why_not(folder, exc)}")
            continue
        source = f"{label}: {os.path.dirname(getattr(hj, '__file__', '?'))}"
        break
    if hj is None:
        py = f"{sys.version_info.major}.{sys.version_info.minor}"
        error = (
            f"compiled module 'halfjoint' for Python {py} not importable; looked in "
            + "; ".join(tried)
            + f". Install the release zip for your Blender, or build it in the checkout with: "
            f"{BUILD_COMMAND}"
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
