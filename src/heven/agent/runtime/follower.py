"""A path follower: pure pursuit along a polyline, turning in place when facing away from it.

Pure: it turns a pose and a path into a `VelocityCommand`, and a `MotionResult` into a status;
it never talks to a robot. Each `command(pose)`:

1. projects the robot onto the path, never moving back along it (progress only grows);
2. arrives (and stops) when the robot is within the goal tolerance (`goal_tolerance`, or the
   path's own) of the path's end and has reached its last segment;
3. picks the look-ahead point `lookahead` metres further along the path (or the end);
4. if the heading error to that point exceeds `turn_in_place`, turns on the spot at
   `turn_gain` times the error (clamped to `max_angular`);
5. else drives the pure-pursuit arc through it: curvature 2 sin(error) / distance, forward
   speed `max_linear` slowed linearly within `slowdown_distance` of the end (not below
   `min_linear`) and further where needed to keep the yaw rate within `max_angular`.

`report(result)` marks the follower BLOCKED when the robot reports a collision; the caller then
replans and gives it a new path with `set_path`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from heven.core import InputError, MotionResult, Pose2D, VelocityCommand, wrap_angle
from heven.core.observation import STOP_COMMAND


@dataclass(frozen=True)
class FollowerConfig:
    """Pure-pursuit parameters: lengths in m, speeds in m/s and rad/s, angles in rad."""

    lookahead: float = 0.4
    max_linear: float = 0.5
    min_linear: float = 0.1
    max_angular: float = 1.0
    turn_in_place: float = math.radians(45.0)
    turn_gain: float = 2.0
    goal_tolerance: float = 0.15
    slowdown_distance: float = 0.5

    def __post_init__(self) -> None:
        if not (0 < self.min_linear <= self.max_linear) or self.max_angular <= 0:
            raise InputError(
                f"follower needs 0 < min_linear <= max_linear, max_angular > 0: {self}"
            )
        if self.lookahead <= 0 or self.goal_tolerance <= 0 or self.turn_gain <= 0:
            raise InputError(
                f"follower lookahead, goal_tolerance and turn_gain must be > 0: {self}"
            )
        if not (0 < self.turn_in_place <= math.pi) or self.slowdown_distance < 0:
            raise InputError(f"follower turn_in_place must be in (0, pi]: {self}")


#: For driving close by door jambs: a shorter look-ahead and turning in place from 30 degrees
#: cut fewer corners (exploring 3 generated homes: 34 collisions with the defaults, 3 with
#: these; same coverage, no more steps).
CLOSE_QUARTERS = FollowerConfig(lookahead=0.3, turn_in_place=math.radians(30.0))


class FollowStatus(enum.Enum):
    IDLE = "idle"  # no path yet
    FOLLOWING = "following"
    ARRIVED = "arrived"
    BLOCKED = "blocked"  # the last motion collided: replan


class PathFollower:
    """Follows one path at a time; see the module docstring."""

    def __init__(self, config: FollowerConfig | None = None) -> None:
        self.config = config or FollowerConfig()
        self._path = np.empty((0, 2))
        self._progress = 0.0  # arc length along the path of the robot's projection, m
        self._tolerance = self.config.goal_tolerance
        self.status = FollowStatus.IDLE

    @property
    def path(self) -> np.ndarray:
        """The current path, (N, 2) world xy, metres."""
        return self._path

    @property
    def arrived(self) -> bool:
        return self.status is FollowStatus.ARRIVED

    def set_path(self, waypoints: np.ndarray, tolerance: float | None = None) -> None:
        """Follow a new path of (N, 2) waypoints, N >= 1 (metres), from its start; arrive
        within `tolerance` m of its end (None: the config's `goal_tolerance`)."""
        if tolerance is not None and tolerance <= 0:
            raise InputError(f"a path's goal tolerance must be > 0, got {tolerance}")
        path = np.asarray(waypoints, dtype=float)
        if path.ndim != 2 or path.shape[1] != 2 or len(path) == 0 or not np.isfinite(path).all():
            raise InputError(f"a path is (N, 2) finite waypoints with N >= 1, got {path.shape}")
        keep = np.r_[True, np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9]
        self._path = path[keep]
        lengths = np.linalg.norm(np.diff(self._path, axis=0), axis=1)
        self._cumulative = np.r_[0.0, np.cumsum(lengths)]
        self._progress = 0.0
        self._tolerance = self.config.goal_tolerance if tolerance is None else tolerance
        self.status = FollowStatus.FOLLOWING

    @property
    def remaining(self) -> float:
        """Path length left beyond the robot's projection, m."""
        return float(self._cumulative[-1] - self._progress) if len(self._path) else 0.0

    def command(self, pose: Pose2D) -> VelocityCommand:
        """The velocity to apply at `pose` (a stop unless FOLLOWING)."""
        if self.status is not FollowStatus.FOLLOWING:
            return STOP_COMMAND
        cfg = self.config
        self._progress = max(self._progress, self._project(pose.xy))
        end = self._path[-1]
        to_end = float(np.linalg.norm(end - pose.xy))
        if to_end <= self._tolerance and self.remaining <= self._tolerance:
            self.status = FollowStatus.ARRIVED
            return STOP_COMMAND
        target = self._point_at(self._progress + cfg.lookahead)
        offset = target - pose.xy
        distance = float(np.linalg.norm(offset))
        if distance < 1e-9:
            target, offset = end, end - pose.xy
            distance = max(to_end, 1e-9)
        error = wrap_angle(math.atan2(offset[1], offset[0]) - pose.yaw)
        if abs(error) > cfg.turn_in_place:
            angular = float(np.clip(cfg.turn_gain * error, -cfg.max_angular, cfg.max_angular))
            return VelocityCommand(0.0, angular)
        speed = cfg.max_linear
        if cfg.slowdown_distance > 0:
            speed = max(speed * min(1.0, self.remaining / cfg.slowdown_distance), cfg.min_linear)
        curvature = 2.0 * math.sin(error) / distance
        if abs(curvature * speed) > cfg.max_angular:
            speed = cfg.max_angular / abs(curvature)
        return VelocityCommand(speed, speed * curvature)

    def report(self, result: MotionResult) -> FollowStatus:
        """Take in the outcome of the last command; a collision makes the follower BLOCKED."""
        if result.blocked and self.status is FollowStatus.FOLLOWING:
            self.status = FollowStatus.BLOCKED
        return self.status

    def _project(self, xy: np.ndarray) -> float:
        """Arc length of the point of the path nearest to `xy` (2,), among the points from the
        current progress to two look-ahead distances beyond it (so that a path passing near
        itself is not short-cut)."""
        if len(self._path) == 1:
            return 0.0
        starts, ends = self._path[:-1], self._path[1:]
        segment = ends - starts
        length_sq = np.maximum((segment**2).sum(axis=1), 1e-18)
        t = np.clip(((xy - starts) * segment).sum(axis=1) / length_sq, 0.0, 1.0)
        arc = self._cumulative[:-1] + t * np.sqrt(length_sq)
        arc = np.clip(arc, self._progress, self._progress + 2.0 * self.config.lookahead)
        points = np.array([self._point_at(a) for a in arc])
        return float(arc[np.argmin(np.linalg.norm(points - xy, axis=1))])

    def _point_at(self, arc: float) -> np.ndarray:
        """The path point (2,) at arc length `arc`, clamped to the path."""
        if len(self._path) == 1:
            return self._path[0]
        arc = float(np.clip(arc, 0.0, self._cumulative[-1]))
        last = len(self._path) - 2
        index = min(int(np.searchsorted(self._cumulative, arc, side="right")) - 1, last)
        start, stop = self._cumulative[index], self._cumulative[index + 1]
        t = (arc - start) / max(stop - start, 1e-18)
        return self._path[index] + t * (self._path[index + 1] - self._path[index])
