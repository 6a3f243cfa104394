"""Parameters of an episode's runtime, shared by the virtual-clock and wall-clock loops."""

from __future__ import annotations

from dataclasses import dataclass, field

from heven.agent.runtime.controller import ControllerConfig
from heven.agent.runtime.watchdog import Watchdog
from heven.core import InputError


@dataclass(frozen=True)
class RuntimeConfig:
    """step_limit: benchmark steps after which the episode ends (500). frame_interval: s
    between camera frames while moving (the detector runs on each). max_time: s of clock time
    after which an episode ends as an error (a guard, far beyond any real episode)."""

    step_limit: float = 500.0
    frame_interval: float = 0.2
    max_time: float = 1800.0
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    watchdog: Watchdog = field(default_factory=Watchdog)

    def __post_init__(self) -> None:
        if self.step_limit <= 0 or self.frame_interval <= 0 or self.max_time <= 0:
            raise InputError(f"runtime: step_limit, frame_interval, max_time must be > 0: {self}")
