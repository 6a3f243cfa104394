import functools
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heven.core import InputError
from heven.world.navigation import NavGrid, NavGridConfig, path_length
from heven.world.scene import parse_scene

RES = 0.05


def segment_is_free(grid: NavGrid, a, b) -> bool:
    samples = np.linspace(a, b, int(np.linalg.norm(np.subtract(b, a)) / (RES / 4)) + 2)
    return bool(np.all(grid.is_free(samples)))


def test_cells_and_world_points_round_trip():
    grid = NavGrid(np.ones((10, 20), bool), origin=(-1.0, 2.0), resolution=RES)
    cells = np.array([[0, 0], [3, 7], [9, 19]])
    assert np.array_equal(grid.to_cell(grid.to_world(cells)), cells)
    # cell (row 3, col 7) has its centre at x = -1 + 7.5 * 0.05, y = 2 + 3.5 * 0.05
    assert np.allclose(grid.to_world(np.array([3, 7])), [-0.625, 2.175])
    assert grid.is_free((-0.99, 2.01)) and not grid.is_free((-1.01, 2.01))


def test_empty_room_is_free_except_a_robot_radius_from_its_border(make_room):
    grid = NavGrid.from_scene(make_room(6.0, 4.0))
    assert grid.resolution == RES
    assert grid.is_free((3.0, 2.0)) and grid.is_free((0.32, 0.32))
    assert not grid.is_free((0.2, 2.0)) and not grid.is_free((3.0, 3.8))
    # free strip is (6 - 2 * 0.25) x (4 - 2 * 0.25) within a cell on each side
    free_area = grid.free.sum() * RES**2
    assert abs(free_area - 5.5 * 3.5) < 2 * RES * (5.5 + 3.5)


def test_furniture_blocks_but_small_and_overhead_things_do_not(make_room):
    furniture = [
        {"id": "desk", "category": "desk", "box": {"center": [2, 2, 0.4], "size": [1, 1, 0.8]}},
        {
            "id": "wall-cabinet",
            "category": "cabinet",
            "box": {"center": [4.5, 2, 1.6], "size": [1, 0.4, 0.6]},
        },
    ]
    on_floor = {
        "id": "bag",
        "category": "bag",
        "box": {"center": [3.3, 1.0, 0.15], "size": [0.4, 0.2, 0.3]},
    }
    grid = NavGrid.from_scene(make_room(furniture=furniture, objects=[on_floor]))
    assert not grid.is_free((2.0, 2.0))
    assert not grid.is_free((2.0, 2.7))  # 0.2 m from the desk's edge: inside the inflation
    assert grid.is_free((2.0, 2.8))  # 0.3 m from it
    assert grid.is_free((4.5, 2.0))
    assert grid.is_free((3.3, 1.0))


def test_fmm_distance_in_an_empty_room_is_euclidean_within_two_percent(make_room):
    grid = NavGrid.from_scene(make_room(6.0, 4.0))
    goal_xy, radius = np.array([1.0, 2.0]), 0.5
    goal = grid.success_region(goal_xy, radius)
    for start in [(5.0, 2.0), (4.0, 3.2), (3.0, 0.6), (5.5, 0.5)]:
        straight = float(np.linalg.norm(np.subtract(start, goal_xy))) - radius
        geodesic = grid.geodesic_distance(start, goal)
        assert abs(geodesic - straight) <= 0.02 * straight + RES, (start, geodesic, straight)


def test_fmm_distance_around_a_wall_is_the_detour(make_room):
    # a wall from the south side up to y = 3 leaves a 1 m gap at the north of a 6 x 4 room
    wall = {"id": "split", "a": [3, 0], "b": [3, 3], "thickness": 0.1}
    grid = NavGrid.from_scene(make_room(walls=[wall]))
    goal = grid.success_region((1.0, 1.0), 0.3)
    geodesic = grid.geodesic_distance((5.0, 1.0), goal)
    # lower bound: straight to the inflated wall end (3, 3 + r) and on to the goal region, r the
    # robot radius plus the half cell diagonal the grid keeps for rasterisation
    inflation = 0.25 + RES * math.sqrt(0.5)
    via_corner = 2 * math.hypot(2.0, 2.0 + inflation) - 0.3
    assert via_corner - RES <= geodesic <= via_corner + 0.15
    assert geodesic > 4.0 - 0.3 + 1.5  # far longer than the straight line through the wall


def test_goal_region_has_zero_distance_and_a_one_point_path(make_room):
    grid = NavGrid.from_scene(make_room())
    goal = grid.success_region((3.0, 2.0), 1.0)
    assert grid.geodesic_distance((3.4, 2.3), goal) == 0.0
    path = grid.shortest_path((3.4, 2.3), goal)
    assert path.shape == (1, 2) and path_length(path) == 0.0


def test_shortest_path_is_free_taut_and_as_long_as_the_geodesic(make_room):
    wall = {"id": "split", "a": [3, 0], "b": [3, 3], "thickness": 0.1}
    grid = NavGrid.from_scene(make_room(walls=[wall]))
    goal = grid.success_region((1.0, 1.0), 0.3)
    start = (5.0, 1.0)
    path = grid.shortest_path(start, goal)
    assert np.allclose(path[0], start)
    assert goal[tuple(grid.to_cell(path[-1]))]
    assert all(segment_is_free(grid, a, b) for a, b in itertools.pairwise(path))
    assert len(path) <= 8  # a few corners around the wall end, not one point per cell
    assert abs(path_length(path) - grid.geodesic_distance(start, goal)) < 3 * RES


def test_two_rooms_connect_through_their_door(two_rooms):
    grid = NavGrid.from_scene(two_rooms)
    kitchen, living = (1.0, 2.5), (6.0, 1.5)
    assert grid.is_free(kitchen) and grid.is_free(living) and grid.is_free((4.0, 1.5))
    assert grid.reachable(kitchen, living)
    assert len(np.unique(grid.components()[grid.free])) == 1
    goal = grid.success_region((6.0, 1.5), 0.5)
    assert np.isfinite(grid.geodesic_distance(kitchen, goal))


def test_rooms_without_a_door_are_unreachable(two_rooms_data):
    two_rooms_data["doors"] = []
    two_rooms_data["walls"].append({"id": "plug", "a": [4, 1], "b": [4, 2], "thickness": 0.1})
    grid = NavGrid.from_scene(parse_scene(two_rooms_data))
    kitchen, living = (1.0, 2.5), (6.0, 1.5)
    assert not grid.reachable(kitchen, living)
    goal = grid.success_region(living, 0.5)
    field = grid.distance_field(goal)
    assert np.isinf(field[tuple(grid.to_cell(kitchen))])
    assert np.isfinite(field[tuple(grid.to_cell((8.0, 2.5)))])
    assert math.isinf(grid.geodesic_distance(kitchen, goal))
    with pytest.raises(InputError, match="no path"):
        grid.shortest_path(kitchen, goal)


def test_empty_goal_gives_an_infinite_field(make_room):
    grid = NavGrid.from_scene(make_room())
    field = grid.distance_field(np.zeros(grid.shape, bool))
    assert np.isinf(field).all()


def test_points_in_the_inflation_snap_to_the_nearest_free_cell(make_room):
    grid = NavGrid.from_scene(make_room())
    near_wall = np.array([3.0, 0.15])  # 0.15 m from the south wall: not free
    assert not grid.is_free(near_wall)
    snapped = grid.nearest_free(near_wall)
    assert grid.is_free(snapped) and abs(snapped[0] - 3.0) <= RES
    assert 0.25 < snapped[1] <= 0.25 + 2 * RES
    goal = grid.success_region((3.0, 3.0), 0.5)
    # snapped start pays its snap distance on top of the field value
    assert grid.geodesic_distance(near_wall, goal) == pytest.approx(3.0 - 0.15 - 0.5, abs=2 * RES)
    assert math.isinf(grid.geodesic_distance((3.0, -5.0), goal))  # far outside the house


def test_distance_fields_are_cached_per_goal(make_room):
    grid = NavGrid(np.ones((40, 40), bool), (0, 0), RES, NavGridConfig(cache_size=2))
    goals = [grid.success_region((x, 1.0), 0.3) for x in (0.5, 1.0, 1.5)]
    first = grid.distance_field(goals[0])
    assert grid.distance_field(goals[0].copy()) is first
    grid.distance_field(goals[1])
    grid.distance_field(goals[2])  # evicts the oldest
    assert grid.distance_field(goals[0]) is not first
    assert np.array_equal(grid.distance_field(goals[0]), first)


def test_bad_grid_parameters_raise_input_errors():
    with pytest.raises(InputError):
        NavGridConfig(resolution=0.0)
    with pytest.raises(InputError):
        NavGrid(np.ones(5, bool), (0, 0), RES)


@functools.cache
def split_room_grid() -> NavGrid:
    """A 6 m x 4 m room split by a wall from the south side up to y = 3."""
    room = {"id": "room", "type": "office", "polygon": [[0, 0], [6, 0], [6, 4], [0, 4]]}
    wall = {"id": "split", "a": [3, 0], "b": [3, 3], "thickness": 0.1}
    return NavGrid.from_scene(parse_scene({"id": "split", "rooms": [room], "walls": [wall]}))


@settings(max_examples=40, deadline=None)
@given(x=st.floats(0.1, 5.9), y=st.floats(0.1, 3.9))
def test_geodesic_is_never_shorter_than_the_straight_line(x, y):
    grid = split_room_grid()
    goal_xy = np.array([1.0, 1.0])
    goal = grid.success_region(goal_xy, 0.5)
    geodesic = grid.geodesic_distance((x, y), goal)
    straight = max(0.0, math.dist((x, y), goal_xy) - 0.5)
    assert math.isfinite(geodesic) == grid.reachable((x, y), (1.0, 1.0))
    # grid slack: the region's staircase edge and the query's own cell, half a diagonal each
    slack = math.sqrt(2) * RES
    if math.isfinite(geodesic):
        assert geodesic >= straight - slack
        if x > 3.3 and y < 2.5:  # behind the wall: the detour through the gap at y > 3
            assert (
                geodesic
                >= math.dist((x, y), (3.0, 3.25)) + math.dist((3.0, 3.25), goal_xy) - 0.5 - slack
            )
