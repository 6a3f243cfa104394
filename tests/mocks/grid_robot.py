"""A kinematic disc robot on an obstacle grid (no rendering), implementing `heven.core.Robot`,
and helpers to build floor grids for it. For runtime and search tests."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from heven.core import (
    CameraIntrinsics,
    Clock,
    Detection,
    Frame,
    MotionResult,
    Observation,
    Pose2D,
    VelocityCommand,
    VirtualClock,
    wrap_angle,
)
from heven.core.grid import FloorGrid

from .robot_base import HeldPose

RESOLUTION = 0.05
# A "camera" 1 m under the robot looking straight up at the floor plan: pixel (row, col) at
# depth 1 m back-projects to the world point (col, row) * RESOLUTION, so that a detection's
# mask pixel says where the object is, and it sees the whole floor from anywhere.
_FRAME_SHAPE = (120, 160)  # rows, cols: 6 m x 8 m


def _camera(pose: Pose2D) -> tuple[CameraIntrinsics, np.ndarray]:
    """Intrinsics (principal point under the robot) and world_from_camera at `pose`."""
    rows, cols = _FRAME_SHAPE
    f = 1 / RESOLUTION
    intrinsics = CameraIntrinsics(cols, rows, f, f, pose.x * f, pose.y * f)
    world_from_camera = np.eye(4)
    world_from_camera[:3, 3] = [pose.x, pose.y, -1.0]
    return intrinsics, world_from_camera


@dataclass(frozen=True)
class Seen:
    """An object the robot sees: its label, floor position (2,) m, attributes, score."""

    label: str
    xy: tuple[float, float]
    attributes: dict = field(default_factory=dict)
    score: float = 0.9


def open_floor(width: float, height: float, walls: list[tuple] = ()) -> np.ndarray:
    """(H, W) bool obstacle mask of a `width` x `height` m floor from the origin, with the
    given (x0, y0, x1, y1) rectangles blocked."""
    rows, cols = math.ceil(height / RESOLUTION), math.ceil(width / RESOLUTION)
    ys, xs = (np.indices((rows, cols)) + 0.5) * RESOLUTION
    blocked = np.zeros((rows, cols), dtype=bool)
    for x0, y0, x1, y1 in walls:
        blocked |= (xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)
    return blocked


def floor_grid(blocked: np.ndarray, robot_radius: float = 0.2) -> FloorGrid:
    """The free space of a disc robot on the obstacle mask, as a FloorGrid at the origin."""
    from scipy import ndimage

    clearance = ndimage.distance_transform_edt(~blocked) * RESOLUTION
    return FloorGrid(clearance > robot_radius, (0.0, 0.0), RESOLUTION)


@dataclass
class GridRobot(HeldPose):
    """A unicycle whose centre may not enter cells within `radius` of a blocked cell.

    `sees(pose)` gives the objects (`Seen`) detected in an observation at a pose (none by
    default).
    """

    blocked: np.ndarray
    start: Pose2D
    radius: float = 0.2
    rate: float = 20.0
    sees: Callable[[Pose2D], list[Seen]] = lambda pose: []
    time_source: Clock = field(default_factory=VirtualClock)

    def __post_init__(self) -> None:
        self._pose = self.start
        self._free = floor_grid(self.blocked, self.radius).free
        self.commands: list[VelocityCommand] = []

    @property
    def clock(self) -> Clock:
        return self.time_source

    def _free_at(self, x: float, y: float) -> bool:
        row, col = int(y / RESOLUTION), int(x / RESOLUTION)
        h, w = self._free.shape
        return 0 <= row < h and 0 <= col < w and bool(self._free[row, col])

    def observe(self) -> Observation:
        now = self.clock.now()
        frame = Frame(now, np.ones(_FRAME_SHAPE, np.float32), *_camera(self._pose))
        detections = []
        for seen in self.sees(self._pose):
            mask = np.zeros(_FRAME_SHAPE, dtype=bool)
            mask[round(seen.xy[1] / RESOLUTION), round(seen.xy[0] / RESOLUTION)] = True
            detections.append(Detection(seen.label, seen.score, mask, dict(seen.attributes)))
        return Observation(now, self._pose, frame, tuple(detections))

    def send_command(self, command: VelocityCommand) -> MotionResult:
        self.commands.append(command)
        dt = 1.0 / self.rate
        pose = self._pose
        yaw = pose.yaw + command.angular * dt / 2.0
        x = pose.x + command.linear * dt * math.cos(yaw)
        y = pose.y + command.linear * dt * math.sin(yaw)
        blocked = not self._free_at(x, y)
        if blocked:
            x, y = pose.x, pose.y
        self._pose = Pose2D(x, y, wrap_angle(pose.yaw + command.angular * dt))
        if isinstance(self.time_source, VirtualClock):
            now = self.time_source.advance(dt)
        else:
            now = self.time_source.now()
        distance = math.hypot(x - pose.x, y - pose.y)
        return MotionResult(self._pose, now, blocked, distance, abs(command.angular) * dt)
