"""The reactive controller: path following with collision avoidance on the agent's own map.

At every tick (>= 20 Hz) it takes the newest command from the `CommandQueue`:

- `GoTo`: plan a shortest path on the agent's floor grid into the free cells within the
  target's radius (widened to the nearest free floor when the point itself lies inside
  furniture; arrival is within that radius plus the GoTo's tolerance, by default the
  follower's `goal_tolerance`), follow it
  with the `PathFollower`; a new target re-plans on the fly, without stopping first;
- `Face`: turn in place towards a point;
- `Halt`: stand still.

When a motion is blocked, the cells just ahead of the robot are marked as obstacles on a copy
of the map, the robot reverses for `backoff_ticks` ticks (as the explorer does; less if the
reverse is blocked too: it may be wedged against furniture its map lacks) and the path is
re-planned from where it then stands; after `max_replans` re-plans for one target, or when no
path exists, the target is UNREACHABLE.

`set_grid` replaces the map (a planner that maps as it goes): the marked obstacles are carried
over by position and a drive under way is re-planned on the new map at the next tick.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from heven.agent.runtime.commands import CommandQueue, Face, GoTo, Halt
from heven.agent.runtime.follower import FollowerConfig, FollowStatus, PathFollower
from heven.core import InputError, MotionResult, Pose2D, VelocityCommand, wrap_angle
from heven.core.grid import FloorGrid
from heven.core.observation import STOP_COMMAND

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ControllerConfig:
    """rate: Hz, control ticks per second. max_replans: re-plans after blocked motions per
    target. obstacle_radius: m, disc marked as obstacle `obstacle_ahead` m ahead of the robot's
    centre after a blocked motion. backoff_ticks, backoff_speed (m/s): the reverse after a
    blocked motion. face_tolerance: rad, heading error at which a Face is done.
    """

    rate: float = 20.0
    max_replans: int = 20
    obstacle_radius: float = 0.25
    obstacle_ahead: float = 0.2
    backoff_ticks: int = 8
    backoff_speed: float = 0.2
    face_tolerance: float = math.radians(8.0)
    follower: FollowerConfig = field(default_factory=FollowerConfig)

    def __post_init__(self) -> None:
        if self.rate < 20.0:
            raise InputError(f"the controller must run at >= 20 Hz (got {self.rate})")
        if self.max_replans < 0 or self.obstacle_radius <= 0 or self.face_tolerance <= 0:
            raise InputError(f"controller: bad replan or obstacle settings: {self}")
        if self.backoff_ticks < 0 or self.backoff_speed <= 0:
            raise InputError(f"controller: backoff_ticks >= 0 and backoff_speed > 0: {self}")

    @property
    def tick(self) -> float:
        return 1.0 / self.rate


#: m: when the floor nearest to a GoTo's point is cut off from the robot (a pocket behind the
#: furniture), reachable floor at most this much farther from the point stands in for it.
APPROACH_SLACK = 0.5


def approach_region(
    grid: FloorGrid, xy: np.ndarray, radius: float, start: np.ndarray | None = None
) -> np.ndarray:
    """(H, W) bool: the free cells within `radius` m of the point `xy` (2,), or, when no free
    cell is that close (a point inside furniture), within the nearest free cell's distance plus
    two cells. With `start` (2,), the cells connected to it: where none lies within that
    reach, those within APPROACH_SLACK m beyond it (else none: the point is unreachable)."""
    distance = np.where(grid.free, grid.distances_to(xy), np.inf)
    reach = max(radius, float(distance.min()) + 2 * grid.resolution)
    if start is None:
        return distance <= reach
    labels = grid.components()
    row, col = grid.to_cell(grid.nearest_free(start))
    connected = np.where(labels == labels[row, col], distance, np.inf)
    if float(connected.min()) > reach:
        reach = min(float(connected.min()) + 2 * grid.resolution, reach + APPROACH_SLACK)
    return connected <= reach


class ControlStatus(enum.Enum):
    IDLE = "idle"  # no command yet, or halted
    MOVING = "moving"  # following a path to a GoTo
    FACING = "facing"  # turning towards a Face point
    ARRIVED = "arrived"  # at the GoTo's goal, or facing the Face point
    UNREACHABLE = "unreachable"  # no path, or blocked too often


class ReactiveController:
    """One instance per episode. `tick(pose)` returns the command to send; `report(result)`
    takes the robot's answer."""

    def __init__(
        self, grid: FloorGrid, queue: CommandQueue, config: ControllerConfig | None = None
    ) -> None:
        self.config = config or ControllerConfig()
        self.queue = queue
        self._base = grid
        self.grid = grid
        self._marked = np.zeros(grid.shape, dtype=bool)
        self.follower = PathFollower(self.config.follower)
        self.status = ControlStatus.IDLE
        self.current: GoTo | Face | Halt | None = None
        self.replans = 0  # for the current GoTo
        self.plans = 0  # over the episode
        self.blocked_ticks = 0
        self._regrid = False  # a new map since the last plan
        self._backing = 0  # ticks of reverse left after a blocked motion

    @property
    def done(self) -> bool:
        """Whether the current command has finished (arrived, faced, or unreachable)."""
        return self.status in (ControlStatus.ARRIVED, ControlStatus.UNREACHABLE)

    def tick(self, pose: Pose2D) -> VelocityCommand:
        """The command for this tick at `pose`, after taking any new command from the queue."""
        command = self.queue.take()
        plans = self.plans
        if command is not None:
            self._accept(command, pose)
        if self._regrid:
            self._regrid = False
            if self.status is ControlStatus.MOVING and self.plans == plans:
                self._plan(pose)
        if self.status is ControlStatus.FACING:
            return self._face(pose)
        if self.status is not ControlStatus.MOVING:
            self._backing = 0
            return STOP_COMMAND
        if self._backing:
            return self._back_off(pose)
        if self.follower.status is FollowStatus.BLOCKED:
            self._avoid(pose)
            if self.status is not ControlStatus.MOVING:
                return STOP_COMMAND
            if self.config.backoff_ticks:
                self._backing = self.config.backoff_ticks
                return self._back_off(pose)
        velocity = self.follower.command(pose)
        if self.follower.arrived:
            self.status = ControlStatus.ARRIVED
        return velocity

    def set_grid(self, grid: FloorGrid) -> None:
        """Plan on `grid` from now on (same resolution), keeping the obstacles marked after
        blocked motions where they lie; a drive under way is re-planned at the next tick."""
        if grid.resolution != self._base.resolution:
            raise InputError(
                f"a new map must keep the resolution {self._base.resolution} m "
                f"(got {grid.resolution} m)"
            )
        marked = np.zeros(grid.shape, dtype=bool)
        if self._marked.any():
            cells = grid.to_cell(self._base.to_world(np.argwhere(self._marked)))
            h, w = grid.shape
            inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
            marked[cells[inside, 0], cells[inside, 1]] = True
        self._base, self._marked = grid, marked
        self._apply_marks()
        self._regrid = True

    def report(self, result: MotionResult) -> None:
        if result.blocked:
            self.blocked_ticks += 1
        if self._backing:
            if result.blocked:  # wedged: reverse no more
                self._backing = 1
            return
        if self.status is ControlStatus.MOVING:
            self.follower.report(result)

    def _back_off(self, pose: Pose2D) -> VelocityCommand:
        """One tick of the reverse after a blocked motion; at its end, re-plan from here."""
        self._backing -= 1
        if not self._backing:
            self._plan(pose)
            return STOP_COMMAND
        return VelocityCommand(-self.config.backoff_speed, 0.0)

    def _accept(self, command: GoTo | Face | Halt, pose: Pose2D) -> None:
        if isinstance(command, GoTo):
            if (
                command.same_goal(self.current)
                and self.status is not ControlStatus.UNREACHABLE
                and self.status is not ControlStatus.IDLE
            ):
                return
            self.current, self.replans = command, 0
            self._plan(pose)
        elif isinstance(command, Face):
            self.current, self.status, self._backing = command, ControlStatus.FACING, 0
        else:
            self.current, self.status, self._backing = command, ControlStatus.IDLE, 0

    def _plan(self, pose: Pose2D) -> None:
        """Plan to the current GoTo; when the obstacles marked after blocked motions cut the
        robot off from it, forget them and plan on the map once more."""
        assert isinstance(self.current, GoTo)
        try:
            path = self._path_from(pose.xy, self.current)
        except InputError as error:
            if not self._marked.any():
                log.info("no path to %s: %s", self.current.label or self.current.xy, error)
                self.status = ControlStatus.UNREACHABLE
                return
            log.info("no path to %s past the marked obstacles: forgetting them", self.current)
            self._marked[:] = False
            self._apply_marks()
            self._plan(pose)
            return
        self.plans += 1
        self.follower.set_path(path, self.current.tolerance)
        self.status = ControlStatus.MOVING

    def _path_from(self, xy: np.ndarray, target: GoTo) -> np.ndarray:
        """A shortest path (N, 2) from `xy` into the target's approach region; from a point off
        the free space (the robot pressed against furniture, beyond the grid's snap distance)
        it leads first to the nearest free cell. InputError if there is none."""
        goal = approach_region(self.grid, target.xy, target.radius, xy)
        try:
            return self.grid.shortest_path(xy, goal)
        except InputError:
            nearest = self.grid.nearest_free(xy)
            return np.vstack([xy, self.grid.shortest_path(nearest, goal)])

    def _avoid(self, pose: Pose2D) -> None:
        """Mark the obstacle that blocked the robot and re-plan, or give up."""
        if self.replans >= self.config.max_replans:
            log.info("target %s unreachable after %d re-plans", self.current, self.replans)
            self.status = ControlStatus.UNREACHABLE
            return
        self.replans += 1
        cfg = self.config
        ahead = pose.xy + cfg.obstacle_ahead * np.array([math.cos(pose.yaw), math.sin(pose.yaw)])
        self._marked |= self._base.distances_to(ahead) <= cfg.obstacle_radius
        self._apply_marks()
        self._plan(pose)

    def _apply_marks(self) -> None:
        """Plan on the map less the cells marked after blocked motions."""
        base = self._base
        self.grid = base
        if self._marked.any():
            self.grid = FloorGrid(
                base.free & ~self._marked, base.origin, base.resolution, base.snap_distance
            )

    def _face(self, pose: Pose2D) -> VelocityCommand:
        assert isinstance(self.current, Face)
        offset = self.current.xy - pose.xy
        error = wrap_angle(math.atan2(offset[1], offset[0]) - pose.yaw)
        if abs(error) <= self.config.face_tolerance or float(np.linalg.norm(offset)) < 1e-6:
            self.status = ControlStatus.ARRIVED
            return STOP_COMMAND
        cfg = self.config.follower
        return VelocityCommand(
            0.0, float(np.clip(cfg.turn_gain * error, -cfg.max_angular, cfg.max_angular))
        )
