"""The errors the core library raises. Each message names what was wrong and what is allowed."""


class CellworldError(Exception):
    """Base class of every error of the core library."""


class ElementTableError(CellworldError):
    """The element and reaction table is invalid."""


class SceneError(CellworldError):
    """A scene description is invalid."""


class EditError(CellworldError):
    """An edit request is invalid; the world was not changed."""


class SnapshotError(CellworldError):
    """A snapshot file could not be written or read; the world was not changed."""
