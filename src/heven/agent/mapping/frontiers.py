"""Frontiers: the edges between seen free floor and the unknown, and which one to visit next.

A frontier cell is a free cell of the occupancy map with an unknown 8-neighbour. Frontier cells
are clustered into 8-connected components; components smaller than `min_cells` are dropped,
and larger ones are cut into pieces by square tiles `segment_length` wide, so that a long
frontier (the edge of what was seen through a door) offers several goals, each near the part
it explores. Each piece (a "frontier" below) gets a goal: the traversable cell within
`goal_reach` of the piece that is geodesically nearest to the robot on the map's `FloorGrid`
(pieces with no reachable goal are dropped). A frontier is then ranked by its cost:

- "nearest": the geodesic distance to its goal (Yamauchi's nearest-frontier policy);
- "gain": that distance minus `gain_weight` times its information gain, the unknown area
  (m²) within `sensor_range` of the goal.

Goals that the robot failed to reach are blacklisted: a frontier whose goal lies within
`blacklist_radius` of a blacklisted point is skipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import ndimage

from heven.core import InputError
from heven.core.grid import FloorGrid

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class FrontierConfig:
    """Frontier clustering and selection.

    min_cells: smallest cluster kept, cells. segment_length: m, side of the tiles that cut
    clusters into frontiers. goal_reach: m, how far from its cluster a goal
    may lie. strategy: "nearest" or "gain" (see the module docstring). sensor_range: m, radius
    of the information-gain disc. gain_weight: m of travel one m² of unknown area is worth.
    blacklist_radius: m.
    """

    min_cells: int = 8
    segment_length: float = 1.5
    goal_reach: float = 0.8
    strategy: Literal["nearest", "gain"] = "nearest"
    sensor_range: float = 3.0
    gain_weight: float = 0.2
    blacklist_radius: float = 0.5

    def __post_init__(self) -> None:
        if self.strategy not in ("nearest", "gain"):
            raise InputError(
                f"frontier strategy must be 'nearest' or 'gain', not {self.strategy!r}"
            )
        if (
            self.min_cells < 1
            or self.goal_reach < 0
            or min(self.sensor_range, self.segment_length) <= 0
        ):
            raise InputError(
                "frontier config needs min_cells >= 1, goal_reach >= 0, sensor_range > 0 "
                "and segment_length > 0"
            )


@dataclass(frozen=True)
class Frontier:
    """One frontier (a cluster piece): its cells (K, 2) (row, col), their centroid (2,) world
    xy, the goal (2,) world xy, the geodesic distance to the goal (m), the unknown area near
    the goal (m²) and the ranking cost."""

    cells: np.ndarray
    centroid: np.ndarray
    goal: np.ndarray
    distance: float
    gain: float
    cost: float

    @property
    def size(self) -> int:
        return len(self.cells)


def frontier_mask(free: np.ndarray, known: np.ndarray) -> np.ndarray:
    """(H, W) bool: free cells with an unknown 8-neighbour (outside the grid is unknown)."""
    unknown = np.pad(~np.asarray(known, dtype=bool), 1, constant_values=True)
    return free & ndimage.binary_dilation(unknown, _EIGHT)[1:-1, 1:-1]


def find_frontiers(
    free: np.ndarray,
    known: np.ndarray,
    grid: FloorGrid,
    position: np.ndarray,
    config: FrontierConfig | None = None,
) -> list[Frontier]:
    """The frontiers of a map (free, known: (H, W) bool on the cells of `grid`) that have a
    goal reachable from `position` (2,), cheapest first."""
    cfg = config or FrontierConfig()
    if free.shape != grid.shape or known.shape != grid.shape:
        raise InputError(f"frontier masks {free.shape} do not match the grid {grid.shape}")
    labels, count = ndimage.label(frontier_mask(free, known), _EIGHT)
    if count == 0 or not grid.free.any():
        return []
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    labels[sizes[labels] < cfg.min_cells] = 0
    if not labels.any():
        return []
    labels = _cut_into_tiles(labels, max(1, round(cfg.segment_length / grid.resolution)))
    distance_to_robot = _distance_from(grid, position)
    # for every cell, the nearest frontier cell (its label) and how far it is
    gap, nearest = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    owner = labels[nearest[0], nearest[1]]
    candidate = (
        grid.free & np.isfinite(distance_to_robot) & (gap * grid.resolution <= cfg.goal_reach)
    )
    rows, cols = np.nonzero(candidate)
    if rows.size == 0:
        return []
    # per frontier, the candidate cell nearest to the robot
    order = np.lexsort((distance_to_robot[rows, cols], owner[rows, cols]))
    rows, cols = rows[order], cols[order]
    owners = owner[rows, cols]
    first = np.flatnonzero(np.r_[True, owners[1:] != owners[:-1]])
    unknown = ~known
    frontiers = []
    for index in first:
        cell = np.array([rows[index], cols[index]])
        distance = float(distance_to_robot[cell[0], cell[1]])
        gain = _unknown_area(unknown, cell, cfg.sensor_range, grid.resolution)
        cost = distance - cfg.gain_weight * gain if cfg.strategy == "gain" else distance
        cells = np.argwhere(labels == owners[index])
        frontiers.append(
            Frontier(
                cells=cells,
                centroid=grid.to_world(cells.mean(axis=0)),
                goal=grid.to_world(cell),
                distance=distance,
                gain=gain,
                cost=cost,
            )
        )
    return sorted(frontiers, key=lambda f: f.cost)


def select_frontier(
    frontiers: list[Frontier], blacklist: list[np.ndarray], config: FrontierConfig | None = None
) -> Frontier | None:
    """The cheapest frontier whose goal is not within `blacklist_radius` of a blacklisted
    point (each (2,) world xy), or None."""
    cfg = config or FrontierConfig()
    banned = np.asarray(blacklist, dtype=float).reshape(-1, 2)
    for frontier in sorted(frontiers, key=lambda f: f.cost):
        if not (np.linalg.norm(banned - frontier.goal, axis=1) <= cfg.blacklist_radius).any():
            return frontier
    return None


def _cut_into_tiles(labels: np.ndarray, tile: int) -> np.ndarray:
    """Labels (H, W) int with every labelled region split by square tiles of `tile` cells:
    a new label 1..K per (region, tile) pair, 0 stays 0."""
    rows, cols = np.nonzero(labels)
    tiles_per_row = labels.shape[1] // tile + 1
    keys = labels[rows, cols].astype(np.int64) * (labels.shape[0] // tile + 1) + rows // tile
    keys = keys * tiles_per_row + cols // tile
    _, pieces = np.unique(keys, return_inverse=True)
    result = np.zeros_like(labels)
    result[rows, cols] = pieces + 1
    return result


def _distance_from(grid: FloorGrid, position: np.ndarray) -> np.ndarray:
    """Geodesic distance (H, W), metres, from the free cell nearest to `position` (2,)."""
    start = grid.to_cell(grid.nearest_free(np.asarray(position, dtype=float)))
    source = np.zeros(grid.shape, dtype=bool)
    source[start[0], start[1]] = True
    return grid.distance_field(source)


def _unknown_area(unknown: np.ndarray, cell: np.ndarray, radius: float, resolution: float) -> float:
    """Area (m²) of unknown cells whose centres lie within `radius` of the centre of `cell`."""
    reach = math.floor(radius / resolution)
    h, w = unknown.shape
    r0, r1 = max(cell[0] - reach, 0), min(cell[0] + reach + 1, h)
    c0, c1 = max(cell[1] - reach, 0), min(cell[1] + reach + 1, w)
    rows, cols = np.ogrid[r0:r1, c0:c1]
    disc = (rows - cell[0]) ** 2 + (cols - cell[1]) ** 2 <= reach**2
    return float(np.count_nonzero(unknown[r0:r1, c0:c1] & disc)) * resolution**2
