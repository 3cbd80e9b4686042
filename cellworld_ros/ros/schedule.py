"""How many steps a tick of the step timer takes, so that the node keeps its step rate.

A timer tick that comes late (the executor was answering requests: the node's services go
before its step timer) would lose its step, and a node flooded with requests would step
slower than ``step_rate_hz``. The schedule counts the steps due since it started and lets a
late tick take the ones it owes, a few at most. A node that cannot keep its rate at all
(flat out: the rate is above what the kernel reaches, one step takes longer than a period)
takes one step a tick and starts the count again, so that no tick ever grows long: a request
that arrives during a tick waits for one step, never for several.
"""

from __future__ import annotations

import math
import time

#: The most steps one tick takes (one due, the rest owed).
MAX_STEPS_PER_TICK = 4


class StepSchedule:
    def __init__(self, rate_hz: float, clock=time.monotonic) -> None:
        self._rate = rate_hz
        self._clock = clock
        self.restart()

    def restart(self, rate_hz: float | None = None) -> None:
        """Count from now (after a pause, or at a new rate)."""
        if rate_hz is not None:
            self._rate = rate_hz
        self._start = self._clock()
        self._taken = 0

    def steps_due(self, step_s: float = 0.0) -> int:
        """The steps this tick takes (at least one), counted as taken; ``step_s`` is how long
        the last step took (0: unknown)."""
        # (the tolerance: a tick exactly on a step's time counts it, whatever the rounding)
        due = math.floor((self._clock() - self._start) * self._rate + 1e-6) - self._taken
        if due > MAX_STEPS_PER_TICK or step_s * self._rate >= 1.0:
            # this rate cannot be kept: one a tick, count anew (without the step time, the
            # first late tick after a restart would take the steps its own step made due)
            self.restart()
            return 1
        steps = max(1, due)
        self._taken += steps
        return steps
