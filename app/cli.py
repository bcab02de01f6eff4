"""The `emma` command: one sub-command per module of `app.commands`."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# Each module defines `register(subparsers)`, which adds its parser and sets `handler`.
COMMANDS = (
    "serve",
    "drive_sim",
    "estop",
    "users",
    "audit",
    "recordings",
    "replay",
    "train",
    "plot",
    "export_urdf",
    "bench",
)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The `emma` parser: every sub-command, or `only` that one (the module's name)."""
    parser = argparse.ArgumentParser(
        prog="emma", description="EMMA station: control, train and inspect the EMMA arm."
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS if only is None else (only,):
        importlib.import_module(f"app.commands.{name}").register(subparsers)
    return parser


def command_of(argv: Sequence[str]) -> str | None:
    """The module of the sub-command `argv` starts with, or None (none, an option first, or
    a word that is not one: the whole parser then says what is allowed)."""
    if not argv or argv[0].startswith("-") or "_" in argv[0]:
        return None  # (`drive_sim` is not a command's name: `drive-sim` is)
    name = argv[0].replace("-", "_")
    return name if name in COMMANDS else None


def main(argv: Sequence[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    # Only the named sub-command's module: `emma estop` need not import the station, the
    # trainer and the plots first (1.6 s before the stop went out).
    parser = build_parser(command_of(words))
    args = parser.parse_args(words)
    result = args.handler(args)
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
