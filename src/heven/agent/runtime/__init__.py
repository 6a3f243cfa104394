"""The asynchronous runtime (paper Sec. 3.4): a deliberative planner and a reactive controller
joined by a thread-safe command queue, on the virtual clock (`run_virtual`, simulation,
deterministic) or on the wall clock (`run_threaded`, a robot), with a watchdog."""

from heven.agent.runtime.commands import CommandQueue, Face, GoTo, Halt
from heven.agent.runtime.config import RuntimeConfig
from heven.agent.runtime.controller import ControllerConfig, ControlStatus, ReactiveController
from heven.agent.runtime.effects import (
    Arrival,
    Arrive,
    Ask,
    Elapsed,
    Interrupt,
    Look,
    Mark,
    Planner,
    PlanResult,
    Remap,
    Send,
)
from heven.agent.runtime.record import EpisodeRecord, VLMCall
from heven.agent.runtime.threaded import ThreadedEpisode, run_threaded
from heven.agent.runtime.virtual import VirtualEpisode, run_virtual
from heven.agent.runtime.watchdog import Watchdog

__all__ = [
    "Arrival",
    "Arrive",
    "Ask",
    "CommandQueue",
    "ControlStatus",
    "ControllerConfig",
    "Elapsed",
    "EpisodeRecord",
    "Face",
    "GoTo",
    "Halt",
    "Interrupt",
    "Look",
    "Mark",
    "PlanResult",
    "Planner",
    "ReactiveController",
    "Remap",
    "RuntimeConfig",
    "Send",
    "ThreadedEpisode",
    "VLMCall",
    "VirtualEpisode",
    "Watchdog",
    "run_threaded",
    "run_virtual",
]
