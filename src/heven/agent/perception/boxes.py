"""Overlap of oriented 3D boxes (yaw about z): footprint polygon intersection times z overlap."""

from __future__ import annotations

import shapely

from heven.core import Box3D


def _footprint(box: Box3D) -> shapely.Polygon:
    return shapely.Polygon(box.footprint())


def grown(box: Box3D, margin: float) -> Box3D:
    """`box` grown by `margin` metres on every side."""
    size = tuple(v + 2.0 * margin for v in box.size)
    return Box3D(box.center, size, box.yaw)  # type: ignore[arg-type]


def volume(box: Box3D) -> float:
    """m^3."""
    return box.size[0] * box.size[1] * box.size[2]


def intersection_volume(a: Box3D, b: Box3D) -> float:
    """Volume (m^3) common to two oriented boxes."""
    dz = min(a.top_z, b.top_z) - max(a.bottom_z, b.bottom_z)
    if dz <= 0.0:
        return 0.0
    return float(_footprint(a).intersection(_footprint(b)).area) * dz


def box_iou(a: Box3D, b: Box3D) -> float:
    """3D intersection over union, in [0, 1]."""
    inter = intersection_volume(a, b)
    union = volume(a) + volume(b) - inter
    return inter / union if union > 0.0 else 0.0


def overlap_ratio(a: Box3D, b: Box3D) -> float:
    """Intersection over the smaller volume, in [0, 1]: 1 when one box lies inside the other."""
    smaller = min(volume(a), volume(b))
    return intersection_volume(a, b) / smaller if smaller > 0.0 else 0.0
