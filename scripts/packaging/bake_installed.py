"""Inside Blender: a bake through the add-on as a user installed it, not the checkout.

    blender --background --python-exit-code 1 --python bake_installed.py -- \
        --package PKG [--legacy-zip ZIP] --scene S.blend --out DIR --frames A:B --checkout ROOT

PKG is the installed add-on's module: ``bl_ext.user_default.halfjoint_fatigue`` for an
extension that ``blender --command extension install-file -r user_default -e`` installed and
enabled (Blender 4.2+), or ``halfjoint_fatigue`` for the legacy zip, which this script installs
first with ``bpy.ops.preferences.addon_install`` (into $BLENDER_USER_SCRIPTS) and enables.
It fails unless the add-on and the compiled module come from outside ROOT (the checkout) and
no ``sys.path`` entry is in ROOT; then it bakes frames A:B of the scene the way
``scripts/halfjoint bake`` does (the fatigue.csv must be the same) and writes the reports.
Exit code 0 done, 1 anything wrong (one line ``bake_installed: error: ...``).
"""

import argparse
import importlib
import os
import sys

import addon_utils
import bpy


def fail(msg):
    print(f"bake_installed: error: {msg}", file=sys.stderr)
    sys.stderr.flush()
    os._exit(1)


def inside(path, root):
    path, root = os.path.realpath(path), os.path.realpath(root)
    return path == root or path.startswith(root + os.sep)


def parse():
    p = argparse.ArgumentParser(prog="bake_installed.py")
    p.add_argument("--package", required=True)
    p.add_argument("--legacy-zip")
    p.add_argument("--scene", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--frames", required=True)
    p.add_argument("--checkout", required=True)
    return p.parse_args(sys.argv[sys.argv.index("--") + 1 :])


class _Layout:
    """Stands in for a panel's layout: every call returns a layout, labels are recorded."""

    def __init__(self, labels):
        self._labels = labels

    def label(self, text="", **_kw):
        self._labels.append(text)

    def __getattr__(self, _name):
        return lambda *a, **kw: _Layout(self._labels)


def sidebar_labels():
    """The texts the installed add-on's Rig Status panel draws now (no window needed)."""
    labels = []
    panel = type("Panel", (), {"layout": _Layout(labels)})()
    bpy.types.HALFJOINT_PT_fatigue.draw(panel, bpy.context)
    return labels


def raise_(exc):
    raise exc


def main():
    args = parse()
    on_path = [p for p in sys.path if p and inside(p, args.checkout)]
    if on_path:
        fail(f"the checkout is on sys.path: {on_path}")
    if args.legacy_zip:
        if bpy.ops.preferences.addon_install(overwrite=True, filepath=args.legacy_zip) != {
            "FINISHED"
        }:
            fail(f"addon_install did not install {args.legacy_zip}")
        addon_utils.modules_refresh()
    addon_utils.enable(args.package, default_set=True, handle_error=raise_)
    pkg = importlib.import_module(args.package)
    native = importlib.import_module(args.package + ".native")
    bake = importlib.import_module(args.package + ".bake")
    reports = importlib.import_module(args.package + ".core.reports")
    hj = native.load()
    if hj is None:
        fail(native.error)
    for what, path in (("the add-on", pkg.__file__), ("the module", hj.__file__)):
        if inside(path, args.checkout):
            fail(f"{what} comes from the checkout: {path}")
    print(f"bake_installed: add-on {pkg.__file__}")
    print(f"bake_installed: module {hj.__version__} from {native.source}")
    shown = sidebar_labels()
    if f"Module {hj.__version__} loaded" not in shown:
        fail(f"the sidebar does not show 'Module {hj.__version__} loaded': {shown}")
    print(f"bake_installed: sidebar shows 'Module {hj.__version__} loaded'")

    bpy.ops.wm.open_mainfile(filepath=args.scene, load_ui=False)
    scene = bpy.context.scene
    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    obj = scene.halfjoint.armature or (arms[0] if len(arms) == 1 else None)
    if obj is None:
        fail(f"{args.scene}: no single armature")
    a, b = (int(x) for x in args.frames.split(":"))
    job = bake.BakeJob(scene, obj, a, b)
    job.run(report=lambda line: None)
    rec = job.record()
    rec.settings["guards"] = bool(scene.halfjoint.guards)
    rec.settings["scene"] = args.scene
    rec.settings["timings_s"] = job.timings
    for p in reports.write_all(rec, args.out, force=True).values():
        print(f"bake_installed: wrote {p}")


try:
    main()
except SystemExit:
    raise
except BaseException as exc:  # noqa: BLE001 - one line and exit 1, as Blender would swallow it
    import traceback

    traceback.print_exc()
    fail(f"{type(exc).__name__}: {exc}")
sys.stdout.flush()
os._exit(0)
