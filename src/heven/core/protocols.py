"""The interfaces that the simulation and a real robot both implement."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from heven.core.geometry import Pose2D
from heven.core.observation import Detection, Frame, MotionResult, Observation, VelocityCommand


@runtime_checkable
class Clock(Protocol):
    """A source of time in seconds: the wall clock on a robot, a virtual clock in simulation."""

    def now(self) -> float: ...


@runtime_checkable
class Detector(Protocol):
    """An open-vocabulary detector: masks, labels and scores for one frame."""

    def detect(self, frame: Frame) -> list[Detection]: ...


@runtime_checkable
class Robot(Protocol):
    """A mobile base with an RGB-D camera (LeRobot-style: connect, observe, act, disconnect).

    `send_command` applies a velocity for one control tick; on a simulated robot that tick
    also advances the robot's virtual clock.
    """

    @property
    def pose(self) -> Pose2D: ...

    @property
    def clock(self) -> Clock: ...

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def observe(self) -> Observation: ...

    def send_command(self, command: VelocityCommand) -> MotionResult: ...
