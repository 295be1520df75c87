"""What makes a shot's outputs what they are: the resume key, and the module's version.

A finished shot folder holds ``shot.json`` with its key: the SHA-256 of the input file's
content, the per-shot command's parsed options (every option of bake or analyze, defaults
included, so ``--time-scale 2`` and ``--time-scale 2.0`` are one key) and the module's
version. A shot whose key matches a finished folder is not run again (``--force`` runs it).
The input's path is not in the key (a moved file is the same shot); its content is.
"""

import hashlib
import json
import os

KEY_FORMAT = 1  # bumped when what goes into the key changes
# Namespace entries that are not settings of the shot's outputs.
NOT_SETTINGS = ("out", "force", "command", "run", "scene", "clip", "save")


def module_version() -> str:
    """The add-on's version (``halfjoint_fatigue.__version__`` once the package defines one,
    else ``bl_info["version"]``): outputs of another version are not reused."""
    import halfjoint_fatigue

    v = getattr(halfjoint_fatigue, "__version__", None)
    if v:
        return str(v)
    return ".".join(str(x) for x in halfjoint_fatigue.bl_info["version"])


def file_sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def input_of(ns) -> str:
    return os.path.abspath(getattr(ns, "scene", None) or ns.clip)


def options_of(ns) -> dict:
    """The parsed options that shape the outputs, JSON-ready and in a fixed order (a frame
    range as its two numbers: ``1:20`` and `` 1 : 20`` are one shot)."""
    from halfjoint_fatigue.core import frame_range

    opts = {k: v for k, v in sorted(vars(ns).items()) if k not in NOT_SETTINGS}
    if isinstance(opts.get("frames"), str):
        opts["frames"] = list(frame_range.parse(opts["frames"]))
    return opts


def shot_key(ns, input_sha256: str) -> str:
    doc = {
        "format": KEY_FORMAT,
        "task": ns.command,
        "input_sha256": input_sha256,
        "options": options_of(ns),
        "module_version": module_version(),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def parse_command(command_args: list):
    """The per-shot command's arguments (``bake SCENE ...``) parsed by its own parser."""
    from .main import build_parser

    return build_parser().parse_args([*command_args, "--out", "-"])
