"""Argument parsing and subcommand dispatch for ``scripts/halfjoint``."""

import argparse
import importlib
import sys

# Subcommands, each in its own module of this package. "render" is listed here and
# appears as soon as halfjoint_cli/render.py exists.
SUBCOMMANDS = ("bake", "render", "analyze")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="halfjoint",
        description="Joint-level muscle fatigue on Blender scenes (runs Blender headless).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        try:
            mod = importlib.import_module(f"halfjoint_cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"halfjoint_cli.{name}":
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
