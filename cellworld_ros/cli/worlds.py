"""``save NAME``, ``load NAME``, ``worlds``: snapshots in the node's worlds directory."""

from __future__ import annotations

from .node_client import NodeClient, node_options


def register(commands) -> None:
    parent = node_options()
    for name, service, text in (("save", "save_world", "save the world as snapshot NAME"),
                                ("load", "load_world", "continue from snapshot NAME")):
        sub = commands.add_parser(name, parents=[parent], help=text,
                                  description=f"{text[0].upper()}{text[1:]} (~/{service}).")
        sub.add_argument("name", metavar="NAME", help="the snapshot's name (no path)")
        sub.set_defaults(run=lambda args, service=service: _snapshot(args, service))
    listing = commands.add_parser("worlds", parents=[parent], help="list the saved snapshots",
                                  description="List the node's snapshots (~/list_worlds).")
    listing.set_defaults(run=_list)


def _snapshot(args, service: str) -> int:
    with NodeClient(args) as node:
        print(node.edit(service, name=args.name))
    return 0


def _list(args) -> int:
    with NodeClient(args) as node:
        names = node.trigger("list_worlds")
    if names:
        print(names)
    return 0
