"""Copies the add-on for a release: the extension's source folder, or the legacy add-on zip.

    python3 scripts/packaging/stage_addon.py extension STAGE WHEEL_DIR
        STAGE/halfjoint_fatigue: the add-on plus wheels/ holding exactly the wheels that
        blender_manifest.toml lists (`blender --command extension build` then zips it)
    python3 scripts/packaging/stage_addon.py legacy ZIP MODULE.so...
        ZIP: halfjoint_fatigue/ (the add-on, bl_info for Blender 3.4+) with the modules in
        halfjoint_fatigue/compiled/ (native.py looks there), one per Python version; without
        the manifest, so that any Blender installs it as a legacy add-on

The add-on is copied without caches, build products or an earlier compiled/ or wheels/.
Fails with one line naming the file when a listed wheel is missing, a built wheel is not
listed, or a wheel's version is not the manifest's.
"""

import os
import re
import shutil
import sys
import zipfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from version import ADDON, MANIFEST, manifest_version  # noqa: E402

IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "compiled", "wheels", "*.zip", ".*")
WHEELS_LIST = re.compile(r"^wheels\s*=\s*\[(.*?)\]", re.M | re.S)


def fail(msg):
    print(f"stage_addon: error: {msg}", file=sys.stderr)
    raise SystemExit(1)


def listed_wheels() -> list:
    """The manifest's ``wheels = [...]`` entries, as file names (read as text, no tomllib)."""
    with open(MANIFEST, encoding="utf-8") as fh:
        m = WHEELS_LIST.search(fh.read())
    if m is None:
        fail(f"{MANIFEST} lists no wheels (wheels = [...])")
    entries = re.findall(r'"([^"]+)"', m.group(1))
    for e in entries:
        if not e.startswith("./wheels/"):
            fail(f"{MANIFEST}: wheel {e!r} is not under ./wheels/")
    return [e[len("./wheels/") :] for e in entries]


def stage_extension(stage, wheel_dir):
    version = manifest_version()
    listed = listed_wheels()
    for name in listed:
        if not name.startswith(f"halfjoint-{version}-"):
            fail(f"{MANIFEST} lists {name}, not version {version}: update the wheels list")
        if not os.path.isfile(os.path.join(wheel_dir, name)):
            fail(f"{MANIFEST} lists {name}, which is not in {wheel_dir}: build it first")
    extra = sorted(set(n for n in os.listdir(wheel_dir) if n.endswith(".whl")) - set(listed))
    if extra:
        fail(f"{wheel_dir} holds {', '.join(extra)}, not listed in {MANIFEST}")
    dest = os.path.join(stage, "halfjoint_fatigue")
    if os.path.isdir(dest):
        shutil.rmtree(dest)
    shutil.copytree(ADDON, dest, ignore=IGNORE)
    os.makedirs(os.path.join(dest, "wheels"))
    for name in listed:
        shutil.copy2(os.path.join(wheel_dir, name), os.path.join(dest, "wheels", name))
    print(f"stage_addon: {dest} with {len(listed)} wheels")


def write_legacy(zip_path, modules):
    if not modules:
        fail("no module files given")
    for so in modules:
        if not os.path.isfile(so):
            fail(f"no module {so}")
    tmp = zip_path + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for folder, dirs, files in os.walk(ADDON):
            dirs[:] = sorted(d for d in dirs if not IGNORE(folder, [d]))
            for f in sorted(files):
                if IGNORE(folder, [f]) or f == "blender_manifest.toml":
                    continue  # no manifest: Blender 4.2+ would take the zip for an extension
                path = os.path.join(folder, f)
                z.write(path, os.path.join("halfjoint_fatigue", os.path.relpath(path, ADDON)))
        for so in modules:
            z.write(so, f"halfjoint_fatigue/compiled/{os.path.basename(so)}")
    os.replace(tmp, zip_path)
    print(f"stage_addon: {zip_path} with {', '.join(os.path.basename(m) for m in modules)}")


def main(argv) -> int:
    if len(argv) == 4 and argv[1] == "extension":
        stage_extension(argv[2], argv[3])
    elif len(argv) >= 4 and argv[1] == "legacy":
        write_legacy(argv[2], argv[3:])
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
