"""From a detection's mask to world points, and from points to a robust oriented 3D box.

Back-projection: pixel (u, v) with z-depth d is the camera-frame point
((u - cx) d / fx, (v - cy) d / fy, d) (x right, y down, z forward), mapped to the world by the
frame's `world_from_camera`. Pixels without a depth reading (NaN, 0 or inf) are dropped.

Box estimation (`estimate_box`), robust to mask bleeding onto the background and to stray
depth readings, as ConceptGraphs does with DBSCAN:
1. outlier filter: points are linked when closer than `eps` (the larger of `cluster_eps` and
   `cluster_eps_spacing` times the median nearest-neighbour spacing, so that a sparse far
   view still forms one cluster); the largest connected cluster is kept, with every cluster
   at least `min_cluster_fraction` as large (a table top seen at a grazing angle falls apart
   into strips of similar size; stray points and bled background are small clusters). The
   clusters are DBSCAN's with min_samples = 1;
2. yaw: the minimum-area rectangle of the kept points' footprint (rotating calipers on the
   convex hull), folded into [-pi/4, pi/4) so that a box's yaw is unique;
3. extent: the `lower_percentile` / `upper_percentile` bounds of the points along the box's
   axes and z, at least `min_extent` on each axis.
A partial view gives a partial box: only what was seen is bounded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree

from heven.core import Box3D, CameraIntrinsics, InputError


@dataclass(frozen=True, slots=True)
class BoxEstimateConfig:
    """Parameters of `estimate_box` (metres, percent).

    cluster_eps: smallest link distance of the outlier filter.
    cluster_eps_spacing: link distance as a multiple of the median nearest-neighbour spacing.
    min_cluster_fraction: clusters smaller than this fraction of the largest are outliers.
    lower_percentile / upper_percentile: the bounds kept along each axis.
    min_extent: smallest box side (a flat or single-pixel object still has a volume).
    min_points: fewer points after filtering give no box.
    """

    cluster_eps: float = 0.05
    cluster_eps_spacing: float = 2.5
    min_cluster_fraction: float = 0.2
    lower_percentile: float = 1.0
    upper_percentile: float = 99.0
    min_extent: float = 0.02
    min_points: int = 2

    def __post_init__(self) -> None:
        if self.cluster_eps <= 0 or self.cluster_eps_spacing <= 0 or self.min_extent <= 0:
            raise InputError(f"box estimation distances must be positive: {self}")
        if not 0.0 <= self.lower_percentile < self.upper_percentile <= 100.0:
            raise InputError(f"box percentiles need 0 <= lower < upper <= 100: {self}")
        if self.min_points < 1:
            raise InputError(f"box estimation needs min_points >= 1, got {self.min_points}")
        if not 0.0 <= self.min_cluster_fraction <= 1.0:
            raise InputError(f"min_cluster_fraction must lie in [0, 1]: {self}")


def backproject(
    mask: np.ndarray,
    depth: np.ndarray,
    intrinsics: CameraIntrinsics,
    world_from_camera: np.ndarray,
) -> np.ndarray:
    """World points (N, 3) of the masked pixels with a valid depth.

    mask: (H, W) bool; depth: (H, W) metres along the optical axis; world_from_camera: (4, 4).
    """
    if mask.shape != depth.shape:
        raise InputError(f"mask {mask.shape} and depth {depth.shape} differ in shape")
    rows, cols = np.nonzero(mask)
    z = depth[rows, cols].astype(float)
    valid = np.isfinite(z) & (z > 0.0)
    rows, cols, z = rows[valid], cols[valid], z[valid]
    camera = np.column_stack(
        [(cols - intrinsics.cx) * z / intrinsics.fx, (rows - intrinsics.cy) * z / intrinsics.fy, z]
    )
    return camera @ world_from_camera[:3, :3].T + world_from_camera[:3, 3]


def thinned(mask: np.ndarray, max_pixels: int) -> np.ndarray:
    """`mask` (H, W) bool keeping at most `max_pixels` of its pixels, taken evenly in scan
    order (the mask itself when it is that small): a box needs no more, and clustering costs
    grow with the points."""
    rows, cols = np.nonzero(mask)
    stride = math.ceil(len(rows) / max_pixels)
    if stride <= 1:
        return mask
    kept = np.zeros_like(mask, dtype=bool)
    kept[rows[::stride], cols[::stride]] = True
    return kept


def largest_clusters(points: np.ndarray, config: BoxEstimateConfig) -> np.ndarray:
    """The points (M, 3) of the eps-connected clusters of `points` (N, 3) that hold at least
    `min_cluster_fraction` of the points of the largest one."""
    if len(points) < 3:
        return points
    tree = cKDTree(points)
    spacing, _ = tree.query(points, k=2)
    eps = max(config.cluster_eps, config.cluster_eps_spacing * float(np.median(spacing[:, 1])))
    pairs = tree.query_pairs(eps, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels)
    return points[sizes[labels] >= config.min_cluster_fraction * sizes.max()]


def _fold(yaw: float) -> float:
    """A rectangle's edge direction folded into [-pi/4, pi/4) (its four edges are equivalent)."""
    return (yaw + math.pi / 4.0) % (math.pi / 2.0) - math.pi / 4.0


def footprint_yaw(points_xy: np.ndarray) -> float:
    """Yaw of the minimum-area rectangle around (N, 2) points, in [-pi/4, pi/4).

    The rectangle has a side along an edge of the convex hull (rotating calipers): each hull
    edge direction is tried and the one giving the smallest bounding area wins. Collinear
    points give the direction of their line, a single point 0."""
    points_xy = np.asarray(points_xy, dtype=float)
    spread = points_xy - points_xy.mean(axis=0)
    try:
        hull = points_xy[ConvexHull(points_xy).vertices]
    except (QhullError, ValueError):  # fewer than 3 points, or all on one line
        if len(points_xy) < 2 or not np.any(spread):
            return 0.0
        direction = np.linalg.svd(spread, full_matrices=False)[2][0]
        return _fold(math.atan2(direction[1], direction[0]))
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.arctan2(edges[:, 1], edges[:, 0])
    c, s = np.cos(angles), np.sin(angles)
    along = hull @ np.stack([c, s])  # (H, E): hull points projected on each edge direction
    across = hull @ np.stack([-s, c])
    areas = np.ptp(along, axis=0) * np.ptp(across, axis=0)
    return _fold(float(angles[int(np.argmin(areas))]))


def fit_box(points: np.ndarray, config: BoxEstimateConfig | None = None) -> Box3D:
    """The oriented box of world points (N >= 1, 3) by footprint yaw and percentile bounds
    (steps 2 and 3 of the module docstring, no outlier filter)."""
    config = config or BoxEstimateConfig()
    if len(points) == 0:
        raise InputError("cannot fit a box to no points")
    yaw = footprint_yaw(points[:, :2])
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.column_stack(
        [points[:, 0] * c + points[:, 1] * s, -points[:, 0] * s + points[:, 1] * c, points[:, 2]]
    )
    low, high = np.percentile(local, [config.lower_percentile, config.upper_percentile], axis=0)
    size = np.maximum(high - low, config.min_extent)
    mid = (low + high) / 2.0
    center = (mid[0] * c - mid[1] * s, mid[0] * s + mid[1] * c, mid[2])
    return Box3D(
        tuple(float(v) for v in center),
        tuple(float(v) for v in size),
        yaw,  # type: ignore[arg-type]
    )


def estimate_box(points: np.ndarray, config: BoxEstimateConfig | None = None) -> Box3D | None:
    """A robust oriented box around world points (N, 3), or None if too few survive filtering."""
    config = config or BoxEstimateConfig()
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    points = largest_clusters(points[np.all(np.isfinite(points), axis=1)], config)
    return fit_box(points, config) if len(points) >= config.min_points else None
