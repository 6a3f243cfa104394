"""Poses and oriented boxes in the world frame (metres, radians, z up, yaw about z)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def wrap_angle(angle: float) -> float:
    """`angle` wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A planar pose: position (x, y) in metres and heading yaw in radians."""

    x: float
    y: float
    yaw: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        """Position as a (2,) float array."""
        return np.array([self.x, self.y])

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance between the two positions, metres."""
        return math.hypot(self.x - other.x, self.y - other.y)

    def to_list(self) -> list[float]:
        return [self.x, self.y, self.yaw]

    @classmethod
    def from_list(cls, values: list[float] | tuple[float, ...]) -> Pose2D:
        x, y, *rest = values
        return cls(float(x), float(y), float(rest[0]) if rest else 0.0)


@dataclass(frozen=True, slots=True)
class Box3D:
    """An oriented 3D box: centre (3,), full size (3,) along its own axes, yaw about z."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    _rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        object.__setattr__(self, "_rotation", np.array([[c, -s], [s, c]]))

    @property
    def bottom_z(self) -> float:
        return self.center[2] - self.size[2] / 2.0

    @property
    def top_z(self) -> float:
        return self.center[2] + self.size[2] / 2.0

    @property
    def footprint_area(self) -> float:
        return self.size[0] * self.size[1]

    def footprint(self) -> np.ndarray:
        """Corners of the bird's-eye footprint, (4, 2), counter-clockwise."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return local @ self._rotation.T + np.array(self.center[:2])

    def to_local_xy(self, points_xy: np.ndarray) -> np.ndarray:
        """World (N, 2) points in the box's own horizontal frame, (N, 2)."""
        return (np.asarray(points_xy, dtype=float) - np.array(self.center[:2])) @ self._rotation

    def contains_xy(self, points_xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether each (N, 2) point lies in the footprint shrunk by `margin` metres, (N,) bool."""
        local = self.to_local_xy(np.atleast_2d(points_xy))
        half = np.array(self.size[:2]) / 2.0 - margin
        return np.all(np.abs(local) <= half + 1e-9, axis=1)

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether each (N, 3) point lies in the box shrunk by `margin` metres, (N,) bool."""
        points = np.atleast_2d(points)
        inside_z = np.abs(points[:, 2] - self.center[2]) <= self.size[2] / 2.0 - margin + 1e-9
        return self.contains_xy(points[:, :2], margin) & inside_z

    def horizontal_distance_to(self, xy: np.ndarray) -> float:
        """Horizontal distance from a point (2,) to the footprint (0 inside), metres."""
        local = self.to_local_xy(np.atleast_2d(xy))[0]
        excess = np.maximum(np.abs(local) - np.array(self.size[:2]) / 2.0, 0.0)
        return float(np.hypot(*excess))

    def to_dict(self) -> dict:
        return {"center": list(self.center), "size": list(self.size), "yaw": self.yaw}
