"""End to end: the agent's frontier exploration (heven.agent) in a generated home simulated by
heven.world, scored against the world's ground-truth free space."""

import numpy as np
import pytest

from heven.agent.mapping.explore import ExploreConfig, explore
from heven.world.generation import generate_scene
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot, sample_free_pose


@pytest.mark.slow
def test_exploring_a_generated_home_covers_its_free_space():
    scene = generate_scene("multi-room", seed=0, index=0).memory_construction_view()
    truth = NavGrid.from_scene(scene)
    robot = SimRobot(scene)
    robot.teleport(sample_free_pose(robot, np.random.default_rng(0)))
    config = ExploreConfig()
    with robot:
        result = explore(robot, config)
    coverage = result.map.explored_fraction(truth.free, truth.origin, truth.resolution)
    assert coverage >= 0.95
    assert result.stop_reason == "explored" and result.steps < config.step_budget
    # the agent's own step count is the simulator's odometry
    assert result.steps == pytest.approx(robot.odometry.steps)
    assert result.stats["integrated"] == result.stats["frames"]
    # one room found per room of the scene (the generator draws 3 to 7)
    assert len(result.rooms.rooms) == len(scene.rooms)
