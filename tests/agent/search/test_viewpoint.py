"""Where the robot must stand to see a point: checked against the pinhole projection."""

import math

import numpy as np
import pytest
from tests.mocks.box_world import camera_pose

from heven.agent.search.viewpoint import CameraView
from heven.core import CameraIntrinsics, Frame, Pose2D

HEIGHT, FORWARD, TILT = 1.1, 0.15, math.radians(15.0)
INTRINSICS = CameraIntrinsics.from_fov(128, 96, math.radians(90.0))


def frame_at(pose: Pose2D) -> Frame:
    """A frame of a camera HEIGHT m up, FORWARD m ahead of the robot, tilted TILT down."""
    transform = camera_pose(pose, HEIGHT, FORWARD, TILT)
    return Frame(0.0, np.zeros((96, 128), np.float32), INTRINSICS, transform)


def image_row(frame: Frame, point: np.ndarray) -> float:
    camera = np.linalg.inv(frame.world_from_camera) @ np.r_[point, 1.0]
    return INTRINSICS.fy * camera[1] / camera[2] + INTRINSICS.cy


@pytest.mark.parametrize("z", [0.0, 0.4, 1.6, 2.0])
def test_at_the_minimum_distance_the_point_sits_on_the_image_edge(z):
    pose = Pose2D(2.0, -1.0, 0.7)
    frame = frame_at(pose)
    view = CameraView.of(frame, pose)
    assert view.height == pytest.approx(HEIGHT) and view.forward == pytest.approx(FORWARD)
    distance = view.min_distance(z, margin=0.0)
    heading = np.array([math.cos(pose.yaw), math.sin(pose.yaw)])
    row = image_row(frame, np.r_[pose.xy + distance * heading, z])
    edge = 0.0 if z > HEIGHT else INTRINSICS.height - 1
    assert row == pytest.approx(edge, abs=1e-6)
    # nearer, the point leaves the image; farther, it is inside
    nearer = image_row(frame, np.r_[pose.xy + (distance - 0.05) * heading, z])
    farther = image_row(frame, np.r_[pose.xy + (distance + 0.05) * heading, z])
    assert not 0 <= nearer <= INTRINSICS.height - 1
    assert 0 <= farther <= INTRINSICS.height - 1


def test_a_margin_asks_for_more_distance_and_the_camera_height_for_none():
    pose = Pose2D(0.0, 0.0, 0.0)
    view = CameraView.of(frame_at(pose), pose)
    assert view.min_distance(1.6, 0.05) > view.min_distance(1.6, 0.0)
    assert view.min_distance(HEIGHT, 0.05) == pytest.approx(FORWARD)
    assert view.min_distance(50.0, 0.0) > 100.0  # far above: only from far away
