"""Where to stand to see a point: the vertical reach of the robot's own camera.

A fixed, tilted camera sees a point at height z only from far enough away: a shelf top above
the camera leaves the top of the image when the robot comes close, and so does an object on
the floor at the bottom. `CameraView` reads the camera's height, forward offset and the
elevation of the image's top and bottom edges from a posed frame (nothing of the world), and
`min_distance(z)` gives the nearest horizontal distance from the robot's centre from which
a point at height z is inside the view, `margin` radians inside its edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heven.core import Frame, Pose2D


@dataclass(frozen=True)
class CameraView:
    """height: m above the floor; forward: m ahead of the robot's centre; upper, lower: rad,
    elevation of the top and bottom image edges (up positive) in the image's centre column."""

    height: float
    forward: float
    upper: float
    lower: float

    @classmethod
    def of(cls, frame: Frame, pose: Pose2D) -> CameraView:
        """The camera of a frame taken at `pose` (camera frame x right, y down, z forward)."""
        transform = np.asarray(frame.world_from_camera, dtype=float)
        position, axis = transform[:3, 3], transform[:3, 2]
        heading = np.array([math.cos(pose.yaw), math.sin(pose.yaw)])
        pitch = math.asin(float(np.clip(axis[2], -1.0, 1.0)))
        intrinsics = frame.intrinsics
        above = math.atan(intrinsics.cy / intrinsics.fy)
        below = math.atan((intrinsics.height - 1 - intrinsics.cy) / intrinsics.fy)
        forward = float((position[:2] - pose.xy) @ heading)
        return cls(float(position[2]), forward, pitch + above, pitch - below)

    def min_distance(self, z: float, margin: float) -> float:
        """m: the nearest robot-centre distance (facing it) from which a point at height `z`
        is in view `margin` rad inside the image edges; inf if no distance is."""
        rise = z - self.height
        edge = self.upper - margin if rise > 0 else -(self.lower + margin)
        if rise == 0 or edge >= math.pi / 2:
            return max(self.forward, 0.0)
        if edge <= 0:
            return math.inf
        return abs(rise) / math.tan(edge) + self.forward
