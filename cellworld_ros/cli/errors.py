"""The one exception of the command line: a message for stderr and an exit code."""

from __future__ import annotations

#: Exit code of a refusal, a failed check or no node in reach.
FAILED = 1
#: Exit code of a usage error (argparse's own).
USAGE = 2


class CliError(Exception):
    """Printed as ``cellworld COMMAND: message`` on stderr; the command exits with ``code``."""

    def __init__(self, message: str, code: int = FAILED) -> None:
        super().__init__(message)
        self.code = code


def refused(reason: str) -> CliError:
    """The error for a request the node refused, with the node's reason."""
    reason = reason or "the node gave no reason"
    return CliError(reason if reason.startswith("refused") else f"refused: {reason}")
