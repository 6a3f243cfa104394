"""Room segmentation of a free-space map: distance transform, watershed, merges at wide openings.

1. The distance transform of the free cells gives each cell its clearance (m) to the nearest
   non-free cell.
2. Markers are the connected regions wider than a doorway: clearance above
   `marker_clearance`. A watershed on the negated clearance grows them over the free space, so
   that basins meet along the narrowest passages (doorways, where the clearance is half the
   opening). Free components without any marker become regions of their own.
3. Two adjacent regions are merged when the opening between them is wider than `door_width`
   (from the largest clearance along their shared border): that border crosses open floor,
   not a doorway (an L-shaped room, a wide arch).
4. Regions smaller than `min_room_area` are merged into the neighbour they share the longest
   border with, or dropped if they have none.

Rooms get ids 1..K in order of decreasing area; each has its mask, a simplified polygon (world
xy, holes where furniture stands inside) and the centroid of its cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from skimage.measure import find_contours
from skimage.segmentation import watershed

from heven.core import InputError


@dataclass(frozen=True)
class RoomConfig:
    """Segmentation thresholds, metres and m².

    marker_clearance: a cell this far from any non-free cell lies in a wide region, a room's
        core; above half the widest doorway. door_width: openings up to this wide separate
        rooms. min_room_area: smaller regions are merged into a neighbour.
    simplify_tolerance: of the room polygons.
    """

    marker_clearance: float = 0.65
    door_width: float = 1.3
    min_room_area: float = 2.0
    simplify_tolerance: float = 0.1

    def __post_init__(self) -> None:
        if self.marker_clearance <= 0 or self.door_width <= 0 or self.min_room_area < 0:
            raise InputError(f"room config needs positive clearance and door width: {self}")


@dataclass(frozen=True)
class Room:
    """One room: integer id, (H, W) bool mask, polygon (world xy), centroid (2,), area (m²)."""

    id: int
    mask: np.ndarray
    polygon: shapely.Polygon
    centroid: np.ndarray
    area: float


@dataclass(frozen=True)
class RoomMap:
    """Rooms on a grid: labels (H, W) int, 0 outside every room, else the room id."""

    labels: np.ndarray
    rooms: tuple[Room, ...]
    origin: np.ndarray
    resolution: float

    def room_at(self, xy: np.ndarray) -> int:
        """Id of the room containing the point `xy` (2,), 0 if none."""
        col, row = np.floor((np.asarray(xy, float) - self.origin) / self.resolution).astype(int)
        h, w = self.labels.shape
        return int(self.labels[row, col]) if 0 <= row < h and 0 <= col < w else 0


def segment_rooms(
    free: np.ndarray,
    origin: np.ndarray,
    resolution: float,
    config: RoomConfig | None = None,
) -> RoomMap:
    """Rooms of a free-space mask (H, W) bool whose cell (0, 0) has its lower-left corner at
    world `origin` (2,), cells `resolution` metres wide."""
    cfg = config or RoomConfig()
    free = np.asarray(free, dtype=bool)
    if free.ndim != 2 or resolution <= 0:
        raise InputError(
            f"rooms need a 2-D free mask and resolution > 0 ({free.shape}, {resolution})"
        )
    origin = np.asarray(origin, dtype=float).reshape(2)
    clearance = ndimage.distance_transform_edt(free) * resolution
    markers, _ = ndimage.label(clearance > cfg.marker_clearance, np.ones((3, 3), bool))
    labels = watershed(-clearance, markers, mask=free)
    orphans, _ = ndimage.label(free & (labels == 0))
    labels = np.where(orphans > 0, orphans + labels.max(), labels)
    labels = _merge_wide_openings(labels, clearance, resolution, cfg.door_width)
    labels = _merge_small(labels, round(cfg.min_room_area / resolution**2))
    return _make_rooms(labels, origin, resolution, cfg.simplify_tolerance)


# Index pairs of horizontally and vertically adjacent cells.
_NEIGHBOUR_SLICES = (
    ((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
    ((slice(None, -1), slice(None)), (slice(1, None), slice(None))),
)


def _borders(
    labels: np.ndarray, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Touching cell pairs of different regions (4-neighbours, both labels > 0): their labels
    (P, 2) int, smaller first, and the smaller of the two cells' `weights` (1 if None), (P,)."""
    pairs, values = [], []
    for first, second in _NEIGHBOUR_SLICES:
        a, b = labels[first], labels[second]
        touching = (a != b) & (a > 0) & (b > 0)
        a, b = a[touching], b[touching]
        pairs.append(np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1))
        if weights is None:
            values.append(np.ones(len(a)))
        else:
            values.append(np.minimum(weights[first][touching], weights[second][touching]))
    return np.concatenate(pairs), np.concatenate(values)


def _relabel(labels: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """Apply a label -> label mapping (parent[label]), resolving chains."""
    while True:
        grand = parent[parent]
        if np.array_equal(grand, parent):
            return parent[labels]
        parent = grand


def _merge_wide_openings(
    labels: np.ndarray, clearance: np.ndarray, resolution: float, door_width: float
) -> np.ndarray:
    """Merge regions whose shared border is wider than `door_width`: the opening through a
    border cell is 2 * clearance - resolution (the clearance is measured to the centre of
    the nearest non-free cell, half a cell beyond the opening's edge)."""
    pairs, values = _borders(labels, clearance)
    if len(pairs) == 0:
        return labels
    parent = np.arange(labels.max() + 1)
    wide = pairs[2.0 * values - resolution > door_width]
    for a, b in np.unique(wide, axis=0):
        root_a, root_b = _root(parent, a), _root(parent, b)
        parent[max(root_a, root_b)] = min(root_a, root_b)
    return _relabel(labels, parent)


def _root(parent: np.ndarray, label: int) -> int:
    while parent[label] != label:
        label = parent[label]
    return int(label)


def _merge_small(labels: np.ndarray, min_cells: int) -> np.ndarray:
    """Merge regions of fewer than `min_cells` cells into their longest-bordering neighbour,
    smallest first; drop those without neighbours."""
    while True:
        sizes = np.bincount(labels.ravel(), minlength=labels.max() + 1)
        sizes[0] = 0
        small = np.flatnonzero((sizes > 0) & (sizes < min_cells))
        if small.size == 0:
            return labels
        region = int(small[np.argmin(sizes[small])])
        pairs, lengths = _borders(labels)
        touching = (pairs == region).any(axis=1)
        if not touching.any():
            labels = np.where(labels == region, 0, labels)
            continue
        neighbours = pairs[touching].sum(axis=1) - region
        ids, inverse = np.unique(neighbours, return_inverse=True)
        shared = np.bincount(inverse, weights=lengths[touching])
        labels = np.where(labels == region, ids[np.argmax(shared)], labels)


def _make_rooms(
    labels: np.ndarray, origin: np.ndarray, resolution: float, tolerance: float
) -> RoomMap:
    ids = np.unique(labels[labels > 0])
    sizes = np.array([np.count_nonzero(labels == i) for i in ids])
    order = ids[np.lexsort((ids, -sizes))]
    final = np.zeros_like(labels)
    rooms = []
    for room_id, old in enumerate(order, start=1):
        mask = labels == old
        final[mask] = room_id
        rows, cols = np.nonzero(mask)
        centroid = origin + (np.array([cols.mean(), rows.mean()]) + 0.5) * resolution
        rooms.append(
            Room(
                id=room_id,
                mask=mask,
                polygon=mask_polygon(mask, origin, resolution).simplify(tolerance),
                centroid=centroid,
                area=float(mask.sum()) * resolution**2,
            )
        )
    return RoomMap(final, tuple(rooms), origin, resolution)


def mask_polygon(mask: np.ndarray, origin: np.ndarray, resolution: float) -> shapely.Polygon:
    """The outline of a connected (H, W) bool mask as a polygon in world xy: the largest
    boundary is the shell, the boundaries inside it are holes (cell edges, metres)."""
    contours = find_contours(np.pad(mask, 1).astype(float), 0.5)
    rings = [origin + (contour[:, ::-1] - 0.5) * resolution for contour in contours]
    polygons = [shapely.Polygon(ring) for ring in rings if len(ring) >= 4]
    if not polygons:
        return shapely.Polygon()
    shell = max(polygons, key=lambda p: p.area)
    holes = [p.exterior.coords for p in polygons if p is not shell and shell.contains(p)]
    polygon = shapely.make_valid(shapely.Polygon(shell.exterior.coords, holes))
    if isinstance(polygon, shapely.Polygon):
        return polygon
    parts = [g for g in getattr(polygon, "geoms", []) if isinstance(g, shapely.Polygon)]
    return max(parts, key=lambda p: p.area) if parts else shapely.Polygon()
