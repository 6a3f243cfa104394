"""The runtime hooks of planners that map as they go: `Remap` hands the controller a new floor
grid (a drive under way is re-planned on it, obstacles marked after collisions are kept where
they lie), and `Arrive(timeout)` resumes the planner with `Elapsed` while a drive goes on."""

import numpy as np
import pytest
from tests.mocks.grid_robot import RESOLUTION, GridRobot, floor_grid, open_floor
from tests.mocks.script_planner import ScriptPlanner

from heven.agent.runtime.commands import CommandQueue, GoTo
from heven.agent.runtime.controller import ControlStatus, ReactiveController
from heven.agent.runtime.effects import Arrival, Arrive, Elapsed, Remap, Send
from heven.agent.runtime.threaded import ThreadedEpisode
from heven.agent.runtime.virtual import run_virtual
from heven.core import InputError, Pose2D, WallClock
from heven.core.grid import FloorGrid

WALL = (2.9, 0.0, 3.1, 3.2)  # a wall across a 6 x 4 m room, a 0.8 m gap at its north end


def test_a_new_map_replans_the_drive_under_way():
    # the first map knows no wall: the straight path crosses it; the second map has it
    blocked = open_floor(6.0, 4.0, [WALL])
    robot = GridRobot(blocked, Pose2D(1.0, 1.0, 0.0))
    ignorant = floor_grid(open_floor(6.0, 4.0))
    queue = CommandQueue()
    controller = ReactiveController(ignorant, queue)
    queue.put(GoTo(np.array([5.0, 1.0]), 0.2), 0.0)
    controller.tick(robot.pose)
    straight = controller.follower.path.copy()
    assert np.ptp(straight[:, 1]) < 0.1  # along y = 1 through the wall
    controller.set_grid(floor_grid(blocked))
    controller.tick(robot.pose)
    detour = controller.follower.path
    assert controller.status is ControlStatus.MOVING and controller.plans == 2
    assert detour[:, 1].max() > 3.2  # through the gap


def test_a_new_map_keeps_the_obstacles_marked_after_collisions_where_they_lie():
    robot = GridRobot(open_floor(6.0, 4.0), Pose2D(1.0, 1.0, 0.0))
    small = floor_grid(open_floor(4.0, 4.0))
    queue = CommandQueue()
    controller = ReactiveController(small, queue)
    queue.put(GoTo(np.array([3.0, 1.0]), 0.2), 0.0)
    controller.tick(robot.pose)
    controller._avoid(robot.pose)  # as after a blocked motion facing +x at (1, 1)
    ahead = np.array([1.2, 1.0])
    assert not controller.grid.is_free(ahead)
    # the same floor, grown by 1 m on every side (a new origin)
    grown = FloorGrid(np.pad(small.free, 20, constant_values=True), (-1.0, -1.0), RESOLUTION)
    controller.set_grid(grown)
    assert grown.is_free(ahead) and not controller.grid.is_free(ahead)
    assert controller.grid.is_free(np.array([1.2, 2.0]))
    with pytest.raises(InputError, match="resolution"):
        controller.set_grid(FloorGrid(small.free, (0.0, 0.0), 0.1))


def test_remap_reaches_the_controller_and_a_timeout_resumes_while_driving():
    blocked = open_floor(6.0, 4.0)
    robot = GridRobot(blocked, Pose2D(0.5, 0.5, 0.0))
    grid = floor_grid(blocked)
    planner = ScriptPlanner(
        robot.clock,
        [
            Remap(grid),
            Send(GoTo(np.array([5.0, 3.0]), 0.2)),
            Arrive(timeout=2.0),
            Arrive(),
        ],
    )
    record = run_virtual(robot, planner, floor_grid(open_floor(1.0, 1.0)))
    assert record.end_reason == "stop"
    (_, _, remapped), _, (_, t_elapsed, elapsed), (_, t_arrived, arrived) = planner.log
    assert remapped is None
    assert isinstance(elapsed, Elapsed) and t_elapsed == pytest.approx(2.0, abs=0.06)
    assert arrived == Arrival(True) and t_arrived > 5.0  # ~5.4 m at <= 0.5 m/s
    assert np.hypot(robot.pose.x - 5.0, robot.pose.y - 3.0) < 0.4  # on the new map's floor


def test_an_arrival_before_the_timeout_is_an_arrival():
    blocked = open_floor(6.0, 4.0)
    robot = GridRobot(blocked, Pose2D(0.5, 0.5, 0.0))
    planner = ScriptPlanner(
        robot.clock, [Send(GoTo(np.array([1.5, 0.5]), 0.2)), Arrive(timeout=30.0)]
    )
    run_virtual(robot, planner, floor_grid(blocked))
    (_, time, outcome) = planner.log[-1]
    assert outcome == Arrival(True) and time < 5.0


def test_the_wall_clock_loop_times_out_too():
    blocked = open_floor(6.0, 4.0)
    robot = GridRobot(blocked, Pose2D(0.5, 0.5, 0.0), time_source=WallClock())
    planner = ScriptPlanner(
        robot.clock, [Send(GoTo(np.array([5.0, 3.0]), 0.2)), Arrive(timeout=0.2)]
    )
    started = robot.clock.now()
    ThreadedEpisode(robot, planner, floor_grid(blocked)).run()
    (_, time, outcome) = planner.log[-1]
    assert isinstance(outcome, Elapsed) and 0.2 <= time - started < 1.5
