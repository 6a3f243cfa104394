import gymnasium
import numpy as np
import pytest
import shapely
from gymnasium.utils.env_checker import check_env

from heven.core import Pose2D
from heven.world.gym_env import ENV_ID, SearchEnv, SearchEnvConfig, register_search_env
from heven.world.robot import SimRobotConfig
from heven.world.sensor import CameraConfig

SMALL = SearchEnvConfig(robot=SimRobotConfig(camera=CameraConfig(width=32, height=24)))


def rollout(env, seed, actions):
    observation, _ = env.reset(seed=seed)
    poses = [observation["pose"]]
    for action in actions:
        observation, *_ = env.step(action)
        poses.append(observation["pose"])
    return np.array(poses)


def test_env_passes_gymnasium_env_checker(two_rooms):
    env = SearchEnv(two_rooms, SMALL)
    check_env(env, skip_render_check=True)
    env.close()


def test_same_seed_gives_the_same_start_and_trajectory(two_rooms):
    env = SearchEnv(two_rooms, SMALL)
    actions = np.random.default_rng(7).uniform(env.action_space.low, env.action_space.high, (40, 2))
    first, again = rollout(env, 3, actions), rollout(env, 3, actions)
    assert np.array_equal(first, again)
    assert not np.array_equal(first[0], rollout(env, 4, actions)[0])
    start = shapely.Point(first[0][:2])
    assert any(shapely.Polygon(room.polygon).contains(start) for room in two_rooms.rooms)


def test_observation_depth_has_no_nan_and_step_reports_blocking(two_rooms):
    env = SearchEnv(two_rooms, SMALL)
    observation, info = env.reset(options={"start": Pose2D(1.0, 0.6, np.pi)})
    assert not np.isnan(observation["depth"]).any() and info["blocked"] is False
    infos = [env.step(np.array([0.5, 0.0], dtype=np.float32))[4] for _ in range(40)]
    assert infos[-1]["blocked"] and infos[-1]["path_length"] == pytest.approx(0.7, abs=1e-3)


def test_episode_is_truncated_after_max_steps(two_rooms):
    config = SearchEnvConfig(robot=SMALL.robot, max_steps=2.0)
    env = SearchEnv(two_rooms, config)
    env.reset(options={"start": Pose2D(0.5, 0.5, 0.0)})  # 3.5 m of free floor ahead
    truncated = [env.step(np.array([0.5, 0.0], dtype=np.float32))[3] for _ in range(20)]
    # each tick is 0.025 m = 0.1 step: the 20th tick completes step 2
    assert truncated.index(True) == 19


def test_registration_is_explicit_and_make_builds_the_env(two_rooms):
    register_search_env()
    register_search_env()  # idempotent
    env = gymnasium.make(ENV_ID, scene=two_rooms, config=SMALL)
    observation, _ = env.reset(seed=0)
    assert observation["depth"].shape == (24, 32)
    env.close()
