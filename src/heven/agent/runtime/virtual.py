"""The episode loop on a virtual clock (simulation): deterministic, no threads.

The control loop ticks the controller and the robot; each `send_command` advances the robot's
virtual clock by one tick. The planner is a generator stepped by the loop: a VLM call issued
at time t is answered at once by the simulated backend and its result handed back at t + L
(L the latency it reports) by an `EventScheduler`, while the controller keeps ticking.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from heven.agent.runtime.config import RuntimeConfig
from heven.agent.runtime.effects import Arrival, Arrive, Ask, Elapsed, Interrupt, Look, Planner
from heven.agent.runtime.episode import EpisodeBase
from heven.agent.runtime.record import EpisodeRecord
from heven.agent.runtime.scheduler import EventScheduler
from heven.core import Robot
from heven.core.grid import FloorGrid

log = logging.getLogger(__name__)


class VirtualEpisode(EpisodeBase):
    """Run with `run()`; see the module docstring."""

    def run(self) -> EpisodeRecord:
        self.scheduler = EventScheduler(self.robot.clock)
        self._plan = self.planner.run()
        self._waiting: str | None = None
        self._deadline: float | None = None  # of the Arrive waited for
        self._interrupt: list[Any] = []
        self._resume(None)
        while not self.ended:
            self.scheduler.run_due()
            if self.ended:
                break
            if self._waiting == "arrive":
                self.queue.beat(self.robot.clock.now())
            verdict = self.config.watchdog.verdict(self.queue, self.robot.clock.now(), True)
            if verdict:
                self.end("error", verdict)
                break
            self.tick()
            if self._waiting == "arrive" and self.arrival_ready() and not self.ended:
                self._waiting = None
                self._resume(Arrival(self.arrived()))
            elif (
                self._waiting == "arrive"
                and self._deadline is not None
                and self.robot.clock.now() >= self._deadline
                and not self.ended
            ):
                self._waiting = None
                self._resume(Elapsed())
        return self.record

    def _resume(self, value: Any) -> None:
        """Step the planner until it waits for something, or ends."""
        while not self.ended:
            try:
                effect = self._plan.send(value)
            except StopIteration as stop:
                result = stop.value
                self.end(result.end_reason, result.reason)
                return
            except Exception as error:  # a planner bug ends the episode, not the benchmark
                log.exception("the planner failed")
                self.end("error", f"planner failed: {type(error).__name__}: {error}")
                return
            self.queue.beat(self.robot.clock.now())
            value = None
            if self.apply_simple(effect):
                continue
            if isinstance(effect, Ask):
                self._waiting = "ask"
                self._issue(effect, self._answer)
                return
            if isinstance(effect, Look):
                value = self.robot.observe()
                self.record.frames += 1
                continue
            if isinstance(effect, Arrive):
                if self._interrupt:
                    value = Interrupt(self._interrupt.pop(0))
                elif self.arrival_ready():
                    value = Arrival(self.arrived())
                else:
                    self._waiting = "arrive"
                    now = self.robot.clock.now()
                    self._deadline = None if effect.timeout is None else now + effect.timeout
                    return
                continue
            raise TypeError(f"unknown planner effect {effect!r}")

    def _answer(self, ask: Ask, result: Any) -> None:
        self._waiting = None
        self._resume(result)

    def _issue(self, ask: Ask, deliver: Callable[[Ask, Any], None]) -> None:
        issued = self.robot.clock.now()
        try:
            result = ask.call()
        except Exception as error:  # a VLM never raises: this is a bug; end the episode
            log.exception("a %s call failed", ask.kind)
            self.end("error", f"{ask.kind} call raised {type(error).__name__}: {error}")
            return
        latency = max(0.0, float(result.usage.latency_s))
        self.log_call(ask, issued, issued + latency, result)
        self.pending_vlm += 1

        def handover() -> None:
            self.pending_vlm -= 1
            if not self.ended:
                deliver(ask, result)

        self.scheduler.after(latency, handover)

    def start_check(self, ask: Ask) -> None:
        self._issue(ask, self._checked)

    def _checked(self, ask: Ask, result: Any) -> None:
        if not self.planner.interrupts(ask, result):
            return
        if self._waiting == "arrive":
            self._waiting = None
            self._resume(Interrupt(ask.tag))
        else:
            self._interrupt.append(ask.tag)


def run_virtual(
    robot: Robot, planner: Planner, grid: FloorGrid, config: RuntimeConfig | None = None
) -> EpisodeRecord:
    """Run one episode on the robot's virtual clock (see VirtualEpisode)."""
    return VirtualEpisode(robot, planner, grid, config).run()
