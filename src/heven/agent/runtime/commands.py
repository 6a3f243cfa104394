"""What the deliberative planner tells the reactive controller, and the thread-safe queue
between them.

The planner pushes commands; the controller takes the newest one at each tick (an older
command that was never taken is superseded: a refined target replaces a coarse one). The
queue also carries the planner's heartbeat, which the watchdog reads.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class GoTo:
    """Drive to free floor within `radius` metres of the point `xy` (2,), world frame.

    label: what the target is ("room:2", "pillar:7", ...), for logs. tolerance: m, how near
    the planned path's end arrival is (None: the follower's `goal_tolerance`); a small one
    makes the robot drive into the region, not stop short of its edge. A GoTo whose point,
    radius and tolerance equal the current one's does not make the controller re-plan.
    """

    xy: np.ndarray
    radius: float = 0.8
    label: str = ""
    tolerance: float | None = None

    def same_goal(self, other: object) -> bool:
        return (
            isinstance(other, GoTo)
            and self.radius == other.radius
            and self.tolerance == other.tolerance
            and bool(np.allclose(self.xy, other.xy))
        )


@dataclass(frozen=True)
class Face:
    """Turn in place until facing the point `xy` (2,), world frame."""

    xy: np.ndarray
    label: str = ""


@dataclass(frozen=True)
class Halt:
    """Stand still."""

    reason: str = ""


Command = GoTo | Face | Halt


@dataclass
class CommandQueue:
    """Latest-wins, thread-safe command channel from the planner to the controller.

    `put` replaces any command not yet taken and counts as a heartbeat; `beat` is a heartbeat
    without a command. Times are the caller's clock, seconds.
    """

    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)
    _pending: Command | None = field(default=None, init=False)
    _last_beat: float | None = field(default=None, init=False)
    pushed: int = field(default=0, init=False)

    def put(self, command: Command, now: float) -> None:
        with self._lock:
            self._pending = command
            self._last_beat = now
            self.pushed += 1

    def beat(self, now: float) -> None:
        with self._lock:
            self._last_beat = now

    def take(self) -> Command | None:
        """The newest command not yet taken, or None."""
        with self._lock:
            command, self._pending = self._pending, None
            return command

    def silence(self, now: float) -> float:
        """Seconds since the last heartbeat (0 before the first one)."""
        with self._lock:
            return 0.0 if self._last_beat is None else now - self._last_beat
