"""``spawn``, ``remove``, ``clear``, ``reset``: change the world (the node's editing services).

Regions as interfaces.md has them: ``--box`` (metres: min xyz, max xyz), ``--sphere`` (centre
xyz, radius), ``--cells`` (i j k triples), ``--points`` (x y z triples, metres).
"""

from __future__ import annotations

import argparse

from .node_client import NodeClient, node_options


def _region_options(parser: argparse.ArgumentParser, required: bool) -> None:
    group = parser.add_mutually_exclusive_group(required=required)
    group.add_argument("--box", nargs=6, type=float, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                       help="a box, metres: min corner, max corner")
    group.add_argument("--sphere", nargs=4, type=float, metavar=("CX", "CY", "CZ", "R"),
                       help="a sphere, metres: centre and radius")
    group.add_argument("--cells", nargs="+", type=int, metavar="I J K",
                       help="cells by index, flat i j k triples")
    group.add_argument("--points", nargs="+", type=float, metavar="X Y Z",
                       help="the cells holding these points, flat x y z triples (metres)")


def _region(parser: argparse.ArgumentParser, args: argparse.Namespace) -> dict:
    """The one region given, as request parameters; a usage error for a broken triple list."""
    for kind in ("cells", "points"):
        values = getattr(args, kind)
        if values is not None and len(values) % 3:
            parser.error(f"--{kind} takes triples (i j k or x y z), got {len(values)} numbers")
    return {kind: list(getattr(args, kind)) for kind in ("box", "sphere", "cells", "points")
            if getattr(args, kind) is not None}


def register(commands) -> None:
    parent = node_options()
    spawn = commands.add_parser("spawn", parents=[parent], help="put matter in a region",
                                description="Put ELEMENT in a region (~/spawn).")
    spawn.add_argument("element", metavar="ELEMENT", help="an element name (not vacuum)")
    _region_options(spawn, required=True)
    spawn.add_argument("--mode", choices=("fill", "replace"), default="fill",
                       help="fill: only vacuum cells (default); replace: whatever is there")
    spawn.set_defaults(run=lambda args: _spawn(spawn, args))

    remove = commands.add_parser("remove", parents=[parent], help="take matter out of a region",
                                 description="Remove matter (only ELEMENT, if given) from a "
                                 "region (~/remove).")
    remove.add_argument("element", metavar="ELEMENT", nargs="?", help="only this element")
    _region_options(remove, required=True)
    remove.set_defaults(run=lambda args: _remove(remove, args))

    for name, service, text in (("clear", "clear", "remove all matter"),
                                ("reset", "reset_simulation", "back to the initial scene, step 0")):
        sub = commands.add_parser(name, parents=[parent], help=text,
                                  description=f"{text[0].upper()}{text[1:]} (~/{service}).")
        sub.set_defaults(run=lambda args, service=service: _trigger(args, service))


def _spawn(parser, args) -> int:
    params = {**_region(parser, args), "element": args.element, "mode": args.mode}
    with NodeClient(args) as node:
        print(node.edit("spawn", **params))
    return 0


def _remove(parser, args) -> int:
    params = _region(parser, args)
    if args.element:
        params["element"] = args.element
    with NodeClient(args) as node:
        print(node.edit("remove", **params))
    return 0


def _trigger(args, service: str) -> int:
    with NodeClient(args) as node:
        print(node.trigger(service))
    return 0
