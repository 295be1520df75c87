"""Argument parsing and subcommand dispatch for ``scripts/halfjoint``."""

import argparse
import importlib
import sys

# Subcommands, each in its own module of this package (a "-" in a name is "_" in its
# module's); one appears as soon as its module exists.
SUBCOMMANDS = ("bake", "render", "analyze", "batch", "batch-shot")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="halfjoint",
        description="Joint-level muscle fatigue on Blender scenes (runs Blender headless).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        module = f"halfjoint_cli.{name.replace('-', '_')}"
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        p = mod.add_parser(sub)
        p.set_defaults(run=mod.run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except UsageError as exc:
        print(f"halfjoint {args.command}: error: {exc}", file=sys.stderr)
        return 2


class UsageError(Exception):
    """Bad input the user can fix (missing file, bad range): exit code 2, one clear line."""
