"""The one version of halfjoint: ``version`` in addon/halfjoint_fatigue/blender_manifest.toml.

CMake reads the same line (CMakeLists.txt) for the module's ``__version__``; the wheels, the
zips and ``bl_info`` follow it (``check`` says when ``bl_info`` does not). Stdlib only, no
tomllib (any Python 3 runs it).

    python3 scripts/packaging/version.py          prints the version
    python3 scripts/packaging/version.py check    exit 1 unless bl_info's version is the same
"""

import ast
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ADDON = os.path.join(ROOT, "addon", "halfjoint_fatigue")
MANIFEST = os.path.join(ADDON, "blender_manifest.toml")
INIT = os.path.join(ADDON, "__init__.py")
VERSION_LINE = re.compile(r'^version = "(\d+\.\d+\.\d+)"\s*$', re.M)


def manifest_version(path=MANIFEST) -> str:
    with open(path, encoding="utf-8") as fh:
        m = VERSION_LINE.search(fh.read())
    if m is None:
        raise SystemExit(f"{path}: no line 'version = \"X.Y.Z\"'")
    return m.group(1)


def bl_info_version(path=INIT) -> str:
    # Blender 3.x reads bl_info as a literal (addon_utils parses, does not import): so does this.
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), path)
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "bl_info" for t in node.targets
        ):
            return ".".join(str(n) for n in ast.literal_eval(node.value)["version"])
    raise SystemExit(f"{path}: no bl_info")


def main(argv) -> int:
    version = manifest_version()
    if argv[1:] == ["check"]:
        info = bl_info_version()
        if info != version:
            print(
                f"version mismatch: blender_manifest.toml says {version}, bl_info in "
                f"addon/halfjoint_fatigue/__init__.py says {info}: make them equal",
                file=sys.stderr,
            )
            return 1
        return 0
    if argv[1:]:
        print(__doc__, file=sys.stderr)
        return 2
    print(version)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
