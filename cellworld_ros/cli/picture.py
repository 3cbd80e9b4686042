"""``picture``: the same command as ``cellworld_picture`` (its own parser and options)."""

from __future__ import annotations

import argparse

NAME = "picture"


def register(commands) -> None:
    # Listed for --help and completion; main() hands every argument to the picture tool itself.
    sub = commands.add_parser(NAME, add_help=False, help="draw the running node's world to a PNG",
                              description="Draw the running node's world to a PNG "
                              "(cellworld_picture; 'cellworld picture --help' for its options).")
    sub.add_argument("arguments", nargs=argparse.REMAINDER)
    sub.set_defaults(run=lambda args: delegate(args.arguments))


def delegate(arguments: list[str]) -> int:
    from ..tools import picture
    return int(picture.main([f"cellworld {NAME}", *arguments]) or 0)
