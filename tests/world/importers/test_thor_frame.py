import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from heven.world.importers.thor_frame import (
    box_corners,
    box_from_corners,
    box_from_pose,
    thor_point,
    thor_yaw,
    tilt_deg,
)


def _corner_set(points) -> set[tuple[float, float]]:
    return {(round(float(x), 6), round(float(y), 6)) for x, y in np.asarray(points)}


def test_point_swaps_height_and_depth():
    assert thor_point({"x": 1.0, "y": 2.0, "z": 3.0}).tolist() == [1.0, 3.0, 2.0]


def test_unity_turn_is_clockwise_so_yaw_is_negated():
    assert thor_yaw(90) == pytest.approx(-math.pi / 2)
    assert thor_yaw(-90) == pytest.approx(math.pi / 2)
    assert thor_yaw(360) == pytest.approx(0.0, abs=1e-12)


def test_asset_footprint_lands_where_unity_puts_it():
    # An asset 2 m wide (AI2-THOR x), 1 m high (y), 0.5 m deep (z), centred at x = 1, z = 3,
    # turned 90 degrees about y. Unity's turn takes local +x to world -z and local +z to
    # world +x, so the footprint spans x 0.75..1.25 and z 2..4, and the corner at local
    # (+x, +z) sits at x = 1 + 0.25, z = 3 - 1.
    box = box_from_pose({"x": 1, "y": 0.5, "z": 3}, {"x": 0, "y": 90, "z": 0}, (2.0, 0.5, 1.0))
    corners = box.footprint()  # local (-,-), (+,-), (+,+), (-,+)
    assert corners[2] == pytest.approx([1.25, 2.0])
    assert _corner_set(corners) == {(0.75, 2.0), (1.25, 2.0), (1.25, 4.0), (0.75, 4.0)}
    assert (box.bottom_z, box.top_z) == pytest.approx((0.0, 1.0))


def test_tilt_is_the_angle_of_the_up_axis():
    assert tilt_deg({"x": 90, "y": 0, "z": 0}) == pytest.approx(90)
    assert tilt_deg({"x": 0, "y": 45, "z": 0}) == pytest.approx(0)
    # Upside down twice over is upright again: (180, y, 180) is a plain turn about y.
    assert tilt_deg({"x": 180, "y": 30, "z": 180}) == pytest.approx(0, abs=1e-6)
    assert tilt_deg({"x": 359.9, "y": 0, "z": 0}) == pytest.approx(0.1, abs=1e-6)


def test_a_book_stood_on_its_edge_gets_an_upright_box_of_its_standing_size():
    # A book 0.2 wide, 0.3 deep, 0.02 thick turned 90 degrees about x stands 0.3 m tall.
    corners = box_corners({"x": 0, "y": 1, "z": 0}, {"x": 90, "y": 0, "z": 0}, (0.2, 0.3, 0.02))
    box = box_from_corners(corners)
    assert sorted(box.size) == pytest.approx(sorted((0.2, 0.02, 0.3)))
    assert box.size[2] == pytest.approx(0.3)
    assert box.center == pytest.approx((0.0, 0.0, 1.0))


@given(
    yaw_deg=st.floats(-720, 720),
    x=st.floats(-10, 10),
    z=st.floats(-10, 10),
    size=st.tuples(*[st.floats(0.05, 3.0)] * 3),
)
def test_corner_route_and_pose_route_give_the_same_footprint(yaw_deg, x, z, size):
    position, rotation = {"x": x, "y": 1.0, "z": z}, {"x": 0.0, "y": yaw_deg, "z": 0.0}
    by_pose = box_from_pose(position, rotation, size)
    by_corners = box_from_corners(box_corners(position, rotation, size))
    assert by_corners.footprint_area == pytest.approx(by_pose.footprint_area, rel=1e-6)
    for corner in by_pose.footprint():
        assert by_corners.horizontal_distance_to(corner) < 1e-6
    assert (by_corners.bottom_z, by_corners.top_z) == pytest.approx(
        (by_pose.bottom_z, by_pose.top_z)
    )
