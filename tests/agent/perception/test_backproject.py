"""Back-projection of masks into world points, robust box estimation and box overlap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heven.agent.perception.backproject import (
    BoxEstimateConfig,
    backproject,
    estimate_box,
    fit_box,
    footprint_yaw,
    thinned,
)
from heven.agent.perception.boxes import box_iou, intersection_volume, overlap_ratio
from heven.core import Box3D, CameraIntrinsics, InputError

# A 4 x 3 image, f = 2 px, principal point (1.5, 1).
INTRINSICS = CameraIntrinsics(width=4, height=3, fx=2.0, fy=2.0, cx=1.5, cy=1.0)


def looking_along_x(position) -> np.ndarray:
    """Camera at `position` looking along world +x: right = -y, down = -z, forward = +x."""
    transform = np.eye(4)
    transform[:3, 0], transform[:3, 1], transform[:3, 2] = (0, -1, 0), (0, 0, -1), (1, 0, 0)
    transform[:3, 3] = position
    return transform


def test_backprojection_of_a_hand_made_depth_image():
    depth = np.full((3, 4), np.nan, np.float32)
    depth[1, 3] = 2.0  # camera point ((3 - 1.5) * 2 / 2, 0, 2) = (1.5, 0, 2)
    depth[0, 0] = 4.0  # camera point ((0 - 1.5) * 4 / 2, (0 - 1) * 4 / 2, 4) = (-3, -2, 4)
    depth[2, 2] = 1.0  # masked out below
    mask = np.zeros((3, 4), bool)
    mask[1, 3] = mask[0, 0] = mask[1, 1] = True  # (1, 1) has NaN depth: dropped
    points = backproject(mask, depth, INTRINSICS, looking_along_x((1.0, 2.0, 1.5)))
    # world = t + x * right + y * down + z * forward
    expected = {(1.0 + 2.0, 2.0 - 1.5, 1.5), (1.0 + 4.0, 2.0 + 3.0, 1.5 + 2.0)}
    assert {tuple(np.round(p, 9)) for p in points} == expected


def test_backprojection_rejects_a_mask_of_another_shape():
    with pytest.raises(InputError):
        backproject(np.ones((2, 2), bool), np.ones((3, 4)), INTRINSICS, np.eye(4))


def box_points(box: Box3D, n: int, rng: np.random.Generator) -> np.ndarray:
    """`n` points uniform in `box`, (n, 3)."""
    local = (rng.random((n, 3)) - 0.5) * np.array(box.size)
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    xy = local[:, :2] @ np.array([[c, s], [-s, c]])
    return np.column_stack([xy, local[:, 2]]) + np.array(box.center)


def test_box_estimate_is_robust_to_ten_percent_outliers():
    rng = np.random.default_rng(0)
    truth = Box3D((2.0, 1.0, 0.5), (1.2, 0.6, 0.4), yaw=0.4)
    inliers = box_points(truth, 900, rng)
    outliers = rng.uniform([-1, -2, 0], [5, 4, 2.5], size=(100, 3))
    outliers = outliers[~truth.contains(outliers)]
    box = estimate_box(np.vstack([inliers, outliers]))
    assert box_iou(box, truth) > 0.85
    assert box.yaw == pytest.approx(0.4, abs=0.05)
    np.testing.assert_allclose(box.center, truth.center, atol=0.03)
    # Without the filter, the percentile bounds alone are pulled far off.
    naive = fit_box(np.vstack([inliers, outliers]))
    assert box_iou(naive, truth) < 0.5


def test_a_partial_view_gives_a_partial_box():
    rng = np.random.default_rng(1)
    truth = Box3D((0.0, 0.0, 0.5), (2.0, 1.0, 1.0))
    points = box_points(truth, 2000, rng)
    seen = points[points[:, 0] < 0.0]  # only the half at x < 0
    box = estimate_box(seen)
    assert box.center[0] == pytest.approx(-0.5, abs=0.03)
    # the 1st-99th percentile bounds of a uniform spread cover 98 % of it
    assert box.size[0] == pytest.approx(0.98, abs=0.03)
    assert intersection_volume(box, truth) == pytest.approx(0.98**3, rel=0.05)


@pytest.mark.parametrize("yaw", [0.0, 0.3, -0.7, 1.2, math.pi / 2, 2.9])
def test_yaw_comes_from_the_minimum_area_rectangle_folded_to_a_quarter_turn(yaw):
    rng = np.random.default_rng(2)
    truth = Box3D((1.0, -1.0, 0.2), (1.0, 0.4, 0.4), yaw=yaw)
    box = estimate_box(box_points(truth, 1500, rng))
    assert -math.pi / 4 <= box.yaw < math.pi / 4
    assert box_iou(box, truth) > 0.85  # the same box, whichever axis its yaw names


def test_footprint_yaw_of_collinear_and_single_points():
    assert footprint_yaw(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])) == pytest.approx(
        math.pi / 4 - math.pi / 2
    )
    assert footprint_yaw(np.array([[3.0, 4.0]])) == 0.0


def test_too_few_points_give_no_box_and_flat_points_a_minimal_thickness():
    assert estimate_box(np.zeros((1, 3))) is None
    assert estimate_box(np.full((5, 3), np.nan)) is None
    flat = np.array([[0, 0, 0.7], [0.1, 0, 0.7], [0, 0.1, 0.7], [0.1, 0.1, 0.7]], float)
    box = estimate_box(flat, BoxEstimateConfig(min_extent=0.02))
    assert box.size[2] == pytest.approx(0.02)
    assert box.center[2] == pytest.approx(0.7)


def test_box_overlap_hand_computed():
    a = Box3D((0.0, 0.0, 0.5), (1.0, 1.0, 1.0))
    b = Box3D((0.5, 0.0, 0.5), (1.0, 1.0, 1.0))
    assert intersection_volume(a, b) == pytest.approx(0.5)
    assert box_iou(a, b) == pytest.approx(0.5 / 1.5)
    small = Box3D((0.1, 0.1, 0.2), (0.2, 0.2, 0.2))
    assert overlap_ratio(a, small) == pytest.approx(1.0)
    rotated = Box3D((0.0, 0.0, 0.5), (1.0, 1.0, 1.0), yaw=math.pi / 4)
    # a unit square and itself turned 45 degrees share a regular octagon of area 2(sqrt2 - 1)
    assert intersection_volume(a, rotated) == pytest.approx(2 * (math.sqrt(2) - 1))
    above = Box3D((0.0, 0.0, 1.5), (1.0, 1.0, 1.0))
    assert box_iou(a, above) == 0.0


def test_bad_box_config_raises_input_error():
    with pytest.raises(InputError):
        BoxEstimateConfig(lower_percentile=60, upper_percentile=40)


def test_a_large_mask_is_thinned_evenly_and_a_small_one_kept():
    mask = np.zeros((40, 50), dtype=bool)
    mask[5:25, 10:40] = True  # 600 pixels
    kept = thinned(mask, 100)  # every 6th in scan order
    assert kept.sum() == 100 and not (kept & ~mask).any()
    rows, cols = np.nonzero(mask)
    assert np.array_equal(np.argwhere(kept), np.column_stack([rows[::6], cols[::6]]))
    assert thinned(mask, 600) is mask
