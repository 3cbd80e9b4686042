"""Processes as /proc shows them, for the tests that check what a node or a worker left running
(import as ``from processes import ...``)."""

from __future__ import annotations

from pathlib import Path


def _fields(stat: Path) -> list[str]:
    """The fields of a /proc/<pid>/stat after the command's name (which may hold spaces)."""
    return stat.read_text().rsplit(")", 1)[1].split()


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, ended but not yet reaped, does not)."""
    try:
        return _fields(Path("/proc") / str(pid) / "stat")[0] != "Z"
    except OSError:
        return False


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid``."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = _fields(stat)
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found
