"""A `gymnasium.Env` over `SimRobot`: the robot's sensorimotor loop as a standard RL interface.

action: Box (2,) float32, [linear m/s, angular rad/s] within the robot's limits; one `step` is
one control tick. observation: Dict with "depth" (H, W) float32 metres (0 where the camera
measured nothing) and "pose" (3,) float32 (x, y, yaw). The env carries no task: reward is 0,
an episode never terminates and is truncated after `max_steps` benchmark steps (DESIGN.md);
a search task wraps it with its own reward and STOP.

Construct it directly, `SearchEnv(scene)`, or call `register_search_env()` once and then
`gymnasium.make("heven/Search-v0", scene=scene)`; importing heven registers nothing.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from heven.core import VelocityCommand
from heven.world.mjcf import scene_extent
from heven.world.robot import SimRobot, SimRobotConfig, sample_free_pose
from heven.world.scene import Scene, load_scene

ENV_ID = "heven/Search-v0"
_STEP_TOLERANCE = 1e-9  # steps are summed tick by tick in floating point
POSE_MARGIN = 1.0  # m: the pose space extends this far past the scene's extent


@dataclass(frozen=True, slots=True)
class SearchEnvConfig:
    """max_steps: benchmark steps before truncation; start_attempts: random poses tried by
    `reset` to find a free start."""

    robot: SimRobotConfig = field(default_factory=SimRobotConfig)
    max_steps: float = 500.0
    start_attempts: int = 1000


class SearchEnv(gym.Env):
    """See the module docstring. `reset(options={"start": Pose2D})` starts at a given pose."""

    metadata = {"render_modes": []}  # noqa: RUF012 (gymnasium's class attribute)

    def __init__(self, scene: Scene | str | os.PathLike, config: SearchEnvConfig | None = None):
        self.config = config or SearchEnvConfig()
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self.robot = SimRobot(self.scene, self.config.robot)
        self.robot.connect()
        robot, camera = self.config.robot, self.config.robot.camera
        limits = np.array([robot.max_linear, robot.max_angular], dtype=np.float32)
        self.action_space = spaces.Box(-limits, limits, dtype=np.float32)
        low, high = scene_extent(self.scene)
        pose_low = np.array([*(low - POSE_MARGIN), -math.pi], dtype=np.float32)
        pose_high = np.array([*(high + POSE_MARGIN), math.pi], dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "depth": spaces.Box(
                    0.0, camera.max_depth, (camera.height, camera.width), dtype=np.float32
                ),
                "pose": spaces.Box(pose_low, pose_high, dtype=np.float32),
            }
        )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = (options or {}).get("start")
        if start is None:
            start = sample_free_pose(self.robot, self.np_random, self.config.start_attempts)
        self.robot.teleport(start)
        return self._observation(), self._info(blocked=False)

    def step(self, action):
        linear, angular = np.asarray(action, dtype=np.float64)
        result = self.robot.send_command(VelocityCommand(float(linear), float(angular)))
        truncated = self.robot.odometry.steps >= self.config.max_steps - _STEP_TOLERANCE
        return self._observation(), 0.0, False, truncated, self._info(result.blocked)

    def close(self) -> None:
        self.robot.disconnect()

    def _observation(self) -> dict[str, np.ndarray]:
        observation = self.robot.observe()
        return {
            "depth": np.nan_to_num(observation.frame.depth, nan=0.0),
            "pose": np.array(observation.pose.to_list(), dtype=np.float32),
        }

    def _info(self, blocked: bool) -> dict:
        odometry = self.robot.odometry
        return {"blocked": blocked, "steps": odometry.steps, "path_length": odometry.path_length}


def register_search_env() -> None:
    """Register `SearchEnv` as "heven/Search-v0" with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="heven.world.gym_env:SearchEnv")
