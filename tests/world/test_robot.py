import math

import numpy as np
import pytest
from sim_scenes import WALL_THICKNESS, table, walled_room

from heven.core import (
    Detection,
    HevenError,
    InputError,
    Pose2D,
    Robot,
    VelocityCommand,
    motion_steps,
)
from heven.world.mjcf import SceneElement
from heven.world.robot import SimRobot, SimRobotConfig, unicycle

RADIUS = SimRobotConfig().body.radius


@pytest.fixture
def room():
    return walled_room(6.0, 4.0, furniture=[table("table", (4.5, 2.0), (1.0, 0.8, 0.75))])


def test_sim_robot_is_a_core_robot(room):
    assert isinstance(SimRobot(room, start=Pose2D(1.0, 1.0)), Robot)


def test_driving_into_a_wall_is_blocked_and_stops_a_radius_before_it(room):
    face = WALL_THICKNESS / 2.0  # the west wall's inner face, x = 0.05
    with SimRobot(room, start=Pose2D(1.0, 1.0, math.pi)) as robot:
        results = [robot.send_command(VelocityCommand(0.5, 0.0)) for _ in range(60)]
    blocked = [r.blocked for r in results]
    assert not blocked[0] and all(blocked[-10:])
    first = blocked.index(True)
    assert all(blocked[first:])  # pushing on stays blocked
    assert robot.pose.x - face >= RADIUS - 1e-4  # never closer than its radius
    assert robot.pose.x - face == pytest.approx(RADIUS, abs=1e-3)  # but right up against it
    assert all(r.distance == 0.0 for r in results[first + 1 :])
    # odometry counts only the distance actually travelled: from x = 1.0 to x = 0.30
    assert robot.odometry.path_length == pytest.approx(1.0 - (face + RADIUS), abs=1e-3)


def test_robot_never_enters_furniture_when_driving_at_it_on_an_arc(room):
    table_box = room.furniture[0].box.to_box()
    with SimRobot(room, start=Pose2D(2.5, 1.0, 0.3)) as robot:
        for _ in range(200):
            robot.send_command(VelocityCommand(0.5, 0.2))
            assert table_box.horizontal_distance_to(robot.pose.xy) >= RADIUS - 1e-4


def test_straight_and_arc_motion_integrate_the_unicycle_exactly(room):
    robot = SimRobot(room, start=Pose2D(1.0, 1.0, 0.0))
    for _ in range(10):  # 0.5 s at 0.5 m/s
        robot.send_command(VelocityCommand(0.5, 0.0))
    assert robot.pose.x == pytest.approx(1.25, abs=1e-12) and robot.pose.y == pytest.approx(1.0)
    # 1 s at 0.5 m/s and 0.5 rad/s: an arc of radius 1 turning 0.5 rad
    for _ in range(20):
        robot.send_command(VelocityCommand(0.5, 0.5))
    assert robot.pose.x == pytest.approx(1.25 + math.sin(0.5), abs=1e-9)
    assert robot.pose.y == pytest.approx(1.0 + (1.0 - math.cos(0.5)), abs=1e-9)
    assert robot.pose.yaw == pytest.approx(0.5, abs=1e-12)
    assert robot.clock.now() == pytest.approx(1.5)
    assert robot.odometry.path_length == pytest.approx(0.75)
    assert robot.odometry.rotation == pytest.approx(0.5)
    # steps accumulate tick by tick: 10 ticks of 0.025 m, then 20 ticks of 0.025 m / 0.025 rad
    per_arc_tick = motion_steps(0.025, 0.025)
    assert robot.odometry.steps == pytest.approx(10 * 0.1 + 20 * per_arc_tick)
    assert len(robot.odometry.trajectory) == 31 and robot.odometry.trajectory[0] == (
        0.0,
        1.0,
        1.0,
        0.0,
    )


def test_unicycle_matches_small_step_integration():
    pose, linear, angular, duration = Pose2D(0.3, -0.2, 2.0), 0.4, -0.9, 1.7
    x, y, yaw, dt = pose.x, pose.y, pose.yaw, duration / 100000
    for _ in range(100000):
        x, y = (
            x + linear * dt * math.cos(yaw + angular * dt / 2),
            y + linear * dt * math.sin(yaw + angular * dt / 2),
        )
        yaw += angular * dt
    end = unicycle(pose, linear, angular, duration)
    assert (end.x, end.y) == pytest.approx((x, y), abs=1e-9)


def test_commands_are_clamped_to_the_speed_limits(room):
    robot = SimRobot(room, start=Pose2D(1.0, 2.0, 0.0))
    result = robot.send_command(VelocityCommand(3.0, -5.0))
    assert result.distance == pytest.approx(0.5 / 20) and result.rotation == pytest.approx(1.0 / 20)
    assert result.time == pytest.approx(0.05)


def test_teleport_refuses_a_colliding_pose_and_restarts_odometry(room):
    robot = SimRobot(room, start=Pose2D(1.0, 1.0))
    robot.send_command(VelocityCommand(0.5, 0.0))
    with pytest.raises(InputError, match="collide"):
        robot.teleport(Pose2D(4.5, 2.0))  # inside the table
    with pytest.raises(InputError):
        robot.teleport(Pose2D(float("nan"), 1.0))
    robot.teleport(Pose2D(2.0, 3.0, 7.0))
    assert robot.pose.yaw == pytest.approx(7.0 - 2 * math.pi)
    assert robot.odometry.path_length == 0.0 and len(robot.odometry.trajectory) == 1


def test_unplaced_or_disconnected_robot_says_so(room):
    robot = SimRobot(room)
    with pytest.raises(HevenError, match="teleport"):
        robot.send_command(VelocityCommand(0.1, 0.0))
    robot.teleport(Pose2D(1.0, 1.0))
    with pytest.raises(HevenError, match="connect"):
        robot.observe()


class RecordingDetector:
    """Reports one detection covering the table's pixels, and remembers what it was given."""

    def __init__(self):
        self.calls = []

    def detect(self, frame, instances):
        self.calls.append((frame, instances))
        mask = instances.mask(SceneElement("furniture", "table"))
        return [Detection("table", 0.9, mask)] if mask.any() else []


def test_observe_passes_ground_truth_to_the_world_side_detector(room):
    detector = RecordingDetector()
    with SimRobot(room, start=Pose2D(2.0, 2.0, 0.0), detector=detector) as robot:
        assert robot.ground_truth_instances() is None
        observation = robot.observe()
    frame, instances = detector.calls[0]
    assert observation.frame is frame and robot.ground_truth_instances() is instances
    assert observation.pose == Pose2D(2.0, 2.0, 0.0) and observation.time == 0.0
    assert [d.label for d in observation.detections] == ["table"]
    assert np.isfinite(frame.depth[observation.detections[0].mask]).all()


def test_without_a_detector_observations_have_no_detections(room):
    with SimRobot(room, start=Pose2D(2.0, 2.0, 0.0)) as robot:
        observation = robot.observe()
    assert observation.detections == ()
    assert observation.frame.depth.shape == (96, 128)
