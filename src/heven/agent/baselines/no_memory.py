"""The no-memory baseline: frontier-based object search with no map of the home to start from.

Faithful to frontier-based object search without prior memory (VLFM without its value map:
the nearest frontier first, no VLM scoring of frontiers). The robot knows nothing of the home
(no SST, no explored map, no object map): it builds its own occupancy map from the frames it
takes during the episode (`heven.agent.mapping.OccupancyMap`), plans on its known free floor
only, and finds the target the way HEVEN's planner does while moving (`search.Verifier`):

1. Parse the query (target category and attributes); if the VLM fails, take its last word.
2. Turn once in place (`look_headings` headings), mapping and checking every frame.
3. Pick the frontier the project's explorer would (`mapping.explore.plan_frontier`: clearance
   `planning_radius`, else `narrow_radius`; a stranded start may use the cells within
   `escape_radius` at `escape_clearance`), hand the controller the current map
   (`Remap`) and drive to the frontier's goal; every `reselect_every` s of driving the map has
   grown and the frontier is chosen again. On arrival, face the frontier and look. A goal
   reached `max_visits` times, or unreachable, is blacklisted. After an unreachable drive
   (the robot may be pressed against something its map lacks: the controller gives up after
   its re-plans) it turns round and drives a little away, as the explorer backs off.
4. Every frame taken while moving is added to the map, and its candidates of the target
   category go to the VLM `verify` (`Verifier.watch`); a positive answer interrupts the drive
   for the close-range check (`Verifier.close_check`); a confirmed target ends with STOP.
   Candidates in the still frames (start, frontier arrivals) are verified the same way.
   A candidate seen from afar may lie beyond the floor mapped so far: before its close-range
   check the robot drives towards it (to the mapped floor nearest to it, the map growing on
   the way, re-planned every `reselect_every` s) until the floor within the check's distance
   of it is mapped and reachable, or an arrival brings it no nearer.
5. With no reachable frontier left the episode ends "gave_up", the reason said; the runtime
   ends it at the step limit.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from heven.agent.mapping.explore import ExploreConfig, plan_frontier, planning_grid
from heven.agent.mapping.frontiers import Frontier
from heven.agent.mapping.occupancy import OccupancyMap
from heven.agent.runtime.commands import Face, GoTo
from heven.agent.runtime.controller import approach_region
from heven.agent.runtime.effects import (
    Arrive,
    Ask,
    Effect,
    Elapsed,
    Interrupt,
    Look,
    Mark,
    PlanResult,
    Remap,
    Send,
)
from heven.agent.search.config import SearchConfig
from heven.agent.search.planner import Decision
from heven.agent.search.sightings import Sighting
from heven.agent.search.verify import Verifier, target_category, xy_text
from heven.core import VLM, Clock, InputError, Observation, Pose2D
from heven.core.grid import FloorGrid

log = logging.getLogger(__name__)

#: m: the back-off drives to within this distance of its point (a GoTo's radius and tolerance).
_BACKOFF_REACH = 0.05


@dataclass(frozen=True)
class NoMemoryConfig:
    """explore: the explorer's map, frontier and planning settings (the same as memory
    construction uses: occupancy map, frontier selection, `planning_radius`, escape,
    `max_visits`). reselect_every: s of driving between re-selections of the frontier (the
    explorer's 40 ticks at 20 Hz). look_headings: headings of the turn in place at the start
    (a full circle). goal_radius: m, how near a frontier's goal the robot drives. backoff: m
    behind the robot, the point it drives towards after an unreachable drive (it arrives within
    the controller's two-cell approach slack of it: 0.1-0.3 m back)."""

    explore: ExploreConfig = field(default_factory=ExploreConfig)
    reselect_every: float = 2.0
    look_headings: int = 4
    goal_radius: float = 0.15
    backoff: float = 0.3

    def __post_init__(self) -> None:
        if (
            self.reselect_every <= 0
            or self.look_headings < 0
            or min(self.goal_radius, self.backoff) <= 0
        ):
            raise InputError(
                f"no-memory: reselect_every, goal_radius, backoff > 0, look_headings >= 0: {self}"
            )


class NoMemoryPlanner:
    """Implements `heven.agent.runtime.Planner` for one query, with no memory (module
    docstring). Run it with `grid` (the robot's own cell, before any frame) as the runtime's
    first floor grid. `map`: the occupancy map built during the episode."""

    def __init__(
        self,
        vlm: VLM,
        query: str,
        pose: Callable[[], Pose2D],
        clock: Clock,
        search: SearchConfig | None = None,
        config: NoMemoryConfig | None = None,
    ) -> None:
        self.vlm, self.query, self.pose, self.clock = vlm, query, pose, clock
        self.search = search or SearchConfig()
        self.config = config or NoMemoryConfig()
        self.category: str | None = None
        self.decisions: list[Decision] = []
        self.verifier = Verifier(vlm, query, pose, self.search, self._note)
        self.map = OccupancyMap(self.config.explore.occupancy)
        self.blacklist: list[np.ndarray] = []
        self._visits: list[np.ndarray] = []
        resolution = self.map.resolution
        self.grid = FloorGrid(np.ones((1, 1), bool), pose().xy - resolution / 2, resolution)

    # ------------------------------------------------------------------ the course of action

    def run(self) -> Generator[Effect, Any, PlanResult]:
        parsed = yield Ask(lambda: self.vlm.parse_query(self.query), "parse_query")
        category, kind, text = target_category(parsed, self.query)
        self._note(kind, text)
        self.category = self.verifier.category = category
        yield Mark("searching")
        if (yield from self._look_around()):
            return self._stop()
        goal: np.ndarray | None = None
        frontiers = 0
        while True:
            planned = self._plan()
            if planned is None:
                break
            frontier, grid = planned
            if goal is None or not np.allclose(goal, frontier.goal):
                frontiers += 1
                self._note(
                    "go",
                    f"frontier {frontiers}: goal {xy_text(frontier.goal)}, "
                    f"{frontier.distance:.1f} m away, {frontier.gain:.1f} m² unknown near it",
                )
            goal = frontier.goal
            yield Remap(grid)
            yield Send(GoTo(frontier.goal, self.config.goal_radius, "frontier"))
            outcome = yield Arrive(self.config.reselect_every)
            if isinstance(outcome, Elapsed):
                continue
            if isinstance(outcome, Interrupt):
                if (yield from self._check(outcome.tag)):
                    return self._stop()
                goal = None
                continue
            goal = None
            if not outcome.reached:
                self._note("go", f"frontier goal {xy_text(frontier.goal)} unreachable: banned")
                self._ban(frontier.goal)
                if (yield from self._back_off()):
                    return self._stop()
                continue
            self._record_visit(frontier.goal)
            if (yield from self._face(frontier.centroid)):
                return self._stop()
        seen = np.count_nonzero(self.map.free) if self._mapped else 0
        area = float(seen) * self.map.resolution**2
        reason = (
            f"no reachable frontier left: {area:.0f} m² of floor seen, "
            f"{frontiers} frontier goals taken, no {self.category} confirmed"
        )
        self._note("give_up", reason)
        return PlanResult("gave_up", reason)

    def _stop(self) -> PlanResult:
        return PlanResult("stop", f"{self.category} confirmed at close range")

    # ------------------------------------------------------------------ looking

    def _look_around(self) -> Generator[Effect, Any, bool]:
        """Turn a full circle in place (frames on the way are mapped and checked), then look;
        True when the target was confirmed."""
        count = self.config.look_headings
        for index in range(1, count + 1):
            pose = self.pose()
            angle = pose.yaw + 2.0 * math.pi * index / count
            ahead = pose.xy + np.array([math.cos(angle), math.sin(angle)])
            yield Send(Face(ahead, "look around"))
            found = yield from self._wait()
            if found:
                return True
        return (yield from self._look())

    def _face(self, point: np.ndarray) -> Generator[Effect, Any, bool]:
        """Face a point, then look; True when the target was confirmed."""
        yield Send(Face(np.asarray(point, dtype=float), "frontier"))
        if (yield from self._wait()):
            return True
        return (yield from self._look())

    def _back_off(self) -> Generator[Effect, Any, bool]:
        """Turn round and drive towards the point `backoff` m behind; True when a candidate
        seen meanwhile was confirmed."""
        pose = self.pose()
        heading = np.array([math.cos(pose.yaw), math.sin(pose.yaw)])
        away = pose.xy - self.config.backoff * heading
        yield Send(Face(away, "back off"))
        if (yield from self._wait()):
            return True
        yield Send(GoTo(away, _BACKOFF_REACH, "back off", _BACKOFF_REACH))
        return (yield from self._wait())

    def _wait(self) -> Generator[Effect, Any, bool]:
        """Wait for the controller; a candidate confirmed on the way is checked at close
        range (True when confirmed)."""
        outcome = yield Arrive()
        if isinstance(outcome, Interrupt):
            return (yield from self._check(outcome.tag))
        return False

    def _look(self) -> Generator[Effect, Any, bool]:
        """A still frame: mapped, and each candidate not checked yet verified; a plausible
        one is checked at close range. True when the target was confirmed."""
        observation = yield Look()
        self._integrate(observation)
        verifier = self.verifier
        for sighting in verifier.unchecked(observation):
            answer = yield verifier.ask(sighting)
            plausible = verifier.positive(answer, self.search.confirm_confidence)
            if plausible and (yield from self._check(sighting)):
                return True
        return False

    def _check(self, sighting: Sighting) -> Generator[Effect, Any, bool]:
        """A plausible candidate: approach it on the map so far, then check it at close
        range (`Verifier.close_check`); True when confirmed."""
        verifier = self.verifier
        self._note("sighting", f"{sighting.label} at {xy_text(sighting.xy)} plausible")
        yield Mark("verifying")
        yield from self._approach(sighting)
        found = yield from verifier.close_check(sighting, "sighting")
        yield Mark("searching")
        return found

    def _approach(self, sighting: Sighting) -> Generator[Effect, Any, None]:
        """Drive towards a candidate until the floor within the close check's distance of it
        is mapped and reachable, or an arrival brings the mapped floor no nearer to it."""
        look = max(self.search.stop_radius, self.verifier.view_distance(sighting.z, 0.0))
        nearest = math.inf
        while True:
            grid = self.planning_grid()
            yield Remap(grid)
            here = self.pose().xy
            if not grid.free.any() or approach_region(grid, sighting.xy, look, here).any():
                return
            point, gap = _nearest_reachable(grid, here, sighting.xy)
            yield Send(GoTo(point, self.config.goal_radius, "candidate"))
            outcome = yield Arrive(self.config.reselect_every)
            if isinstance(outcome, Elapsed | Interrupt):
                continue
            if not outcome.reached or gap >= nearest - grid.resolution:
                self._note(
                    "go",
                    f"the mapped floor comes no nearer than {gap:.1f} m to {xy_text(sighting.xy)}",
                )
                return
            nearest = gap

    # ------------------------------------------------------------------ on-the-move checks

    def watch(self, observation: Observation) -> Sequence[Ask]:
        self._integrate(observation)
        return self.verifier.watch(observation)

    def interrupts(self, ask: Ask, answer: Any) -> bool:
        return self.verifier.interrupts(ask, answer)

    # ------------------------------------------------------------------ the map and frontiers

    def _integrate(self, observation: Observation) -> None:
        self.map.integrate(observation)
        self.verifier.see(observation)

    @property
    def _mapped(self) -> bool:
        return self.map.floor_seen is not None

    def planning_grid(self) -> FloorGrid:
        """The explorer's planning grid on the map, from where the robot is."""
        return planning_grid(self.map, self.pose().xy, self.config.explore)

    def _plan(self) -> tuple[Frontier, FloorGrid] | None:
        """The frontier to drive to and the grid to drive on, or None (none reachable)."""
        if not self._mapped:
            return None
        return plan_frontier(self.map, self.pose().xy, self.blacklist, self.config.explore)

    def _record_visit(self, goal: np.ndarray) -> None:
        """An arrival at a goal; banned once `max_visits` arrivals lie near it."""
        self._visits.append(np.asarray(goal, dtype=float))
        radius = self.config.explore.frontiers.blacklist_radius
        if sum(np.linalg.norm(p - goal) <= radius for p in self._visits) >= (
            self.config.explore.max_visits
        ):
            self._ban(goal)

    def _ban(self, goal: np.ndarray) -> None:
        self.blacklist.append(np.asarray(goal, dtype=float))

    def _note(self, kind: str, text: str) -> None:
        self.decisions.append(Decision(self.clock.now(), kind, text))
        log.debug("%s: %s", kind, text)


def _nearest_reachable(
    grid: FloorGrid, start: np.ndarray, xy: np.ndarray
) -> tuple[np.ndarray, float]:
    """The free cell connected to `start` (2,) nearest to the point `xy` (2,): its centre
    (2,) and its distance (m) to the point."""
    labels = grid.components()
    row, col = grid.to_cell(grid.nearest_free(start))
    cells = np.argwhere(labels == labels[row, col])
    centres = grid.to_world(cells)
    distances = np.linalg.norm(centres - xy, axis=1)
    best = int(np.argmin(distances))
    return centres[best], float(distances[best])
