"""Makes the compiled module `halfjoint` importable for the Python tests.

If `import halfjoint` already works (PYTHONPATH set, e.g. PYTHONPATH=build-kin/python),
that module is used. Otherwise the default build directory `build/python` of this
checkout is put first on sys.path. If the module still cannot be imported, collection
stops with an error saying how to build it: a missing module must never turn into
silently skipped tests.
"""

import importlib
import pathlib
import sys

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT_MODULE_DIR = REPO_ROOT / "build" / "python"


def _import_halfjoint():
    try:
        return importlib.import_module("halfjoint")
    except ImportError as first_error:
        sys.path.insert(0, str(DEFAULT_MODULE_DIR))
        try:
            return importlib.import_module("halfjoint")
        except ImportError as error:
            raise ImportError(
                "cannot import the compiled module 'halfjoint' "
                f"(first attempt: {first_error}; then from {DEFAULT_MODULE_DIR}: {error}). "
                "Build it first with `bash scripts/build.sh` (it lands in build/python), "
                "or point PYTHONPATH at another build's python/ directory, and run the "
                "tests with the interpreter it was built for (/usr/bin/python3)."
            ) from error


halfjoint = _import_halfjoint()
