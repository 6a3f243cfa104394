import numpy as np
import pytest

from heven.agent.mapping.frontiers import (
    FrontierConfig,
    find_frontiers,
    frontier_mask,
    select_frontier,
)
from heven.core import InputError
from heven.core.grid import FloorGrid

RES = 0.1


def corridor(length_cells=60, width_cells=10, known_until=40):
    """A corridor (rows 0..width) known up to column `known_until`, unknown beyond."""
    free = np.zeros((width_cells, length_cells), dtype=bool)
    known = np.zeros_like(free)
    free[:, :known_until] = True
    known[:, :known_until] = True
    return free, known


def test_frontier_cells_are_free_cells_next_to_unknown():
    free, known = corridor()
    mask = frontier_mask(free, known)
    expected = np.zeros_like(free)
    expected[:, 39] = True  # the last known column touches the unknown
    # the grid's edge counts as unknown: the border rows and column 0 are frontier too
    expected[0, :40] = expected[-1, :40] = expected[:, 0] = True
    assert np.array_equal(mask, expected)


def test_the_goal_is_reachable_and_its_distance_geodesic():
    free, known = corridor()
    known = np.pad(known, 1, constant_values=True)  # walls all round, known
    free = np.pad(free, 1)
    grid = FloorGrid(free, (0.0, 0.0), RES)
    start = np.array([0.55, 0.55])  # cell (5, 5)
    config = FrontierConfig(goal_reach=0.0, min_cells=3)
    (frontier,) = find_frontiers(free, known, grid, start, config)
    assert grid.is_free(frontier.goal)
    # goal_reach 0: the goal is a frontier cell, the one nearest the robot: (5, 40)
    assert np.allclose(frontier.goal, [4.05, 0.55])
    assert frontier.distance == pytest.approx(3.5, rel=0.03)
    assert frontier.size == 10 and frontier.cost == frontier.distance


def two_rooms():
    """Known free floor 0..8 m x 0..2 m, walls around; unknown pockets at both ends: a small
    one 2 m from the robot and a big one 6 m away."""
    free = np.zeros((22, 82), dtype=bool)
    free[1:21, 1:81] = True
    known = np.ones_like(free)
    known[8:13, 0:2] = False  # west pocket (on the wall)
    known[1:21, 78:82] = False  # east end
    free &= known
    return free, known


def test_the_nearest_frontier_is_selected_and_a_blacklisted_one_skipped():
    free, known = two_rooms()
    grid = FloorGrid(free, (0.0, 0.0), RES)
    robot = np.array([2.05, 1.05])
    config = FrontierConfig(min_cells=3, goal_reach=0.3)
    frontiers = find_frontiers(free, known, grid, robot, config)
    nearest = select_frontier(frontiers, [], config)
    assert nearest.goal[0] < 1.0  # the west pocket, about 1.8 m away
    assert frontiers == sorted(frontiers, key=lambda f: f.distance)
    second = select_frontier(frontiers, [nearest.goal], config)
    assert second.goal[0] > 7.0
    assert select_frontier(frontiers, [f.goal for f in frontiers], config) is None


def test_information_gain_prefers_the_big_unknown_beyond_the_small_pocket():
    free, known = two_rooms()
    grid = FloorGrid(free, (0.0, 0.0), RES)
    robot = np.array([2.05, 1.05])
    gain = FrontierConfig(min_cells=3, goal_reach=0.3, strategy="gain", gain_weight=20.0)
    frontiers = find_frontiers(free, known, grid, robot, gain)
    west = min(frontiers, key=lambda f: f.goal[0])
    east = max(frontiers, key=lambda f: f.gain)
    # the west pocket has 5 x 2 unknown cells (0.1 m²), the east end 4 x 20 (0.8 m²), all
    # within 3 m of a goal on its middle tile: costs 1.8 - 20 * 0.1 = -0.2 for the west pocket,
    # about 5.6 - 20 * 0.8 = -10.4 for the east end
    assert west.gain == pytest.approx(0.1, abs=0.02)
    assert east.gain == pytest.approx(0.8, abs=0.05)
    assert select_frontier(frontiers, [], gain).goal[0] > 7.0
    nearest = FrontierConfig(min_cells=3, goal_reach=0.3)
    assert (
        select_frontier(find_frontiers(free, known, grid, robot, nearest), [], nearest).goal[0]
        < 1.0
    )


def test_small_clusters_and_unreachable_frontiers_are_dropped():
    free, known = two_rooms()
    # wall off the east end: its frontier is no longer reachable from the west
    free[:, 60] = False
    known[:, 60] = True
    grid = FloorGrid(free, (0.0, 0.0), RES)
    robot = np.array([2.05, 1.05])
    frontiers = find_frontiers(free, known, grid, robot, FrontierConfig(min_cells=3))
    assert frontiers and all(f.goal[0] < 2.0 for f in frontiers)
    # the west pocket (rows 8..12, columns 0..1) touches 9 free cells: column 2, rows 7..13,
    # and column 1, rows 7 and 13; with min_cells 10 it goes
    assert find_frontiers(free, known, grid, robot, FrontierConfig(min_cells=9))[0].size == 9
    assert find_frontiers(free, known, grid, robot, FrontierConfig(min_cells=10)) == []


def test_a_long_frontier_is_cut_into_tile_sized_pieces():
    free, known = two_rooms()  # the east frontier is column 77, 2 m long
    grid = FloorGrid(free, (0.0, 0.0), RES)
    robot = np.array([2.05, 1.05])
    config = FrontierConfig(min_cells=1, segment_length=0.5, goal_reach=0.3)
    east = [f for f in find_frontiers(free, known, grid, robot, config) if f.goal[0] > 7.0]
    assert len(east) == 5  # rows 1..20 cut at 5-cell tiles: 1-4, 5-9, 10-14, 15-19, 20
    assert sum(f.size for f in east) == 20
    for f in east:
        assert np.ptp(f.cells[:, 0]) < 5


def test_bad_inputs_are_input_errors():
    free, known = two_rooms()
    grid = FloorGrid(free, (0.0, 0.0), RES)
    with pytest.raises(InputError):
        find_frontiers(free[:5], known[:5], grid, np.zeros(2))
    with pytest.raises(InputError):
        FrontierConfig(strategy="random")
