"""Faults of the node's parts, each reported once.

A part is ``stepping`` or a view (``points``, ``markers``, a camera, the live view...). A fault
stops that part alone: stepping pauses, a view stops publishing, and everything else goes on.
The fault is logged once, as one error, and stays on ``/diagnostics`` (level ERROR, value
``fault``) until the user resumes: ``set_paused false``, ``reset_simulation`` or ``load_world``
clears every fault and lets each part try again.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

STEPPING = "stepping"


class Faults:
    def __init__(self, log_error: Callable[[str], None]) -> None:
        self._log_error = log_error
        self._reasons: dict[str, str] = {}
        self._lock = threading.Lock()  # views fault on their own thread

    def report(self, part: str, exc: BaseException) -> None:
        """Record that ``part`` failed with ``exc``; logged only if it was not failing yet."""
        reason = f"{type(exc).__name__}: {exc}"
        with self._lock:
            new = part not in self._reasons
            self._reasons.setdefault(part, reason)
        if new:
            what = "stepping paused" if part == STEPPING else f"{part} stopped"
            self._log_error(f"fault in {part}: {reason}; {what} until set_paused false, "
                            f"reset_simulation or load_world")

    def __contains__(self, part: str) -> bool:
        return part in self._reasons

    def clear(self) -> None:
        with self._lock:
            self._reasons.clear()

    def summary(self) -> str:
        """``part: reason`` for every active fault, ``; `` between them; '' when none."""
        with self._lock:
            return "; ".join(f"{part}: {reason}" for part, reason in sorted(self._reasons.items()))
