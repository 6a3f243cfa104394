"""Frontier exploration of an unknown home: observe, map, go to the nearest frontier, repeat.

`explore(robot, config, observers)` runs the loop on any `core.Robot` (connected by the caller):

1. observe and integrate the depth into an `OccupancyMap`; hand every observation to each
   observer (an object with `integrate(observation)`, e.g. the object map);
2. look around once (a full turn in place) at the start;
3. plan on the map's `FloorGrid`: pick the cheapest frontier that is not blacklisted (planned at
   `planning_radius`, else at `narrow_radius`: `plan_frontier`), follow the shortest path to
   its goal with the `PathFollower`, observing every `observe_every` ticks and re-selecting
   the frontier every `replan_every` ticks (the map has changed);
4. on arrival, turn to face the frontier's centroid, and look around if enough unknown area
   lies within sensor range; a goal reached `max_visits` times is blacklisted. When blocked,
   back off (`backoff_ticks` ticks in reverse at `backoff_speed`, until that is blocked too),
   observe and replan, blacklisting the goal after `max_blocked` collisions on the way to it;
   a goal that no path leads to is blacklisted at once;
5. stop when no reachable frontier is left ("explored") or the step budget is spent
   ("budget"). Steps are `core.motion_steps` of every tick's motion.

The result holds the map, its rooms (segmented on the map's floor plan, so that furniture does
not split a room), the trajectory and the cost in steps and seconds.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from heven.agent.mapping.frontiers import Frontier, FrontierConfig, find_frontiers, select_frontier
from heven.agent.mapping.occupancy import OccupancyConfig, OccupancyMap
from heven.agent.mapping.rooms import RoomConfig, RoomMap, segment_rooms
from heven.agent.runtime.follower import (
    CLOSE_QUARTERS,
    FollowerConfig,
    FollowStatus,
    PathFollower,
)
from heven.core import (
    InputError,
    MotionResult,
    Observation,
    Robot,
    VelocityCommand,
    motion_steps,
    wrap_angle,
)
from heven.core.grid import FloorGrid

log = logging.getLogger(__name__)


class Observer(Protocol):
    """Anything that wants every observation made during exploration."""

    def integrate(self, observation: Observation) -> object: ...


@dataclass(frozen=True)
class ExploreConfig:
    """Exploration parameters.

    planning_radius: m, clearance kept from occupied cells when planning (the body's 0.25 m
        plus a margin for path-following error). narrow_radius: m, the clearance planned with
        when no frontier is reachable at planning_radius (a doorway narrower than twice
        planning_radius still leads on; the body's radius plus 2 cm). escape_radius,
        escape_clearance: m, where and how close to obstacles a stranded robot may plan (see
        `planning_grid`).
    step_budget: benchmark steps.
    observe_every: ticks between observations while moving (1: every tick).
    replan_every: ticks between re-selections of the frontier while following a path.
    look_around: turn a full circle at the start, and on arrival at a frontier goal when at
        least `look_around_gain` m² of unknown area lies within the frontier's sensor range.
        The default gain (inf) never turns on arrival: unknown area includes the never-seen
        outside of the home, and on generated homes these turns tripled the steps (measured
        with benchmarks/explore_coverage.py) while facing the frontier covered as much.
    turn_rate: rad/s of the look-around turn. max_blocked: collisions on the way to one goal
        before it is blacklisted; max_visits: arrivals at one goal before it is blacklisted.
        facing_tolerance: rad, heading error at which turning to face a frontier stops.
        backoff_ticks, backoff_speed (m/s): the reverse after a
        collision.
    """

    occupancy: OccupancyConfig = field(default_factory=OccupancyConfig)
    frontiers: FrontierConfig = field(default_factory=FrontierConfig)
    follower: FollowerConfig = field(default_factory=lambda: CLOSE_QUARTERS)
    rooms: RoomConfig = field(default_factory=RoomConfig)
    planning_radius: float = 0.32
    narrow_radius: float = 0.27
    escape_radius: float = 0.6
    escape_clearance: float = 0.26
    step_budget: float = 2000.0
    observe_every: int = 10
    replan_every: int = 40
    look_around: bool = True
    look_around_gain: float = math.inf
    turn_rate: float = 1.0
    max_blocked: int = 3
    max_visits: int = 2
    facing_tolerance: float = 0.3
    backoff_ticks: int = 8
    backoff_speed: float = 0.2

    def __post_init__(self) -> None:
        if self.observe_every < 1 or self.replan_every < 1 or self.max_blocked < 1:
            raise InputError("explore config: observe_every, replan_every, max_blocked >= 1")
        if self.step_budget <= 0 or self.turn_rate <= 0 or self.planning_radius < 0:
            raise InputError("explore config: step_budget, turn_rate > 0, planning_radius >= 0")
        if not 0 <= self.narrow_radius <= self.planning_radius:
            raise InputError("explore config: 0 <= narrow_radius <= planning_radius")


@dataclass
class ExplorationResult:
    """What exploration produced and what it cost.

    trajectory: (T, 4) rows (time s, x m, y m, yaw rad), one per tick, starting at the start.
    stop_reason: "explored" (no reachable frontier left) or "budget".
    stats: the map's bad-frame counters and the loop's own (goals reached, blacklisted,
        collisions, replans, observations).
    """

    map: OccupancyMap
    rooms: RoomMap
    trajectory: np.ndarray
    steps: float
    virtual_seconds: float
    wall_seconds: float
    stop_reason: str
    stats: dict[str, int]


def planning_grid(
    occupancy: OccupancyMap, here: np.ndarray, cfg: ExploreConfig, radius: float | None = None
) -> FloorGrid:
    """The map's cells traversable at `radius` (default `planning_radius`). A robot at `here`
    (2,) stranded off them (its nearest such cell beyond the grid's snap distance, or in a
    patch smaller than the disc of `escape_radius`: it started close to obstacles) may also
    use the cells within `escape_radius` that are traversable at `escape_clearance`, so that
    it can leave."""
    grid = occupancy.to_floor_grid(cfg.planning_radius if radius is None else radius)
    if grid.free.any():
        nearest = grid.nearest_free(here)
        row, col = grid.to_cell(nearest)
        patch = np.count_nonzero(grid.components() == grid.components()[row, col])
        close = np.linalg.norm(nearest - here) <= grid.snap_distance
        if close and patch * occupancy.resolution**2 >= math.pi * cfg.escape_radius**2:
            return grid
    near = grid.distances_to(here) <= cfg.escape_radius
    escape = near & occupancy.traversable(cfg.escape_clearance)
    return FloorGrid(grid.free | escape, occupancy.origin, occupancy.resolution)


def plan_frontier(
    occupancy: OccupancyMap, here: np.ndarray, blacklist: Sequence[np.ndarray], cfg: ExploreConfig
) -> tuple[Frontier, FloorGrid] | None:
    """The frontier to drive to from `here` and the grid to drive on: the cheapest one not
    blacklisted on the planning grid at `planning_radius`, else at `narrow_radius`; None when
    no frontier is reachable at either."""
    for radius in dict.fromkeys((cfg.planning_radius, cfg.narrow_radius)):
        grid = planning_grid(occupancy, here, cfg, radius)
        if not grid.free.any():
            continue
        frontiers = find_frontiers(occupancy.free, occupancy.known, grid, here, cfg.frontiers)
        target = select_frontier(frontiers, blacklist, cfg.frontiers)
        if target is not None:
            return target, grid
    return None


class _Explorer:
    """The state of one exploration run."""

    def __init__(self, robot: Robot, config: ExploreConfig, observers: Sequence[Observer]):
        self.robot, self.config, self.observers = robot, config, tuple(observers)
        self.map = OccupancyMap(config.occupancy)
        self.follower = PathFollower(config.follower)
        self.steps = 0.0
        pose, now = robot.pose, robot.clock.now()
        self.trajectory = [(now, pose.x, pose.y, pose.yaw)]
        self.blacklist: list[np.ndarray] = []
        self.blocked_at: list[np.ndarray] = []  # goals of collisions since the last arrival
        self.visits: list[np.ndarray] = []  # goals arrived at
        self.counts = dict.fromkeys(
            ("observations", "goals_reached", "blacklisted", "collisions", "replans"), 0
        )

    @property
    def out_of_steps(self) -> bool:
        return self.steps >= self.config.step_budget

    def observe(self) -> None:
        observation = self.robot.observe()
        self.counts["observations"] += 1
        self.map.integrate(observation)
        for observer in self.observers:
            observer.integrate(observation)

    def act(self, command: VelocityCommand) -> FollowStatus:
        result = self.robot.send_command(command)
        self._account(result)
        return self.follower.report(result)

    def _account(self, result: MotionResult) -> None:
        self.steps += motion_steps(result.distance, result.rotation)
        pose = result.pose
        self.trajectory.append((result.time, pose.x, pose.y, pose.yaw))

    def look_around(self) -> None:
        """Turn a full circle in place, observing every `observe_every` ticks."""
        turned, ticks = 0.0, 0
        while turned < 2.0 * math.pi and not self.out_of_steps:
            yaw = self.robot.pose.yaw
            self.act(VelocityCommand(0.0, self.config.turn_rate))
            step = abs(math.remainder(self.robot.pose.yaw - yaw, 2.0 * math.pi))
            if step < 1e-6:
                break  # the robot cannot turn here
            turned, ticks = turned + step, ticks + 1
            if ticks % self.config.observe_every == 0:
                self.observe()
        self.observe()

    def back_off(self) -> None:
        """Reverse away from a collision for `backoff_ticks` ticks (or until blocked again),
        then observe."""
        for _ in range(self.config.backoff_ticks):
            if self.out_of_steps:
                break
            result = self.robot.send_command(VelocityCommand(-self.config.backoff_speed, 0.0))
            self._account(result)
            if result.blocked:
                break
        self.observe()

    def face(self, point: np.ndarray) -> None:
        """Turn in place towards the world point (2,), then observe."""
        pose = self.robot.pose
        heading = math.atan2(point[1] - pose.y, point[0] - pose.x)
        error, ticks = wrap_angle(heading - pose.yaw), 0
        while abs(error) >= self.config.facing_tolerance and not self.out_of_steps:
            self.act(VelocityCommand(0.0, math.copysign(self.config.turn_rate, error)))
            remaining = wrap_angle(heading - self.robot.pose.yaw)
            if abs(remaining) >= abs(error):
                break  # no progress: the robot cannot turn here
            error, ticks = remaining, ticks + 1
            if ticks % self.config.observe_every == 0:
                self.observe()
        self.observe()

    def plan(self) -> tuple[Frontier, FloorGrid] | None:
        return plan_frontier(self.map, self.robot.pose.xy, self.blacklist, self.config)

    def go_to(self, frontier: Frontier, grid: FloorGrid) -> str:
        """Follow the path to the frontier's goal: "arrived", "blocked", "unreachable",
        "replan" (after `replan_every` ticks) or "budget"."""
        goal = np.zeros(grid.shape, dtype=bool)
        row, col = grid.to_cell(frontier.goal)
        goal[row, col] = True
        try:
            path = grid.shortest_path(self.robot.pose.xy, goal)
        except InputError:
            return "unreachable"
        self.follower.set_path(path)
        for tick in range(1, self.config.replan_every + 1):
            command = self.follower.command(self.robot.pose)
            if self.follower.arrived:
                return "arrived"
            if self.out_of_steps:
                return "budget"
            status = self.act(command)
            if tick % self.config.observe_every == 0:
                self.observe()
            if status is FollowStatus.BLOCKED:
                self.back_off()
                return "blocked"
        return "replan"

    def run(self) -> str:
        self.observe()
        if self.config.look_around:
            self.look_around()
        while not self.out_of_steps:
            planned = self.plan()
            if planned is None:
                return "explored"
            frontier, grid = planned
            outcome = self.go_to(frontier, grid)
            self.counts["replans"] += 1
            if outcome == "arrived":
                self.counts["goals_reached"] += 1
                self._record(self.visits, frontier.goal, self.config.max_visits)
                self.blocked_at.clear()
                self.face(frontier.centroid)
                if self.config.look_around and frontier.gain >= self.config.look_around_gain:
                    self.look_around()
            elif outcome == "unreachable":
                self._ban(frontier.goal)
            elif outcome == "blocked":
                self.counts["collisions"] += 1
                self._record(self.blocked_at, frontier.goal, self.config.max_blocked)
        return "budget"

    def _record(self, events: list[np.ndarray], goal: np.ndarray, limit: int) -> None:
        """Record a visit or collision at `goal`; ban the goal once `limit` of them lie near it."""
        events.append(np.asarray(goal, dtype=float))
        radius = self.config.frontiers.blacklist_radius
        if sum(np.linalg.norm(p - goal) <= radius for p in events) >= limit:
            self._ban(goal)

    def _ban(self, goal: np.ndarray) -> None:
        self.blacklist.append(np.asarray(goal, dtype=float))
        self.counts["blacklisted"] += 1


def explore(
    robot: Robot, config: ExploreConfig | None = None, observers: Sequence[Observer] = ()
) -> ExplorationResult:
    """Explore with `robot` (already connected) until no reachable frontier is left or the
    step budget is spent; see the module docstring."""
    cfg = config or ExploreConfig()
    wall_start, virtual_start = time.perf_counter(), robot.clock.now()
    explorer = _Explorer(robot, cfg, observers)
    reason = explorer.run()
    rooms = segment_rooms(
        explorer.map.floor_plan, explorer.map.origin, explorer.map.resolution, cfg.rooms
    )
    log.info(
        "exploration %s after %.0f steps: %d rooms, stats %s",
        reason,
        explorer.steps,
        len(rooms.rooms),
        explorer.map.stats,
    )
    return ExplorationResult(
        map=explorer.map,
        rooms=rooms,
        trajectory=np.array(explorer.trajectory),
        steps=explorer.steps,
        virtual_seconds=robot.clock.now() - virtual_start,
        wall_seconds=time.perf_counter() - wall_start,
        stop_reason=reason,
        stats=explorer.map.stats | explorer.counts,
    )
