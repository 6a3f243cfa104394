import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heven.agent.runtime.follower import FollowerConfig, FollowStatus, PathFollower
from heven.core import InputError, MotionResult, Pose2D, wrap_angle

TICK = 0.05


def drive(follower: PathFollower, pose: Pose2D, ticks: int = 2000):
    """Integrate the follower's commands as an exact unicycle; poses visited."""
    poses = [pose]
    for _ in range(ticks):
        command = follower.command(pose)
        if follower.status is not FollowStatus.FOLLOWING:
            break
        yaw = pose.yaw + command.angular * TICK / 2.0
        pose = Pose2D(
            pose.x + command.linear * TICK * math.cos(yaw),
            pose.y + command.linear * TICK * math.sin(yaw),
            wrap_angle(pose.yaw + command.angular * TICK),
        )
        poses.append(pose)
    return poses


def distance_to_path(point: np.ndarray, path: np.ndarray) -> float:
    best = math.inf
    for a, b in itertools.pairwise(path):
        t = np.clip(np.dot(point - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(a + t * (b - a) - point)))
    return best


def test_the_pure_pursuit_command_matches_the_hand_computed_arc():
    follower = PathFollower(FollowerConfig(lookahead=0.5))
    follower.set_path(np.array([[0.0, 0.3], [5.0, 0.3]]))
    command = follower.command(Pose2D(0.0, 0.0, 0.0))
    # projection (0, 0.3), look-ahead point (0.5, 0.3): error atan2(0.3, 0.5) = 0.540 rad,
    # distance 0.583 m, curvature 2 sin(0.540) / 0.583 = 1.765 /m, at full speed 0.5 m/s
    assert command.linear == pytest.approx(0.5)
    assert command.angular == pytest.approx(
        0.5 * 2 * math.sin(math.atan2(0.3, 0.5)) / math.hypot(0.3, 0.5)
    )


def test_a_sharp_arc_slows_down_to_keep_the_yaw_rate_limit():
    follower = PathFollower(FollowerConfig(lookahead=0.5, max_angular=0.5))
    follower.set_path(np.array([[0.0, 0.3], [5.0, 0.3]]))
    command = follower.command(Pose2D(0.0, 0.0, 0.0))
    curvature = 2 * math.sin(math.atan2(0.3, 0.5)) / math.hypot(0.3, 0.5)
    assert command.angular == pytest.approx(0.5)
    assert command.linear == pytest.approx(0.5 / curvature)


def test_a_path_behind_the_robot_makes_it_turn_in_place_towards_it():
    follower = PathFollower()
    follower.set_path(np.array([[0.0, 0.0], [-3.0, 0.1]]))
    command = follower.command(Pose2D(0.0, 0.0, 0.0))
    assert command.linear == 0.0
    assert command.angular == pytest.approx(1.0)  # the point is up-left behind: turn left


def test_it_follows_an_l_shaped_path_closely_and_arrives():
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 2.0]])
    config = FollowerConfig()
    follower = PathFollower(config)
    follower.set_path(path)
    poses = drive(follower, Pose2D(0.0, 0.0, 0.0))
    assert follower.arrived and follower.status is FollowStatus.ARRIVED
    final = poses[-1]
    assert math.hypot(final.x - 3.0, final.y - 2.0) <= config.goal_tolerance
    deviation = max(distance_to_path(p.xy, path) for p in poses)
    assert deviation < 0.25  # the corner is cut by less than a robot radius
    assert follower.command(final).linear == 0.0  # arrived: stop


def test_a_collision_blocks_it_until_a_new_path_is_given():
    follower = PathFollower()
    follower.set_path(np.array([[0.0, 0.0], [2.0, 0.0]]))
    pose = Pose2D(0.0, 0.0, 0.0)
    follower.command(pose)
    assert follower.report(MotionResult(pose, 0.05, blocked=False)) is FollowStatus.FOLLOWING
    assert follower.report(MotionResult(pose, 0.1, blocked=True)) is FollowStatus.BLOCKED
    assert follower.command(pose).linear == 0.0 and follower.command(pose).angular == 0.0
    follower.set_path(np.array([[0.0, 0.0], [0.0, 2.0]]))
    assert follower.status is FollowStatus.FOLLOWING


def test_a_single_waypoint_is_reached_and_bad_paths_are_input_errors():
    follower = PathFollower()
    follower.set_path(np.array([[1.0, 1.0]]))
    drive(follower, Pose2D(0.0, 0.0, 0.0))
    assert follower.arrived
    for bad in (np.zeros((0, 2)), np.zeros((3, 3)), np.array([[0.0, np.nan]])):
        with pytest.raises(InputError):
            follower.set_path(bad)
    with pytest.raises(InputError):
        FollowerConfig(min_linear=1.0, max_linear=0.5)
    assert PathFollower().command(Pose2D(0.0, 0.0)).linear == 0.0  # idle


coordinates = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    pose=st.tuples(coordinates, coordinates, st.floats(-math.pi, math.pi)),
    waypoints=st.lists(st.tuples(coordinates, coordinates), min_size=1, max_size=5),
)
def test_commands_respect_the_speed_limits(pose, waypoints):
    config = FollowerConfig()
    follower = PathFollower(config)
    follower.set_path(np.array(waypoints))
    command = follower.command(Pose2D(*pose))
    assert 0.0 <= command.linear <= config.max_linear + 1e-12
    assert abs(command.angular) <= config.max_angular + 1e-12


@pytest.mark.parametrize("tolerance", [None, 0.05, 0.02])
def test_a_path_arrives_within_its_own_tolerance_or_the_configured_one(tolerance):
    config = FollowerConfig()
    follower = PathFollower(config)
    end = np.array([3.0, 1.0])
    follower.set_path(np.array([[0.0, 0.0], [3.0, 0.0], end]), tolerance)
    last = drive(follower, Pose2D(0.0, 0.0, 0.0))[-1]
    assert follower.arrived
    allowed = config.goal_tolerance if tolerance is None else tolerance
    gap = float(np.linalg.norm(last.xy - end))
    assert gap <= allowed + 0.5 * TICK * config.max_linear  # one tick's travel beyond


def test_a_non_positive_path_tolerance_is_refused():
    with pytest.raises(InputError, match="tolerance"):
        PathFollower().set_path(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.0)
