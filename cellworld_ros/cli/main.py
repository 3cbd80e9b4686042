# PYTHON_ARGCOMPLETE_OK
"""``cellworld``: drive a running cellworld node from a shell, record and replay its runs.

One console script with subcommands (``cellworld --help``). Each subcommand lives in a module
of this package that adds its parser in ``register(subparsers)`` and sets ``run`` to a function
``run(args) -> int``. Exit codes: 0 success, 1 the node refused, a check failed or no node was
in reach, 2 a usage error (argparse's own code). Modules import rclpy only when a command runs,
so ``--help`` and shell completion stay fast.
"""

from __future__ import annotations

import argparse
import os
import sys

from . import (agent, bag, control, edit, export, param, picture, play, record, replay, status,
               worlds)
from .errors import CliError

#: The subcommand modules, in the order ``--help`` lists them.
MODULES = (status, edit, control, worlds, param, picture, agent, record, bag, play, replay, export)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cellworld", description="Drive a running cellworld node from a shell; record, "
        "inspect, play, replay and export its runs.",
        epilog="Exit codes: 0 success, 1 the node refused, a check failed or no node in reach, "
        "2 usage error. 'cellworld COMMAND --help' describes each command.")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in MODULES:
        module.register(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        import argcomplete
        argcomplete.autocomplete(parser)
    except ImportError:  # completion is a convenience; the command works without it
        pass
    if argv[:1] == [picture.NAME]:  # its own parser, help included
        return picture.delegate(argv[1:])
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except CliError as exc:
        print(f"cellworld {args.command}: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # output piped into head and the like: the reader had enough
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
