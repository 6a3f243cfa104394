"""The reactive controller's obstacle marks: they route around what blocked the robot, and
are forgotten when they would cut the robot off from its goal."""

import numpy as np
from tests.mocks.grid_robot import floor_grid, open_floor

from heven.agent.runtime.commands import CommandQueue, GoTo
from heven.agent.runtime.controller import ControlStatus, ReactiveController, approach_region
from heven.core import MotionResult, Pose2D

# A 6 m x 4 m floor with a 0.9 m wide corridor along y = 2 (free centres 0.5 m wide).
CORRIDOR = open_floor(6.0, 4.0, [(0.0, 0.0, 6.0, 1.55), (0.0, 2.45, 6.0, 4.0)])


def blocked_facing(controller: ReactiveController, pose: Pose2D) -> None:
    controller.tick(pose)
    controller.report(MotionResult(pose, 0.0, True, 0.0, 0.0))
    controller.tick(pose)  # takes in the collision: marks the cells ahead and re-plans


def test_marks_that_cut_the_robot_off_are_forgotten():
    queue = CommandQueue()
    controller = ReactiveController(floor_grid(CORRIDOR), queue)
    queue.put(GoTo(np.array([5.5, 2.0]), 0.3), 0.0)
    blocked_facing(controller, Pose2D(3.0, 2.0, 0.0))  # the mark ahead fills the corridor
    assert controller.status is ControlStatus.MOVING
    assert not controller._marked.any()  # forgotten: the plan is made on the map itself
    assert controller.follower.path[-1][0] > 5.0
    assert controller.replans == 1  # still counted: a real blockage ends as unreachable


def test_marks_route_around_what_blocked_the_robot_where_there_is_room():
    queue = CommandQueue()
    controller = ReactiveController(floor_grid(open_floor(6.0, 4.0)), queue)
    queue.put(GoTo(np.array([5.5, 2.0]), 0.3), 0.0)
    blocked_facing(controller, Pose2D(3.0, 2.0, 0.0))
    assert controller.status is ControlStatus.MOVING and controller._marked.any()
    path = controller.follower.path  # from the robot (inside the mark) out and around it
    ahead = np.array([3.2, 2.0])
    onwards = path[np.linalg.norm(path - [3.0, 2.0], axis=1) > 0.5]
    assert len(onwards) and min(np.linalg.norm(onwards - ahead, axis=1)) > 0.25


def test_the_approach_to_a_point_by_a_pocket_is_the_floor_the_robot_can_reach():
    # A sofa (y 2.0-2.6) with a walled-in pocket behind it (y > 2.6, between x 1.9 and 4.1).
    walls = [(2.0, 2.0, 4.0, 2.6), (1.8, 2.6, 1.9, 4.0), (4.1, 2.6, 4.2, 4.0)]
    grid = floor_grid(open_floor(6.0, 4.0, walls))
    point, start = np.array([3.0, 2.5]), np.array([3.0, 1.0])
    anywhere = approach_region(grid, point, 0.3)
    reachable = approach_region(grid, point, 0.3, start)
    centre_y = grid.origin[1] + (np.indices(grid.shape)[0] + 0.5) * grid.resolution
    assert anywhere.any() and (centre_y[anywhere] > 2.6).all()  # only the pocket is nearest
    assert reachable.any() and (centre_y[reachable] < 2.0).all()  # the sofa's front instead
    labels = grid.components()
    row, col = grid.to_cell(start)
    assert (labels[reachable] == labels[row, col]).all()
    # floor more than APPROACH_SLACK beyond the nearest does not stand in for it
    far = approach_region(grid, np.array([3.0, 3.6]), 0.3, start)
    assert not far.any()


def test_a_blocked_motion_is_followed_by_a_reverse_then_a_plan_from_where_it_ends():
    queue = CommandQueue()
    controller = ReactiveController(floor_grid(open_floor(6.0, 4.0)), queue)
    cfg = controller.config
    queue.put(GoTo(np.array([5.5, 2.0]), 0.3), 0.0)
    pose = Pose2D(3.0, 2.0, 0.0)
    controller.tick(pose)
    controller.report(MotionResult(pose, 0.0, True, 0.0, 0.0))
    reverse = []
    for _ in range(cfg.backoff_ticks + 2):
        command = controller.tick(pose)
        if command.linear >= 0:
            break
        reverse.append(command.linear)
        pose = Pose2D(pose.x + command.linear / cfg.rate, pose.y, pose.yaw)  # backs west
        controller.report(MotionResult(pose, 0.0, False, 0.0, 0.0))
    assert reverse == [-cfg.backoff_speed] * (cfg.backoff_ticks - 1)
    assert controller.status is ControlStatus.MOVING
    assert np.allclose(controller.follower.path[0], [pose.x, pose.y], atol=0.05)  # re-planned


def test_a_robot_wedged_both_ways_stops_reversing_at_once():
    queue = CommandQueue()
    controller = ReactiveController(floor_grid(open_floor(6.0, 4.0)), queue)
    queue.put(GoTo(np.array([5.5, 2.0]), 0.3), 0.0)
    pose = Pose2D(3.0, 2.0, 0.0)
    controller.tick(pose)
    controller.report(MotionResult(pose, 0.0, True, 0.0, 0.0))
    assert controller.tick(pose).linear < 0  # the reverse starts
    controller.report(MotionResult(pose, 0.0, True, 0.0, 0.0))  # and is blocked too
    assert controller.tick(pose).linear == 0.0  # no more reverse: it re-plans
    assert controller.tick(pose).linear >= 0.0  # and follows the new path
    assert controller.status is ControlStatus.MOVING
