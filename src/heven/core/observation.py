"""What a robot senses and what it is told to do."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from heven.core.geometry import Pose2D


@dataclass(frozen=True, slots=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a depth camera, pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_rad: float) -> CameraIntrinsics:
        """Square-pixel intrinsics for a horizontal field of view, principal point centred."""
        f = (width / 2.0) / math.tan(hfov_rad / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    def ray_directions(self) -> np.ndarray:
        """Unit-depth ray per pixel in the camera frame (x right, y down, z forward), (H, W, 3)."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        x = (u - self.cx) / self.fx
        y = (v - self.cy) / self.fy
        return np.stack([x, y, np.ones_like(x, dtype=float)], axis=-1)


@dataclass(frozen=True, slots=True)
class Frame:
    """One posed RGB-D frame.

    depth: (H, W) float32, metres along the optical axis; NaN where nothing was measured.
    world_from_camera: (4, 4) float, camera frame (x right, y down, z forward) to world.
    rgb: optional (H, W, 3) uint8.
    """

    time: float
    depth: np.ndarray
    intrinsics: CameraIntrinsics
    world_from_camera: np.ndarray
    rgb: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class Detection:
    """One open-vocabulary detection in a frame.

    mask: (H, W) bool. `attributes` holds what the detector could read of the instance
    (e.g. {"color": "brown", "material": "leather"}); it never carries ground-truth identity.
    """

    label: str
    score: float
    mask: np.ndarray
    attributes: dict[str, str] = field(default_factory=dict)

    @property
    def pixel_count(self) -> int:
        return int(self.mask.sum())


@dataclass(frozen=True, slots=True)
class Observation:
    """What the agent receives at one tick: the robot's pose, a frame and its detections."""

    time: float
    pose: Pose2D
    frame: Frame
    detections: tuple[Detection, ...] = ()


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """A body-frame velocity: forward speed (m/s) and yaw rate (rad/s)."""

    linear: float = 0.0
    angular: float = 0.0


STOP_COMMAND = VelocityCommand(0.0, 0.0)


@dataclass(frozen=True, slots=True)
class MotionResult:
    """The outcome of one command tick: where the robot ended and whether it was blocked."""

    pose: Pose2D
    time: float
    blocked: bool = False
    distance: float = 0.0
    rotation: float = 0.0
