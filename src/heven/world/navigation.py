"""Ground-truth navigation: a traversability grid of a scene and geodesic distances on it.

The grid holds, for every `resolution`-sized cell, whether the centre of a robot of radius
`robot_radius` may stand at the cell centre: inside a room's floor (or a door opening), and at
more than the robot radius from every wall, piece of furniture and the outside. Small objects
are not obstacles. Cells are indexed (row, col) = (y, x): cell (i, j) has its centre at
`origin + ((j + 0.5) * resolution, (i + 0.5) * resolution)`.

Geodesic distances and shortest paths are those of `heven.core.grid.FloorGrid`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from heven.core import InputError
from heven.core.grid import FloorGrid, Rasteriser, path_length
from heven.world.mjcf import RobotBodyConfig
from heven.world.scene import Scene

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class NavGridConfig:
    """Parameters of the traversability grid.

    robot_radius: m, obstacles are inflated by it (the robot's footprint is a disc).
    resolution: m, side of a square cell.
    robot_height: m, furniture whose box bottom is at or above it passes over the robot and is
        not an obstacle; the simulated robot's body top (mjcf.RobotBodyConfig), so that ground
        truth and the MuJoCo robot agree on what blocks it.
    door_depth: m, each door opening is made floor over this depth across its wall, so that
        rooms whose floor polygons stop at the wall's faces still connect through it.
    snap_distance: m, a query point that lies in an inflated (non-free) cell is moved to the
        nearest free cell if that is at most this far; farther, it counts as unreachable.
    cache_size: number of distance fields kept (each is one float64 per cell).
    """

    robot_radius: float = 0.25
    resolution: float = 0.05
    robot_height: float = RobotBodyConfig().top
    door_depth: float = 0.4
    snap_distance: float = 0.3
    cache_size: int = 32

    def __post_init__(self) -> None:
        if self.resolution <= 0 or self.robot_radius < 0 or self.snap_distance < 0:
            raise InputError(
                f"navigation grid needs resolution > 0 and robot_radius, snap_distance >= 0 "
                f"(got {self.resolution}, {self.robot_radius}, {self.snap_distance})"
            )
        if self.cache_size < 1:
            raise InputError(f"navigation grid cache_size must be >= 1 (got {self.cache_size})")


def _rectangle(center: np.ndarray, along: np.ndarray, length: float, depth: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle centred at `center`, `length` along the unit `along`."""
    across = np.array([-along[1], along[0]])
    half_l, half_d = along * (length / 2.0), across * (depth / 2.0)
    signs = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)])
    return center + signs[:, :1] * half_l + signs[:, 1:] * half_d


def _wall_polygon(a: np.ndarray, b: np.ndarray, thickness: float) -> np.ndarray:
    """Footprint (4, 2) of a straight wall from `a` to `b` (flat ends)."""
    length = float(np.linalg.norm(b - a))
    along = (b - a) / length if length > 0 else np.array([1.0, 0.0])
    return _rectangle((a + b) / 2.0, along, length, thickness)


class NavGrid(FloorGrid):
    """The ground-truth free space of a scene for a disc robot (a `FloorGrid` rasterised from
    the scene), with geodesic distance fields and paths."""

    def __init__(
        self,
        free: np.ndarray,
        origin: tuple[float, float] | np.ndarray,
        resolution: float,
        config: NavGridConfig | None = None,
    ) -> None:
        self.config = replace(config or NavGridConfig(), resolution=float(resolution))
        super().__init__(
            free, origin, resolution, self.config.snap_distance, self.config.cache_size
        )

    # ----------------------------------------------------------------- construction

    @classmethod
    def from_scene(cls, scene: Scene, config: NavGridConfig | None = None, **overrides) -> NavGrid:
        """Rasterise `scene`: floors and door openings free, walls and furniture occupied,
        then obstacles inflated by the robot radius. Keyword `overrides` replace fields of
        `config` (e.g. `NavGrid.from_scene(scene, robot_radius=0.3)`)."""
        cfg = replace(config or NavGridConfig(), **overrides)
        res = cfg.resolution
        floors = [np.asarray(room.polygon, dtype=float) for room in scene.rooms]
        doors = [
            _rectangle(
                np.asarray(door.center, dtype=float),
                np.array([math.cos(door.yaw), math.sin(door.yaw)]),
                door.width,
                cfg.door_depth,
            )
            for door in scene.doors
        ]
        walls = [
            _wall_polygon(np.asarray(w.a, dtype=float), np.asarray(w.b, dtype=float), w.thickness)
            for w in scene.walls
        ]
        furniture = [
            f.box.to_box().footprint()
            for f in scene.furniture
            if f.box.to_box().bottom_z < cfg.robot_height
        ]
        corners = np.concatenate(floors + doors)
        margin = cfg.robot_radius + 2 * res
        origin = np.floor((corners.min(axis=0) - margin) / res) * res
        shape_xy = np.ceil((corners.max(axis=0) + margin - origin) / res).astype(int)
        grid = Rasteriser(origin, res, (int(shape_xy[1]), int(shape_xy[0])))
        floor = grid.fill(floors + doors)
        occupied = ~floor | grid.fill(walls + furniture)
        # Distances between cell centres underestimate the distance from a free cell's centre
        # to an obstacle's true edge by up to half a cell diagonal: keep that much more.
        clearance = ndimage.distance_transform_edt(~occupied) * res - res * math.sqrt(0.5)
        free = clearance > cfg.robot_radius
        log.debug("nav grid of %s: %s cells, %d free", scene.id, free.shape, int(free.sum()))
        return cls(free, origin, res, cfg)


__all__ = ["NavGrid", "NavGridConfig", "path_length"]
