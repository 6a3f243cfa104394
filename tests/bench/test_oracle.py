"""The oracle drives the real MuJoCo robot through the door of the two-room fixture."""

import numpy as np
import pytest

from heven.bench.metrics import score_episode
from heven.bench.oracle import OracleConfig, drive_to_region, plan_route
from heven.core import InputError, Pose2D
from heven.core.grid import path_length
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot
from heven.world.scene import parse_scene

TABLE_XY = np.array([2.0, 1.5])


@pytest.fixture
def drive(two_rooms):
    """From the living room's east side to the black wallet's kitchen twin, the brown wallet on
    the kitchen table: the robot must pass the 1 m door at (4, 1.5)."""
    start = Pose2D(7.5, 0.6, np.pi)
    with SimRobot(two_rooms, start=start) as robot:
        cfg = OracleConfig()
        plan, goal = plan_route(two_rooms, robot.config.body.radius, start.xy, TABLE_XY, cfg)
        planned = path_length(plan.shortest_path(start.xy, goal))
        return drive_to_region(robot, plan, goal, cfg), robot, planned


def test_oracle_reaches_the_target_through_the_door(drive, two_rooms):
    result, robot, _ = drive
    assert result.end_reason == "stop" and result.replans == 0
    end = result.trajectory[-1, :2]
    assert np.hypot(*(end - [2.0, 1.5])) <= 0.8 + 0.15 + 0.05  # goal radius + arrival tolerance
    assert result.trajectory[:, 0].min() < 4.0 < result.trajectory[:, 0].max()
    assert result.frames >= 1 and result.moving_seconds == pytest.approx(robot.clock.now())


def test_oracle_episode_scores_as_a_success_near_the_shortest_path(drive, two_rooms):
    result, _, planned = drive
    grid = NavGrid.from_scene(two_rooms)
    target = two_rooms.object_by_id("wallet-brown")
    scored = score_episode(grid, target, [], result.trajectory, result.end_reason)
    assert scored.success and not scored.category_error and scored.d2g == 0.0
    # the follower tracks the planned path (cutting its corners a little) ...
    assert abs(scored.path_length - planned) < 0.3
    # ... which is longer than the geodesic l: it keeps a safety margin from obstacles and
    # aims 0.2 m inside the success radius, here beside a table that fills most of the region
    assert scored.shortest_path < scored.path_length
    assert scored.spl > 0.75


def test_oracle_stops_at_the_step_limit(two_rooms):
    with SimRobot(two_rooms, start=Pose2D(7.5, 0.6, np.pi)) as robot:
        cfg = OracleConfig(step_limit=5)
        plan, goal = plan_route(two_rooms, robot.config.body.radius, robot.pose.xy, TABLE_XY, cfg)
        result = drive_to_region(robot, plan, goal, cfg)
    assert result.end_reason == "step_limit"
    assert robot.odometry.steps == pytest.approx(5, abs=0.25)


def test_the_route_gives_up_the_margin_before_the_goal_depth(two_rooms_data):
    """A 0.7 m door: passable by the 0.5 m robot with the grid's clearance, not with the
    0.1 m safety margin on each side, so the route keeps the deep goal through the door's
    slow cells."""
    walls = {wall["id"]: wall for wall in two_rooms_data["walls"]}
    walls["inner-south"]["b"] = [4, 1.5 - 0.35]
    walls["inner-north"]["a"] = [4, 1.5 + 0.35]
    two_rooms_data["doors"][0]["width"] = 0.7
    scene = parse_scene(two_rooms_data)
    start = np.array([7.5, 0.6])
    grid, goal = plan_route(scene, 0.25, start, TABLE_XY)
    assert np.array_equal(grid.free, NavGrid.from_scene(scene, robot_radius=0.25).free)
    assert np.array_equal(goal, grid.success_region(TABLE_XY, OracleConfig().goal_radius))
    path = grid.shortest_path(start, goal)
    assert path_length(path) < 20.0  # through the door, at the slow speed
    with pytest.raises(InputError, match="no way"):
        plan_route(scene, 0.45, start, TABLE_XY)
