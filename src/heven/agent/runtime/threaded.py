"""The episode loop on the wall clock (a robot): the planner in its own thread, the controller
ticking at its rate in the caller's thread, on-the-move checks in a worker thread.

The planner thread executes each effect blocking (a VLM call takes its real time), and talks
to the controller only through the `CommandQueue`. The control loop sleeps until each tick's
deadline; the watchdog stops the robot when the planner thread dies or stops beating.
"""

from __future__ import annotations

import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from heven.agent.runtime.config import RuntimeConfig
from heven.agent.runtime.effects import Arrival, Arrive, Ask, Elapsed, Interrupt, Look, Planner
from heven.agent.runtime.episode import EpisodeBase
from heven.agent.runtime.record import EpisodeRecord
from heven.core import Robot
from heven.core.grid import FloorGrid
from heven.core.observation import STOP_COMMAND

log = logging.getLogger(__name__)

_WAIT_S = 0.05  # the planner re-checks for an arrival (and beats) this often


class ThreadedEpisode(EpisodeBase):
    """Run with `run()`; `tick_starts` holds the wall time (s) at which each tick began."""

    def run(self) -> EpisodeRecord:
        self.tick_starts: list[float] = []
        self._lock = threading.RLock()  # the robot and the episode state
        self._changed = threading.Condition(self._lock)
        self._interrupt: list[Any] = []
        self._planner_alive = True
        planner = threading.Thread(target=self._plan, name="heven-planner", daemon=True)
        checks = ThreadPoolExecutor(1, thread_name_prefix="heven-check")
        self._checks = checks
        planner.start()
        period = self.config.controller.tick
        next_tick = time.monotonic()
        try:
            while True:
                with self._lock:
                    if self.ended:
                        break
                    alive = planner.is_alive() and self._planner_alive
                    verdict = self.config.watchdog.verdict(
                        self.queue, self.robot.clock.now(), alive or self.ended
                    )
                    if verdict:
                        self.end("error", verdict)
                        break
                    self.tick_starts.append(time.monotonic())
                    self.tick()
                    self._changed.notify_all()
                next_tick += period
                time.sleep(max(0.0, next_tick - time.monotonic()))
        finally:
            with self._lock:
                self.robot.send_command(STOP_COMMAND)
                self.end("error", "control loop left")  # no-op when already ended
                self._changed.notify_all()
            checks.shutdown(wait=False, cancel_futures=True)
            planner.join(timeout=1.0)
        return self.record

    def _plan(self) -> None:
        generator = self.planner.run()
        value: Any = None
        try:
            while not self.ended:
                effect = generator.send(value)
                self.queue.beat(self.robot.clock.now())
                value = self._execute(effect)
        except StopIteration as stop:
            with self._lock:
                self.end(stop.value.end_reason, stop.value.reason)
        except Exception as error:
            log.exception("the planner failed")
            with self._lock:
                self._planner_alive = False
                self.end("error", f"planner failed: {type(error).__name__}: {error}")

    def _execute(self, effect: Any) -> Any:
        with self._lock:
            if self.apply_simple(effect):
                return None
            if isinstance(effect, Look):
                self.record.frames += 1
                return self.robot.observe()
        if isinstance(effect, Ask):
            return self._call(effect)
        if isinstance(effect, Arrive):
            clock = self.robot.clock
            deadline = None if effect.timeout is None else clock.now() + effect.timeout
            with self._changed:
                while not self.ended:
                    if self._interrupt:
                        return Interrupt(self._interrupt.pop(0))
                    if self.arrival_ready():
                        return Arrival(self.arrived())
                    if deadline is not None and clock.now() >= deadline:
                        return Elapsed()
                    self._changed.wait(_WAIT_S)
                    self.queue.beat(self.robot.clock.now())
            return Arrival(False)
        raise TypeError(f"unknown planner effect {effect!r}")

    def _call(self, ask: Ask) -> Any:
        clock = self.robot.clock
        with self._lock:
            self.pending_vlm += 1
        issued = clock.now()
        try:
            result = ask.call()
        finally:
            with self._lock:
                self.pending_vlm -= 1
        with self._lock:
            self.log_call(ask, issued, clock.now(), result)
        return result

    def start_check(self, ask: Ask) -> None:
        def check() -> None:
            result = self._call(ask)
            if self.planner.interrupts(ask, result):
                with self._changed:
                    self._interrupt.append(ask.tag)
                    self._changed.notify_all()

        self._checks.submit(check)


def run_threaded(
    robot: Robot, planner: Planner, grid: FloorGrid, config: RuntimeConfig | None = None
) -> EpisodeRecord:
    """Run one episode on the wall clock (see ThreadedEpisode)."""
    return ThreadedEpisode(robot, planner, grid, config).run()
