"""A metric grid over the floor, and geodesic distances and shortest paths on it.

Shared by the world's ground-truth navigation (`heven.world.navigation`, a grid rasterised from
the scene) and the agent's own map (`heven.agent.mapping`, a grid built from depth): the same
algorithms on whatever free-space mask each of them has.

Cells are indexed (row, col) = (y, x): cell (i, j) has its centre at
`origin + ((j + 0.5) * resolution, (i + 0.5) * resolution)`.

Geodesic distances come from the fast marching method (scikit-fmm, second order) on the free
cells, 4-connected, with obstacles masked out. Accuracy, measured by the tests: in an empty
room the FMM distance to a goal region matches the straight-line distance to the region's
boundary within 2 % (plus at most half a cell where the region's boundary is cut by the grid);
around a wall it is the detour length, not the straight line through the wall. Shortest paths
descend the FMM field cell by cell and are then pulled taut by line-of-sight shortcuts, so
their length is within a few cells of the geodesic distance.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from functools import cached_property

import numpy as np
import shapely
import skfmm
from scipy import ndimage

from heven.core.errors import HevenError, InputError

# Line-of-sight checks sample a segment this many times per cell of its length.
_LOS_SAMPLES_PER_CELL = 8
# Offsets of the 8 neighbours of a cell, (8, 2) (row, col).
_NEIGHBOURS = np.array([(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)])


def path_length(waypoints: np.ndarray) -> float:
    """Length of a polyline through (N, 2) waypoints, metres (0 for fewer than two)."""
    points = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


class FloorGrid:
    """Free space for a disc robot on a grid, with geodesic distance fields and paths.

    free: (H, W) bool, True where the robot's centre may be. origin: (2,) world xy of the
    grid's lower-left corner, metres. resolution: cell side, metres. snap_distance: metres; a
    query point in a non-free cell is moved to the nearest free cell if that is at most this
    far, else it counts as unreachable. cache_size: distance fields kept (one float64 a cell).
    speed: optional (H, W) relative driving speed in (0, 1] of the free cells: paths then take
    least travel time (keeping to fast cells where the detour is worth it, e.g. the middle of
    a doorway) instead of least length; geodesic distances stay lengths.
    """

    def __init__(
        self,
        free: np.ndarray,
        origin: tuple[float, float] | np.ndarray,
        resolution: float,
        snap_distance: float = 0.3,
        cache_size: int = 32,
        speed: np.ndarray | None = None,
    ) -> None:
        free = np.asarray(free, dtype=bool)
        if free.ndim != 2:
            raise InputError(f"a floor grid is a 2-D mask (got shape {free.shape})")
        if resolution <= 0 or snap_distance < 0 or cache_size < 1:
            raise InputError(
                f"a floor grid needs resolution > 0, snap_distance >= 0 and cache_size >= 1 "
                f"(got {resolution}, {snap_distance}, {cache_size})"
            )
        self.free = free
        self.free.flags.writeable = False
        self.origin = np.asarray(origin, dtype=float).reshape(2)
        self.resolution = float(resolution)
        self.snap_distance = float(snap_distance)
        self.cache_size = int(cache_size)
        self._fields: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self.speed = None
        if speed is not None:
            speed = np.asarray(speed, dtype=float)
            if speed.shape != free.shape or not (speed[free] > 0).all() or (speed > 1).any():
                raise InputError("a floor grid's speed is (H, W) in (0, 1] on the free cells")
            self.speed = speed

    # ----------------------------------------------------------------- cells and points

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """Cell (row, col) of world points: (2,) -> (2,) int, (N, 2) -> (N, 2) int.
        Points outside the grid give indices outside [0, H) x [0, W)."""
        xy = np.asarray(xy, dtype=float)
        col_row = np.floor((xy - self.origin) / self.resolution).astype(int)
        return col_row[..., ::-1]

    def to_world(self, cells: np.ndarray) -> np.ndarray:
        """World xy of cell centres: (2,) -> (2,), (N, 2) (row, col) -> (N, 2) metres."""
        cells = np.asarray(cells, dtype=float)
        return self.origin + (cells[..., ::-1] + 0.5) * self.resolution

    def _in_grid(self, cells: np.ndarray) -> np.ndarray:
        h, w = self.shape
        return (
            (cells[..., 0] >= 0) & (cells[..., 0] < h) & (cells[..., 1] >= 0) & (cells[..., 1] < w)
        )

    def is_free(self, xy: np.ndarray) -> bool | np.ndarray:
        """Whether the robot may stand at each point: (2,) -> bool, (N, 2) -> (N,) bool."""
        cells = self.to_cell(xy)
        inside = self._in_grid(cells)
        clipped = self._clip(cells)
        result = inside & self.free[clipped[..., 0], clipped[..., 1]]
        return bool(result) if result.ndim == 0 else result

    def _clip(self, cells: np.ndarray) -> np.ndarray:
        h, w = self.shape
        return np.stack([np.clip(cells[..., 0], 0, h - 1), np.clip(cells[..., 1], 0, w - 1)], -1)

    @cached_property
    def _nearest_free_index(self) -> np.ndarray:
        """For each cell, the (row, col) of the nearest free cell, (2, H, W) int."""
        if not self.free.any():
            raise HevenError("the navigation grid has no free cell")
        _, indices = ndimage.distance_transform_edt(~self.free, return_indices=True)
        return indices

    def nearest_free(self, xy: np.ndarray) -> np.ndarray:
        """Centre (2,) of the free cell nearest to the point `xy` (2,), metres (points outside
        the grid are first moved to its border)."""
        cell = self._clip(self.to_cell(xy))
        nearest = self._nearest_free_index[:, cell[0], cell[1]]
        return self.to_world(nearest)

    def _snap(self, xy: np.ndarray) -> tuple[np.ndarray, float] | None:
        """Free cell (2,) for a query point and the distance moved, or None if too far."""
        xy = np.asarray(xy, dtype=float).reshape(2)
        cell = self.to_cell(xy)
        if self._in_grid(cell) and self.free[cell[0], cell[1]]:
            return cell, 0.0
        if not self.free.any():
            return None
        snapped = self.nearest_free(xy)
        moved = float(np.linalg.norm(snapped - xy))
        if moved > self.snap_distance + self.resolution:
            return None
        return self.to_cell(snapped), moved

    def polygon_mask(self, vertices: np.ndarray) -> np.ndarray:
        """Cells whose centres lie inside the polygon of (K, 2) vertices, (H, W) bool (free or
        not; combine with `free`)."""
        rasteriser = Rasteriser(self.origin, self.resolution, self.shape)
        return rasteriser.fill([np.asarray(vertices, dtype=float)])

    # ----------------------------------------------------------------- connectivity

    @cached_property
    def _labels(self) -> np.ndarray:
        labels, _ = ndimage.label(self.free)  # 4-connected, as the FMM stencil
        return labels

    def components(self) -> np.ndarray:
        """Connected components of the free space, (H, W) int: 0 where not free, else 1..K."""
        return self._labels

    def reachable(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the robot can drive from point `a` to point `b` (both (2,), metres).
        Points in inflated cells are snapped as for geodesic distances."""
        snapped_a, snapped_b = self._snap(a), self._snap(b)
        if snapped_a is None or snapped_b is None:
            return False
        (ra, ca), (rb, cb) = snapped_a[0], snapped_b[0]
        return bool(self._labels[ra, ca] == self._labels[rb, cb])

    # ----------------------------------------------------------------- geodesics

    def distances_to(self, xy: np.ndarray) -> np.ndarray:
        """(H, W) float: metres from each cell's centre to the point `xy` (2,), straight."""
        rows, cols = np.indices(self.shape)
        centres_x = self.origin[0] + (cols + 0.5) * self.resolution
        centres_y = self.origin[1] + (rows + 0.5) * self.resolution
        return np.hypot(centres_x - xy[0], centres_y - xy[1])

    def success_region(self, xy: np.ndarray, radius: float = 1.0) -> np.ndarray:
        """Free cells whose centres lie within `radius` metres (horizontally) of the point
        `xy` (2,), (H, W) bool. May be empty (e.g. a point in the middle of a large bed)."""
        return (self.distances_to(xy) <= radius) & self.free

    def distance_field(self, goal_mask: np.ndarray) -> np.ndarray:
        """Geodesic distance from every cell to the goal region, (H, W) float, metres.

        0 on free goal cells, inf on obstacles and on cells that cannot reach the goal. The
        distance is to the region's boundary (half a cell beyond the outer goal cells). Fields
        are cached per goal mask.
        """
        return self._field(goal_mask, timed=False)

    def _field(self, goal_mask: np.ndarray, timed: bool) -> np.ndarray:
        """The distance field (`timed`: the travel-time field under `speed`), cached."""
        goal = np.asarray(goal_mask, dtype=bool)
        if goal.shape != self.shape:
            raise InputError(f"goal mask has shape {goal.shape}, the grid {self.shape}")
        goal = goal & self.free
        key = bytes([timed]) + hashlib.blake2b(np.packbits(goal).tobytes(), digest_size=16).digest()
        if key in self._fields:
            self._fields.move_to_end(key)
            return self._fields[key]
        field = self._compute_field(goal, self.speed if timed else None)
        field.flags.writeable = False
        self._fields[key] = field
        if len(self._fields) > self.cache_size:
            self._fields.popitem(last=False)
        return field

    def _compute_field(self, goal: np.ndarray, speed: np.ndarray | None) -> np.ndarray:
        field = np.full(self.shape, np.inf)
        goal_labels = np.unique(self._labels[goal])
        connected = np.isin(self._labels, goal_labels[goal_labels > 0])
        field[goal] = 0.0
        if not (connected & ~goal).any():
            return field  # no goal, or the goal covers its whole component
        phi = np.ma.MaskedArray(np.where(goal, -1.0, 1.0), mask=~connected)
        if speed is None:
            marched = skfmm.distance(phi, dx=self.resolution, order=2)
        else:
            marched = skfmm.travel_time(phi, np.where(connected, speed, 1.0), self.resolution)
        reached = connected & ~goal & ~np.ma.getmaskarray(marched)
        field[reached] = np.asarray(marched)[reached]
        return field

    def geodesic_distance(self, start_xy: np.ndarray, goal_mask: np.ndarray) -> float:
        """Geodesic distance from the point `start_xy` (2,) to the goal region, metres.

        0 inside the region; inf if unreachable. A start in an inflated cell is snapped to
        the nearest free cell (at most `snap_distance` away) and the snap distance added.
        """
        snapped = self._snap(start_xy)
        if snapped is None:
            return math.inf
        (row, col), moved = snapped
        value = float(self.distance_field(goal_mask)[row, col])
        return value + moved if math.isfinite(value) else math.inf

    def shortest_path(self, start_xy: np.ndarray, goal_mask: np.ndarray) -> np.ndarray:
        """Waypoints (N, 2), metres, of a shortest path (the quickest under `speed`; its
        corners cut only through cells as fast as the cells they skip) from `start_xy` into
        the goal region:
        the start itself, then corners of the path, ending at a cell centre inside the region
        (a single waypoint if the start is inside it). Raise InputError if unreachable.
        Its length is `path_length(waypoints)`."""
        start_xy = np.asarray(start_xy, dtype=float).reshape(2)
        field = self._field(goal_mask, timed=self.speed is not None)
        snapped = self._snap(start_xy)
        if snapped is None or not math.isfinite(field[snapped[0][0], snapped[0][1]]):
            raise InputError(f"no path from ({start_xy[0]:.2f}, {start_xy[1]:.2f}) to the goal")
        cells = self._descend(field, snapped[0])
        corners = self._pull_taut(cells)
        points = self.to_world(corners)
        # The start replaces the centre of its own cell, or leads to it when it was snapped.
        return np.vstack([start_xy, points[1:] if snapped[1] == 0.0 else points])

    def _descend(self, field: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Cells (M, 2) from `start` to the first goal cell, each the steepest-descending
        neighbour of the previous one (diagonals only where both side cells are free)."""
        h, w = self.shape
        path = [np.asarray(start)]
        current = path[0]
        while field[current[0], current[1]] > 0.0:
            best, best_value = None, field[current[0], current[1]]
            for offset in _NEIGHBOURS:
                row, col = current + offset
                if not (0 <= row < h and 0 <= col < w) or field[row, col] >= best_value:
                    continue
                if (
                    offset[0]
                    and offset[1]
                    and not (
                        self.free[current[0] + offset[0], current[1]]
                        and self.free[current[0], current[1] + offset[1]]
                    )
                ):
                    continue
                best, best_value = np.array([row, col]), field[row, col]
            if best is None:  # a local minimum off the goal: cannot happen on an FMM field
                raise HevenError("shortest path descent stalled on the distance field")
            path.append(best)
            current = best
        return np.array(path)

    def _line_of_sight(self, a: np.ndarray, b: np.ndarray, slowest: float = 0.0) -> bool:
        """Whether the straight segment between cells `a` and `b` crosses free cells only (of
        speed >= `slowest` when the grid has a speed)."""
        n = int(np.ceil(_LOS_SAMPLES_PER_CELL * np.linalg.norm(b - a))) + 1
        samples = np.rint(np.linspace(a, b, n)).astype(int)
        rows, cols = samples[:, 0], samples[:, 1]
        if not self.free[rows, cols].all():
            return False
        return self.speed is None or bool((self.speed[rows, cols] >= slowest).all())

    def _pull_taut(self, cells: np.ndarray) -> np.ndarray:
        """The cell path reduced to corners (K, 2): from each corner, jump to the farthest
        later cell still in line of sight (through cells no slower than those skipped)."""
        speeds = None if self.speed is None else self.speed[cells[:, 0], cells[:, 1]]
        corners = [0]
        while corners[-1] < len(cells) - 1:
            anchor, reach = corners[-1], corners[-1] + 1
            while reach + 1 < len(cells):
                slowest = 0.0 if speeds is None else float(speeds[anchor : reach + 2].min())
                if not self._line_of_sight(cells[anchor], cells[reach + 1], slowest):
                    break
                reach += 1
            corners.append(reach)
        return cells[corners]


class Rasteriser:
    """Fills polygons into a grid of the given origin, resolution and (H, W) shape: a cell is
    inside a polygon when its centre is."""

    def __init__(self, origin: np.ndarray, resolution: float, shape: tuple[int, int]) -> None:
        self.origin, self.resolution, self.shape = origin, resolution, shape

    def fill(self, polygons: list[np.ndarray]) -> np.ndarray:
        """Union of the (K, 2) vertex polygons as an (H, W) bool mask."""
        mask = np.zeros(self.shape, dtype=bool)
        h, w = self.shape
        for vertices in polygons:
            polygon = shapely.Polygon(vertices)
            if not polygon.is_valid:
                polygon = shapely.make_valid(polygon)
            lo = np.floor((vertices.min(axis=0) - self.origin) / self.resolution).astype(int)
            hi = np.ceil((vertices.max(axis=0) - self.origin) / self.resolution).astype(int)
            c0, r0 = np.maximum(lo, 0)
            c1, r1 = min(hi[0], w), min(hi[1], h)
            if c0 >= c1 or r0 >= r1:
                continue
            xs = self.origin[0] + (np.arange(c0, c1) + 0.5) * self.resolution
            ys = self.origin[1] + (np.arange(r0, r1) + 0.5) * self.resolution
            gx, gy = np.meshgrid(xs, ys)
            mask[r0:r1, c0:c1] |= shapely.contains_xy(polygon, gx, gy)
        return mask
