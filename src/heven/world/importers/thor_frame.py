"""AI2-THOR's frame to HEVEN's.

AI2-THOR (Unity) is y-up and left-handed: x to the right, y up, z forward. HEVEN is z-up and
right-handed. A point (x, y, z) of AI2-THOR is (x, z, y) in HEVEN: its horizontal z becomes our
y and its height y our z; swapping two axes turns the left-handed frame into a right-handed one.

Unity turns a positive angle about its up axis clockwise seen from above (+z towards +x), so a
rotation of r degrees about AI2-THOR's y is a yaw of -radians(r) about HEVEN's z. An asset's box
(x width, y height, z depth) is (x, z, y) = (sx, sy, sz) along the object's own axes, which the
yaw turns like every other vector.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import shapely

from heven.core import Box3D, wrap_angle


def thor_point(point: Mapping[str, float]) -> np.ndarray:
    """An AI2-THOR {x, y, z} point in HEVEN coordinates, (3,) metres."""
    return np.array([float(point["x"]), float(point["z"]), float(point["y"])])


def thor_xy(point: Mapping[str, float]) -> tuple[float, float]:
    """The horizontal part (x, z) of an AI2-THOR point as HEVEN (x, y), metres."""
    return (float(point["x"]), float(point["z"]))


def thor_yaw(rotation_y_deg: float) -> float:
    """HEVEN yaw (radians, in [-pi, pi)) of a rotation of `rotation_y_deg` about AI2-THOR's y."""
    return wrap_angle(-math.radians(float(rotation_y_deg)))


def tilt_deg(rotation: Mapping[str, float]) -> float:
    """Angle between an object's up axis and the world's up, degrees in [0, 180], for an
    AI2-THOR rotation {x, y, z} in degrees. Unity applies z, then x, then y; the turn about y
    keeps the up axis' height, so the tilt is acos(cos x cos z)."""
    cos_tilt = math.cos(math.radians(float(rotation["x"]))) * math.cos(
        math.radians(float(rotation["z"]))
    )
    return math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))


def box_from_pose(
    position: Mapping[str, float], rotation: Mapping[str, float], size: tuple[float, float, float]
) -> Box3D:
    """The box of an object centred at AI2-THOR `position`, turned by `rotation` (degrees; only
    the turn about the up axis is kept) and of HEVEN-axes `size` (sx, sy, sz)."""
    center = thor_point(position)
    return Box3D(tuple(center), tuple(float(s) for s in size), thor_yaw(rotation["y"]))


def box_corners(
    position: Mapping[str, float], rotation: Mapping[str, float], size: tuple[float, float, float]
) -> np.ndarray:
    """AI2-THOR corners [x, y, z] (8, 3) of a box of HEVEN-axes `size` centred at `position`
    and turned by the full `rotation` (degrees; Unity applies z, then x, then y)."""
    sx, sy, sz = size
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    local = signs * np.array([sx, sz, sy]) / 2.0  # AI2-THOR axes: width, height, depth
    rx, ry, rz = (math.radians(float(rotation[k])) for k in ("x", "y", "z"))
    turn_x = np.array(
        [[1, 0, 0], [0, math.cos(rx), -math.sin(rx)], [0, math.sin(rx), math.cos(rx)]]
    )
    turn_y = np.array(
        [[math.cos(ry), 0, math.sin(ry)], [0, 1, 0], [-math.sin(ry), 0, math.cos(ry)]]
    )
    turn_z = np.array(
        [[math.cos(rz), -math.sin(rz), 0], [math.sin(rz), math.cos(rz), 0], [0, 0, 1]]
    )
    center = np.array([float(position[k]) for k in ("x", "y", "z")])
    return local @ (turn_y @ turn_x @ turn_z).T + center


def box_from_corners(corners: list[list[float]] | np.ndarray) -> Box3D:
    """The smallest upright box around AI2-THOR box corners, (8, 3) as [x, y, z] each: the
    minimum-area rectangle of their footprint and the range of their heights."""
    points = np.asarray(corners, dtype=float)[:, [0, 2, 1]]
    hull = shapely.MultiPoint(points[:, :2].tolist()).convex_hull
    rect = shapely.minimum_rotated_rectangle(hull)
    z0, z1 = float(points[:, 2].min()), float(points[:, 2].max())
    if not isinstance(rect, shapely.Polygon):  # degenerate: a line or a point from above
        (x0, y0, x1, y1) = hull.bounds
        size = (max(x1 - x0, 1e-3), max(y1 - y0, 1e-3), max(z1 - z0, 1e-3))
        return Box3D(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), size, 0.0)
    ring = np.asarray(rect.exterior.coords)[:4]
    edge_a, edge_b = ring[1] - ring[0], ring[2] - ring[1]
    center = ring.mean(axis=0)
    yaw = wrap_angle(math.atan2(edge_a[1], edge_a[0]))
    size = (float(np.hypot(*edge_a)), float(np.hypot(*edge_b)), max(z1 - z0, 1e-3))
    return Box3D((float(center[0]), float(center[1]), (z0 + z1) / 2), size, yaw)
