"""The ``cellworld_node`` command's entry point.

Importing the node takes a second or more (rclpy, numba, the kernels' modules) before its
``main`` can take over Ctrl-C and SIGTERM. A stop in that second ends the process here at once
with exit 0, as a stop at any later moment does (Python's own handling would print a
KeyboardInterrupt traceback, and SIGTERM would end it without an exit code): nothing has
started yet that needs an orderly end.
"""

from __future__ import annotations

import os
import signal
import sys

_STOPS = (signal.SIGINT, signal.SIGTERM)


def _stopped_while_importing(signum, frame) -> None:
    os._exit(0)


def main() -> int:
    before = {s: signal.signal(s, _stopped_while_importing) for s in _STOPS}
    from .node import main as node_main
    for s, handler in before.items():  # the node installs its own (rclpy's chains to these)
        signal.signal(s, handler)
    return node_main()


if __name__ == "__main__":
    sys.exit(main())
