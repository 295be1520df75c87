"""The ``package`` stage: the release zips built and installed as a user installs them.

``bash scripts/package.sh all`` (docs/PACKAGING.md): the module's wheels for Python 3.11
(host), 3.13 (Debian 13 chroot) and 3.14 (sid chroot), the extension zip and the legacy zip;
then each installed into a clean user folder of Blender 3.4, 4.3 and 5.2 and a sample bake
through it compared byte for byte with the checkout's CLI. It reuses the build folders of the
``build``, ``blender43`` and ``blender52`` stages (nothing is rebuilt) and costs about 1 min 15 s
here. It needs both chroots: SKIP when either target is not wanted (not root, ...) or sid
cannot be prepared (exit 75), as for the 5.2 stages.
"""

from __future__ import annotations

from testing import chroots
from testing.runner import Context, Outcome, by_exit_code, skipped


def package(ctx: Context) -> Outcome:
    for target in chroots.TARGETS:
        why = chroots.why_not_wanted(ctx, target)
        if why:
            return skipped(f"Blender {target}: {why}")
        held = chroots._wait_prepare(ctx, target, "package")
        if held:
            return held
    rc, _ = ctx.run(["bash", "scripts/package.sh", "all"], env={"HALFJOINT_BUILD": str(ctx.build)})
    if rc == chroots.EX_UNAVAILABLE:
        return skipped("a chroot could not be prepared (blender_chroot.sh exit 75)")
    return by_exit_code(rc)
