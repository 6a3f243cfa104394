"""What the virtual-clock and the wall-clock loops share: one tick of the controller, the
time split, the VLM call log, the camera schedule and the end of an episode."""

from __future__ import annotations

import logging
from typing import Any

from heven.agent.runtime.commands import CommandQueue, Face, GoTo, Halt
from heven.agent.runtime.config import RuntimeConfig
from heven.agent.runtime.controller import ControlStatus, ReactiveController
from heven.agent.runtime.effects import Ask, Mark, Planner, Remap, Send
from heven.agent.runtime.record import EpisodeRecord, VLMCall
from heven.core import Robot, motion_steps
from heven.core.grid import FloorGrid
from heven.core.observation import STOP_COMMAND

log = logging.getLogger(__name__)


class EpisodeBase:
    """One episode of `planner` driving `robot` on the agent's floor `grid`."""

    def __init__(
        self, robot: Robot, planner: Planner, grid: FloorGrid, config: RuntimeConfig | None = None
    ) -> None:
        self.config = config or RuntimeConfig()
        self.robot, self.planner = robot, planner
        self.queue = CommandQueue()
        self.controller = ReactiveController(grid, self.queue, self.config.controller)
        self.record = EpisodeRecord()
        self.phase = "searching"
        self.pending_vlm = 0
        self.ended = False
        self._sent_since_tick = False
        self._next_frame = 0.0
        pose = robot.pose
        self.record.trajectory.append((robot.clock.now(), pose.x, pose.y, pose.yaw))

    # ------------------------------------------------------------------ planner effects

    def apply_simple(self, effect: Any) -> bool:
        """Carry out a Send, a Mark or a Remap; False for any other effect."""
        if isinstance(effect, Send):
            self.queue.put(effect.command, self.robot.clock.now())
            self._sent_since_tick = isinstance(effect.command, GoTo | Face)
            if isinstance(effect.command, Halt):
                self._sent_since_tick = False
            return True
        if isinstance(effect, Mark):
            self.phase = effect.phase
            return True
        if isinstance(effect, Remap):
            self.controller.set_grid(effect.grid)
            return True
        return False

    def arrival_ready(self) -> bool:
        """Whether the controller has finished the command last sent (taken it, then done)."""
        return not self._sent_since_tick and self.controller.done

    def arrived(self) -> bool:
        return self.controller.status is ControlStatus.ARRIVED

    def log_call(self, ask: Ask, issued: float, answered: float, result: Any) -> None:
        usage = result.usage
        self.record.calls.append(
            VLMCall(
                ask.kind,
                issued,
                answered,
                usage.input_tokens,
                usage.output_tokens,
                getattr(result, "error", None),
            )
        )

    # ------------------------------------------------------------------ control

    def tick(self) -> None:
        """One control tick: command, motion, time split, trajectory, step limit, camera."""
        robot, cfg = self.robot, self.config
        command = self.controller.tick(robot.pose)
        self._sent_since_tick = False
        result = robot.send_command(command)
        self.controller.report(result)
        moving = command != STOP_COMMAND
        if self.phase == "verifying":
            phase = "verifying"
        elif moving:
            phase = "moving"
        elif self.pending_vlm:
            phase = "waiting_vlm"
        else:
            phase = "idle"
        rec = self.record
        rec.times[phase] += cfg.controller.tick
        rec.ticks += 1
        rec.steps += motion_steps(result.distance, result.rotation)
        rec.trajectory.append((result.time, result.pose.x, result.pose.y, result.pose.yaw))
        rec.replans = self.controller.plans
        if rec.steps >= cfg.step_limit:
            self.end("step_limit", f"{cfg.step_limit:.0f} steps used")
        elif result.time - rec.trajectory[0][0] > cfg.max_time:
            self.end("error", f"no end after {cfg.max_time:.0f} s")
        elif moving and result.time >= self._next_frame:
            self._next_frame = result.time + cfg.frame_interval
            self.on_frame()

    def on_frame(self) -> None:
        """Take a frame while moving and start the planner's checks of it."""
        observation = self.robot.observe()
        self.record.frames += 1
        for ask in self.planner.watch(observation):
            self.start_check(ask)

    def start_check(self, ask: Ask) -> None:  # pragma: no cover - each loop implements it
        raise NotImplementedError

    def end(self, end_reason: str, reason: str) -> None:
        if self.ended:
            return
        self.ended = True
        self.record.end_reason, self.record.reason = end_reason, reason
        self.queue.put(Halt(reason), self.robot.clock.now())
        log.info("episode ended: %s (%s)", end_reason, reason)
