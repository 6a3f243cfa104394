import numpy as np
import pytest

from heven.agent.mapping.rooms import RoomConfig, mask_polygon, segment_rooms
from heven.core import InputError

RES = 0.05


def grid(width_m: float, depth_m: float) -> np.ndarray:
    return np.zeros((round(depth_m / RES), round(width_m / RES)), dtype=bool)


def fill(mask, x0, y0, x1, y1):
    mask[round(y0 / RES) : round(y1 / RES), round(x0 / RES) : round(x1 / RES)] = True


def two_rooms_with_a_door(door_width=1.0):
    """A 4 x 3 m room (x 0.1-3.95) and a 5 x 3 m one (x 4.05-9) joined by a door in the
    0.1 m wall at x = 4."""
    free = grid(9.5, 3.5)
    fill(free, 0.1, 0.1, 3.95, 2.9)
    fill(free, 4.05, 0.1, 9.0, 2.9)
    fill(free, 3.95, 1.5 - door_width / 2, 4.05, 1.5 + door_width / 2)
    return free


def test_two_rooms_split_at_the_door():
    free = two_rooms_with_a_door()
    rooms = segment_rooms(free, np.zeros(2), RES)
    assert len(rooms.rooms) == 2
    big, small = rooms.rooms  # ids by decreasing area
    assert (big.id, small.id) == (1, 2)
    assert rooms.room_at([6.0, 1.5]) == 1 and rooms.room_at([2.0, 1.5]) == 2
    assert rooms.room_at([20.0, 1.0]) == 0
    # each room holds its own floor, whole; beyond it at most the door's 2 x 20 cells
    west = np.zeros_like(free)
    fill(west, 0.1, 0.1, 3.95, 2.9)
    assert np.count_nonzero(west & ~small.mask) == 0
    assert np.count_nonzero(small.mask & ~west) <= 2 * 20
    assert small.area == pytest.approx(3.85 * 2.8, abs=0.2)
    assert np.allclose(small.centroid, [2.025, 1.5], atol=0.05)
    assert small.polygon.area == pytest.approx(small.area, rel=0.03)
    assert small.polygon.contains(small.polygon.centroid)


def test_an_opening_wider_than_a_door_does_not_split_a_room():
    # the same two halves joined by a 2 m opening: one room
    rooms = segment_rooms(two_rooms_with_a_door(door_width=2.0), np.zeros(2), RES)
    assert len(rooms.rooms) == 1


def test_an_l_shaped_room_is_one_room():
    free = grid(6.0, 6.0)
    fill(free, 0.1, 0.1, 5.9, 2.1)  # the foot: 2 m wide
    fill(free, 0.1, 2.1, 2.1, 5.9)  # the leg
    rooms = segment_rooms(free, np.zeros(2), RES)
    assert len(rooms.rooms) == 1 and rooms.rooms[0].area == pytest.approx(free.sum() * RES**2)


def test_a_small_alcove_behind_a_narrow_opening_is_merged_into_its_room():
    free = two_rooms_with_a_door()
    fill(free, 9.0, 1.2, 9.4, 1.8)  # 0.4 x 0.6 m niche off the east room
    fill(free, 1.0, 2.9, 1.8, 3.45)  # 0.8 x 0.55 m alcove through a 0.8 m gap in the west
    rooms = segment_rooms(free, np.zeros(2), RES, RoomConfig(min_room_area=1.0))
    assert len(rooms.rooms) == 2
    assert rooms.room_at([1.4, 3.2]) == rooms.room_at([2.0, 1.5])
    assert rooms.room_at([9.2, 1.5]) == rooms.room_at([6.0, 1.5])


def test_a_table_inside_a_room_makes_a_hole_in_its_polygon():
    free = grid(5.0, 5.0)
    fill(free, 0.1, 0.1, 4.9, 4.9)
    free[40:60, 40:60] = False  # a 1 x 1 m obstacle in the middle
    polygon = mask_polygon(free, np.zeros(2), RES)
    assert len(polygon.interiors) == 1
    assert polygon.area == pytest.approx(4.8**2 - 1.0, rel=0.02)


def test_an_empty_map_has_no_rooms_and_bad_input_is_an_input_error():
    assert segment_rooms(grid(2.0, 2.0), np.zeros(2), RES).rooms == ()
    with pytest.raises(InputError):
        segment_rooms(np.zeros(5, bool), np.zeros(2), RES)
    with pytest.raises(InputError):
        RoomConfig(door_width=0.0)
