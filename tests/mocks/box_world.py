"""An analytic world of axis-aligned boxes on a floor at z = 0, rendered by ray-box
intersection, and a kinematic disc robot in it that implements `heven.core.Robot`.

Independent of `heven.world`: the camera mount mirrors the simulated robot's convention
(x right, y down, z forward; mounted `height` above the floor, `forward` ahead of the robot's
centre, pitched `tilt` down), so that the agent's code sees the same kind of frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from heven.core import (
    CameraIntrinsics,
    Frame,
    MotionResult,
    Observation,
    Pose2D,
    VelocityCommand,
    VirtualClock,
    wrap_angle,
)

from .robot_base import HeldPose


@dataclass(frozen=True)
class Box:
    """An axis-aligned box from corner `lo` (x, y, z) to corner `hi`, metres."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


def walls_around(x0: float, y0: float, x1: float, y1: float, t: float = 0.1, h: float = 2.5):
    """Four wall boxes whose inner faces bound [x0, x1] x [y0, y1]."""
    return [
        Box((x0 - t, y0 - t, 0), (x1 + t, y0, h)),
        Box((x0 - t, y1, 0), (x1 + t, y1 + t, h)),
        Box((x0 - t, y0, 0), (x0, y1, h)),
        Box((x1, y0, 0), (x1 + t, y1, h)),
    ]


def render_depth(
    boxes: list[Box], world_from_camera: np.ndarray, intrinsics: CameraIntrinsics, max_depth: float
) -> np.ndarray:
    """(H, W) float32 z-depth of the nearest box face or floor, NaN beyond `max_depth`."""
    rays = intrinsics.ray_directions().reshape(-1, 3) @ world_from_camera[:3, :3].T
    origin = world_from_camera[:3, 3]
    depth = np.full(len(rays), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        down = rays[:, 2] < 0
        depth[down] = -origin[2] / rays[down, 2]
        for box in boxes:
            t1 = (np.array(box.lo) - origin) / rays
            t2 = (np.array(box.hi) - origin) / rays
            near = np.nanmax(np.minimum(t1, t2), axis=1)
            far = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (far >= near) & (near > 0)
            depth[hit] = np.minimum(depth[hit], near[hit])
    depth[depth > max_depth] = np.nan
    return depth.reshape(intrinsics.height, intrinsics.width).astype(np.float32)


def camera_pose(pose: Pose2D, height: float, forward: float, tilt: float) -> np.ndarray:
    """(4, 4) world-from-camera transform of a camera on a robot at `pose`."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    look = np.array([math.cos(tilt) * c, math.cos(tilt) * s, -math.sin(tilt)])
    right = np.array([s, -c, 0.0])
    transform = np.eye(4)
    transform[:3, 0], transform[:3, 1], transform[:3, 2] = right, np.cross(look, right), look
    transform[:3, 3] = [pose.x + forward * c, pose.y + forward * s, height]
    return transform


@dataclass
class BoxRobot(HeldPose):
    """A disc robot that moves as an exact unicycle, one `tick` per command, and stops
    (reporting `blocked`) instead of entering a box whose bottom is below its `top`."""

    boxes: list[Box]
    start: Pose2D
    radius: float = 0.25
    top: float = 1.25
    tick: float = 0.05
    max_linear: float = 0.5
    max_angular: float = 1.0
    intrinsics: CameraIntrinsics = field(
        default_factory=lambda: CameraIntrinsics.from_fov(64, 48, math.radians(90.0))
    )
    camera_height: float = 1.1
    camera_forward: float = 0.15
    camera_tilt: float = math.radians(15.0)
    max_depth: float = 6.0
    _clock: VirtualClock = field(default_factory=VirtualClock)

    def __post_init__(self) -> None:
        self._pose = self.start
        self.observations = 0

    @property
    def clock(self) -> VirtualClock:
        return self._clock

    def collides(self, x: float, y: float) -> bool:
        for box in self.boxes:
            if box.lo[2] >= self.top:
                continue
            dx = max(box.lo[0] - x, 0.0, x - box.hi[0])
            dy = max(box.lo[1] - y, 0.0, y - box.hi[1])
            if math.hypot(dx, dy) < self.radius:
                return True
        return False

    def observe(self) -> Observation:
        self.observations += 1
        transform = camera_pose(
            self._pose, self.camera_height, self.camera_forward, self.camera_tilt
        )
        depth = render_depth(self.boxes, transform, self.intrinsics, self.max_depth)
        now = self._clock.now()
        return Observation(now, self._pose, Frame(now, depth, self.intrinsics, transform))

    def send_command(self, command: VelocityCommand) -> MotionResult:
        linear = float(np.clip(command.linear, -self.max_linear, self.max_linear))
        angular = float(np.clip(command.angular, -self.max_angular, self.max_angular))
        pose, dt = self._pose, self.tick
        yaw = pose.yaw + angular * dt / 2.0  # midpoint heading: second-order accurate arc
        end = Pose2D(
            pose.x + linear * dt * math.cos(yaw),
            pose.y + linear * dt * math.sin(yaw),
            wrap_angle(pose.yaw + angular * dt),
        )
        now = self._clock.advance(dt)
        if self.collides(end.x, end.y):
            self._pose = Pose2D(pose.x, pose.y, end.yaw)
            return MotionResult(self._pose, now, blocked=True, rotation=abs(angular) * dt)
        self._pose = end
        return MotionResult(end, now, distance=abs(linear) * dt, rotation=abs(angular) * dt)
