"""Clocks: the wall clock for a robot, a virtual clock for deterministic simulation."""

from __future__ import annotations

import time


class WallClock:
    """Monotonic wall time in seconds."""

    def now(self) -> float:
        return time.monotonic()


class VirtualClock:
    """Simulated time in seconds that moves only when `advance` is called."""

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)

    def now(self) -> float:
        return self._now

    def advance(self, seconds: float) -> float:
        """Move time forward by `seconds` (>= 0) and return the new time."""
        if seconds < 0:
            raise ValueError(f"a virtual clock cannot go back ({seconds} s)")
        self._now += seconds
        return self._now
