"""The planner's requests to the runtime, and what the runtime answers.

A planner is a generator: it yields an effect and is resumed with its outcome. The same
planner runs on the wall clock (a thread executes each effect, blocking) and on the virtual
clock (an event loop executes it, holding a VLM answer back for its modelled latency).

- `Ask(call)`: run a VLM call; resumed with its result (which has a `usage`).
- `Send(command)`: put a command in the controller's queue; resumed at once with None.
- `Arrive(timeout)`: wait for the controller to finish the current GoTo or Face; resumed with
  an `Arrival`, or with an `Interrupt` when on-the-move verification confirms a candidate, or
  (with a timeout, s of clock time) with `Elapsed` when the command still runs by then.
- `Look()`: take one observation (the robot standing still); resumed with it.
- `Mark(phase)`: what the robot is doing from now on ("searching" or "verifying"), for the
  episode's time split.
- `Remap(grid)`: the controller plans on this floor grid from now on (a planner that maps
  as it goes: the no-memory baseline); resumed at once with None.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from heven.agent.runtime.commands import Command
from heven.core import Observation
from heven.core.grid import FloorGrid


@dataclass(frozen=True)
class Ask:
    """A VLM call to run. kind: "parse_query", "score", "verify", ...; tag: the caller's."""

    call: Callable[[], Any]
    kind: str
    tag: Any = None


@dataclass(frozen=True)
class Send:
    command: Command


@dataclass(frozen=True)
class Arrive:
    """timeout: s of clock time after which the planner is resumed with `Elapsed` if the
    controller is still busy (None: wait for the arrival)."""

    timeout: float | None = None


@dataclass(frozen=True)
class Look:
    pass


@dataclass(frozen=True)
class Mark:
    phase: str


@dataclass(frozen=True)
class Remap:
    grid: FloorGrid


@dataclass(frozen=True)
class Arrival:
    """The controller finished the current command: reached it, or found it unreachable."""

    reached: bool


@dataclass(frozen=True)
class Interrupt:
    """On-the-move verification confirmed a candidate: `tag` is the confirming Ask's tag."""

    tag: Any


@dataclass(frozen=True)
class Elapsed:
    """An `Arrive`'s timeout passed with the command still running (it goes on)."""


Effect = Ask | Send | Arrive | Look | Mark | Remap


@dataclass(frozen=True)
class PlanResult:
    """How the planner ended: "stop" (it called STOP) or "gave_up" (nothing left to search),
    with a one-line reason."""

    end_reason: str
    reason: str = ""


class Planner(Protocol):
    """The deliberative side of an episode."""

    def run(self) -> Generator[Effect, Any, PlanResult]:
        """The planner's course of action (see the module docstring)."""
        ...

    def watch(self, observation: Observation) -> Sequence[Ask]:
        """VLM checks to start for an observation taken while moving (may be empty)."""
        ...

    def interrupts(self, ask: Ask, answer: Any) -> bool:
        """Whether the answer to a `watch` check should interrupt the current drive."""
        ...
