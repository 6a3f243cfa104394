"""FloorGrid with a speed map: the quickest path keeps to fast cells where it can; lengths
and geodesic distances stay what they are."""

import itertools

import numpy as np
import pytest
from scipy import ndimage

from heven.core import InputError
from heven.core.grid import FloorGrid, path_length

RES = 0.05


def corner_grid(speed_margin: float | None) -> FloorGrid:
    """A 4 m x 4 m floor with a 2 m x 2 m block in its lower-left quarter: a path from the
    lower right to the upper left turns round the block's corner at (2, 2)."""
    free = np.ones((80, 80), dtype=bool)
    free[:40, :40] = False
    free[[0, -1], :] = free[:, [0, -1]] = False
    speed = None
    if speed_margin is not None:
        inward = ndimage.distance_transform_edt(free) * RES
        speed = np.where(inward > speed_margin, 1.0, 0.2)
    return FloorGrid(free, (0.0, 0.0), RES, speed=speed)


def clearance_along(path: np.ndarray, grid: FloorGrid) -> float:
    """m: the least distance from the path's points (sampled every cm) to a non-free cell."""
    inward = ndimage.distance_transform_edt(grid.free) * RES
    points = np.vstack([np.linspace(a, b, 200) for a, b in itertools.pairwise(path)])
    cells = grid.to_cell(points)
    return float(inward[cells[:, 0], cells[:, 1]].min())


def test_the_quickest_path_rounds_a_corner_at_the_margin_the_shortest_hugs_it():
    start, goal_xy = np.array([3.5, 0.5]), np.array([0.5, 3.5])
    plain, careful = corner_grid(None), corner_grid(0.2)
    goal = plain.success_region(goal_xy, 0.2)
    hugging = plain.shortest_path(start, goal)
    keeping = careful.shortest_path(start, goal)
    assert clearance_along(hugging, plain) < 0.1
    assert clearance_along(keeping, careful) >= 0.2 - RES
    # a little longer, and lengths are still lengths: the geodesic does not see the speed
    assert path_length(hugging) < path_length(keeping) < 1.1 * path_length(hugging)
    assert careful.geodesic_distance(start, goal) == pytest.approx(
        plain.geodesic_distance(start, goal)
    )


def test_where_only_slow_cells_lead_on_the_path_takes_them():
    free = np.ones((40, 80), dtype=bool)
    free[:, 38:42] = False
    free[19:21, 38:42] = True  # a 10 cm gap: all of it within any margin
    inward = ndimage.distance_transform_edt(free) * RES
    grid = FloorGrid(free, (0.0, 0.0), RES, speed=np.where(inward > 0.2, 1.0, 0.2))
    path = grid.shortest_path(np.array([0.5, 1.0]), grid.success_region(np.array([3.5, 1.0]), 0.2))
    assert path[-1][0] > 3.0


def test_a_speed_map_must_fit_the_grid_and_be_positive_on_the_free_cells():
    free = np.ones((4, 4), dtype=bool)
    with pytest.raises(InputError, match="speed"):
        FloorGrid(free, (0.0, 0.0), RES, speed=np.zeros((4, 4)))
    with pytest.raises(InputError, match="speed"):
        FloorGrid(free, (0.0, 0.0), RES, speed=np.ones((3, 4)))
