import math
from dataclasses import replace

import numpy as np
import pytest

from heven.agent.mapping.explore import ExploreConfig, explore
from heven.core import InputError, Pose2D
from mocks.box_world import Box, BoxRobot, walls_around

RES = 0.05
# two rooms, 4 x 3 m and 5 x 3 m, joined by a 1 m door in the wall at x = 4; a table in the
# west room, a tall shelf against the east wall
TWO_ROOMS = [
    *walls_around(0.0, 0.0, 9.0, 3.0),
    Box((3.95, 0.0, 0.0), (4.05, 1.0, 2.5)),
    Box((3.95, 2.0, 0.0), (4.05, 3.0, 2.5)),
    Box((1.4, 1.1, 0.0), (2.6, 1.9, 0.75)),
    Box((8.5, 0.9, 0.0), (8.9, 2.1, 1.8)),
]


def true_free(robot: BoxRobot, width: float, depth: float) -> np.ndarray:
    """Where the robot's centre may stand, on a RES grid from (0, 0): (H, W) bool."""
    xs = (np.arange(round(width / RES)) + 0.5) * RES
    ys = (np.arange(round(depth / RES)) + 0.5) * RES
    return np.array([[not robot.collides(x, y) for x in xs] for y in ys])


class Recorder:
    def __init__(self):
        self.times = []

    def integrate(self, observation):
        self.times.append(observation.time)


def test_it_explores_two_rooms_until_no_frontier_is_left():
    robot = BoxRobot(TWO_ROOMS, Pose2D(1.0, 0.6, 0.0))
    recorder = Recorder()
    result = explore(robot, ExploreConfig(), observers=[recorder])
    assert result.stop_reason == "explored"
    free = true_free(robot, 9.0, 3.0)
    assert result.map.explored_fraction(free, np.zeros(2), RES) >= 0.95
    # the robot went through the door into the east room
    assert result.trajectory[:, 1].max() > 6.0
    assert len(result.rooms.rooms) == 2
    assert result.rooms.room_at([1.0, 2.5]) != result.rooms.room_at([6.0, 1.5])
    # every observation reached the observer, in time order
    assert len(recorder.times) == result.stats["observations"] == result.stats["frames"]
    assert recorder.times == sorted(recorder.times)
    # the trajectory starts at the start; steps and seconds add up
    assert np.allclose(result.trajectory[0, 1:], [1.0, 0.6, 0.0])
    assert result.virtual_seconds == pytest.approx(robot.clock.now())
    assert result.steps < ExploreConfig().step_budget and result.wall_seconds > 0
    travelled = np.linalg.norm(np.diff(result.trajectory[:, 1:3], axis=0), axis=1).sum()
    assert result.steps >= travelled / 0.25


def test_it_stops_when_the_step_budget_is_spent():
    robot = BoxRobot(TWO_ROOMS, Pose2D(1.0, 0.6, 0.0))
    result = explore(robot, replace(ExploreConfig(), step_budget=20.0))
    assert result.stop_reason == "budget"
    # a tick costs at most 0.05 rad / 30 degrees = 0.1 step (or 0.025 m / 0.25 m = 0.1)
    assert 20.0 <= result.steps <= 20.0 + 0.1 + 1e-9
    assert result.trajectory[:, 1].max() < 4.0  # it never reached the east room


class FlakyRobot(BoxRobot):
    """Every third frame is all NaN, every seventh pose is NaN."""

    def observe(self):
        observation = super().observe()
        if self.observations % 3 == 0:
            frame = replace(observation.frame, depth=np.full_like(observation.frame.depth, np.nan))
            observation = replace(observation, frame=frame)
        if self.observations % 7 == 0:
            observation = replace(observation, pose=Pose2D(math.nan, 0.0, 0.0))
        return observation


def test_bad_frames_are_counted_and_do_not_stop_exploration():
    room = walls_around(0.0, 0.0, 4.0, 3.0)
    robot = FlakyRobot(room, Pose2D(1.0, 1.5, 0.0))
    result = explore(robot)
    stats = result.stats
    assert stats["no_valid_depth"] > 0 and stats["bad_pose"] > 0
    assert stats["integrated"] + stats["no_valid_depth"] + stats["bad_pose"] == stats["frames"]
    assert result.map.explored_fraction(true_free(robot, 4.0, 3.0), np.zeros(2), RES) >= 0.95


def test_bad_config_is_an_input_error():
    with pytest.raises(InputError):
        ExploreConfig(observe_every=0)
    with pytest.raises(InputError):
        ExploreConfig(step_budget=0.0)


def test_a_robot_starting_in_a_narrow_niche_escapes_the_inflated_zone():
    # two rooms as TWO_ROOMS without furniture; the robot starts in a 0.62 m wide niche between
    # two boxes by the west wall: on the 5 cm grid its cell centres are 0.30 m from the boxes'
    # cells, more than the escape clearance (0.26 m), less than the planning radius (0.32 m),
    # and the niche's mouth, where planning is possible, is farther than the 0.3 m snap
    niche = [Box((0.0, 0.92, 0.0), (0.8, 1.19, 1.0)), Box((0.0, 1.81, 0.0), (0.8, 2.08, 1.0))]
    home = [*TWO_ROOMS[:6], *niche]
    free = true_free(BoxRobot(home, Pose2D(2.0, 0.5)), 9.0, 3.0)
    start = Pose2D(0.4, 1.5, 0.0)
    stranded = explore(BoxRobot(home, start), ExploreConfig(escape_radius=0.0))
    escaped = explore(BoxRobot(home, start), ExploreConfig())
    assert stranded.map.explored_fraction(free, np.zeros(2), RES) < 0.9
    assert escaped.map.explored_fraction(free, np.zeros(2), RES) >= 0.95


def test_a_door_narrower_than_the_planning_clearance_is_passed_at_the_narrow_one():
    # TWO_ROOMS without furniture, the door 0.65 m wide: its middle cells lie about 0.3 m from
    # the jambs' cells, less than the planning radius (0.32 m), more than the narrow one (0.27)
    home = [
        *walls_around(0.0, 0.0, 9.0, 3.0),
        Box((3.95, 0.0, 0.0), (4.05, 1.175, 2.5)),
        Box((3.95, 1.825, 0.0), (4.05, 3.0, 2.5)),
    ]
    start = Pose2D(1.0, 1.5, 0.0)
    free = true_free(BoxRobot(home, start), 9.0, 3.0)
    config = ExploreConfig()
    single = explore(BoxRobot(home, start), replace(config, narrow_radius=config.planning_radius))
    narrow = explore(BoxRobot(home, start), config)
    assert single.stop_reason == narrow.stop_reason == "explored"
    assert single.trajectory[:, 1].max() < 3.95  # it never went through
    assert single.map.explored_fraction(free, np.zeros(2), RES) < 0.9
    assert narrow.trajectory[:, 1].max() > 4.05
    assert narrow.map.explored_fraction(free, np.zeros(2), RES) >= 0.95


def test_narrow_radius_above_the_planning_radius_is_an_input_error():
    with pytest.raises(InputError):
        ExploreConfig(narrow_radius=0.4)
