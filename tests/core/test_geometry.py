import math

import numpy as np
import pytest

from heven.core import Box3D, Pose2D, wrap_angle


def test_wrap_angle_maps_into_half_open_interval():
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)


def test_pose_distance_and_round_trip():
    a, b = Pose2D(0.0, 0.0, 1.0), Pose2D(3.0, 4.0)
    assert a.distance_to(b) == pytest.approx(5.0)
    assert Pose2D.from_list(a.to_list()) == a


def test_rotated_box_footprint_corners():
    box = Box3D((1.0, 2.0, 0.5), (2.0, 1.0, 1.0), math.pi / 2)
    corners = box.footprint()
    # A 2 x 1 box turned by 90 degrees spans 1 m in x and 2 m in y around its centre.
    assert corners[:, 0].min() == pytest.approx(0.5)
    assert corners[:, 0].max() == pytest.approx(1.5)
    assert corners[:, 1].min() == pytest.approx(1.0)
    assert corners[:, 1].max() == pytest.approx(3.0)


def test_box_containment_respects_yaw_and_margin():
    box = Box3D((0.0, 0.0, 0.5), (2.0, 1.0, 1.0), math.pi / 2)
    points = np.array([[0.0, 0.9, 0.5], [0.9, 0.0, 0.5], [0.0, 0.0, 1.2]])
    assert box.contains(points).tolist() == [True, False, False]
    assert not box.contains(np.array([0.0, 0.9, 0.5]), margin=0.2)[0]


def test_horizontal_distance_to_footprint():
    box = Box3D((0.0, 0.0, 0.0), (2.0, 2.0, 1.0))
    assert box.horizontal_distance_to(np.array([0.5, 0.5])) == 0.0
    assert box.horizontal_distance_to(np.array([4.0, 5.0])) == pytest.approx(5.0)
    assert box.top_z == pytest.approx(0.5) and box.bottom_z == pytest.approx(-0.5)
