"""Lays out the installed tree of the ``halfjoint`` wheel for the Python running this script.

    python3 scripts/packaging/wheel_tree.py BUILD_DIR TREE

Run by the Python the module was built for (the host's /usr/bin/python3, or the chroot's):
it checks that BUILD_DIR/python holds that Python's ``halfjoint<EXT_SUFFIX>`` and writes TREE
with the module and ``halfjoint-<version>.dist-info/{METADATA,WHEEL}``; ``wheel pack TREE``
(python3-wheel, on the host) then adds RECORD and zips it. The tag is this interpreter's, the
way bdist_wheel computes it: ``cp<XY>-cp<XY>[t]-<sysconfig platform>``, i.e.
``cp313-cp313-linux_x86_64`` -- a plain linux tag, not manylinux (docs/PACKAGING.md).
Stdlib only: the chroots have no setuptools or wheel.
"""

import os
import shutil
import sys
import sysconfig

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from version import manifest_version  # noqa: E402

SUMMARY = "Joint-level muscle fatigue model (Rodriguez, Boulic & Meziat): the compiled module"


def wheel_tag() -> str:
    py = f"cp{sys.version_info.major}{sys.version_info.minor}"
    abi = py + ("t" if sysconfig.get_config_var("Py_GIL_DISABLED") else "")
    platform = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    return f"{py}-{abi}-{platform}"


def main(argv) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    build, tree = argv[1], argv[2]
    name = "halfjoint" + sysconfig.get_config_var("EXT_SUFFIX")
    so = os.path.join(build, "python", name)
    if not os.path.isfile(so):
        print(
            f"wheel_tree: no {so}: build the module for Python "
            f"{sys.version.split()[0]} first (bash scripts/build.sh {build})",
            file=sys.stderr,
        )
        return 1
    version = manifest_version()
    if os.path.isdir(tree):
        shutil.rmtree(tree)
    info = os.path.join(tree, f"halfjoint-{version}.dist-info")
    os.makedirs(info)
    shutil.copy2(so, os.path.join(tree, name))
    with open(os.path.join(info, "METADATA"), "w", encoding="utf-8") as fh:
        fh.write(
            f"Metadata-Version: 2.1\nName: halfjoint\nVersion: {version}\nSummary: {SUMMARY}\n"
            "License: GPL-3.0-or-later\nRequires-Python: "
            f"=={sys.version_info.major}.{sys.version_info.minor}.*\nRequires-Dist: numpy\n"
        )
    with open(os.path.join(info, "WHEEL"), "w", encoding="utf-8") as fh:
        fh.write(
            "Wheel-Version: 1.0\nGenerator: halfjoint scripts/packaging/wheel_tree.py\n"
            f"Root-Is-Purelib: false\nTag: {wheel_tag()}\n"
        )
    print(f"wheel_tree: {tree} ({name}, {wheel_tag()})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
