"""The watchdog: the robot stops safely if the planner dies or falls silent."""

from __future__ import annotations

from dataclasses import dataclass

from heven.agent.runtime.commands import CommandQueue


@dataclass(frozen=True)
class Watchdog:
    """stale_after: seconds without a planner heartbeat (a command or a beat on the queue)
    after which the robot is stopped. Longer than the VLM client's deadline (30 s), since a
    planner legitimately waits that long for an answer."""

    stale_after: float = 45.0

    def verdict(self, queue: CommandQueue, now: float, planner_alive: bool) -> str | None:
        """Why the robot must stop now, or None while all is well."""
        if not planner_alive:
            return "watchdog: the planner died"
        silence = queue.silence(now)
        if silence > self.stale_after:
            return f"watchdog: no planner heartbeat for {silence:.1f} s"
        return None
