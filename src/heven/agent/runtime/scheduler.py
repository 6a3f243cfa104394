"""An event scheduler on a virtual clock: callbacks due at given virtual times.

In simulation a VLM call issued at time t is answered at once by a simulated backend, which
reports the latency L it models; the scheduler holds the answer back and hands it over at
t + L, while the control loop keeps ticking (and advancing the clock) in between.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable

from heven.core import Clock


class EventScheduler:
    """Callbacks ordered by due time, then by the order they were scheduled (deterministic)."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self._events: list[tuple[float, int, Callable[[], None]]] = []
        self._order = itertools.count()

    def __len__(self) -> int:
        return len(self._events)

    def at(self, time: float, callback: Callable[[], None]) -> None:
        """Run `callback` once the clock reaches `time` (seconds)."""
        heapq.heappush(self._events, (float(time), next(self._order), callback))

    def after(self, delay: float, callback: Callable[[], None]) -> None:
        """Run `callback` `delay` seconds (>= 0) from now."""
        self.at(self.clock.now() + max(0.0, delay), callback)

    def run_due(self) -> int:
        """Run every callback due by now (including ones they schedule for now); their count."""
        ran = 0
        while self._events and self._events[0][0] <= self.clock.now() + 1e-9:
            _, _, callback = heapq.heappop(self._events)
            callback()
            ran += 1
        return ran
