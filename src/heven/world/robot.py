"""The simulated robot: a 0.25 m-radius base with an RGB-D camera, in a MuJoCo model of a scene.

Each `send_command` is one control tick of 1 / control_rate seconds on the robot's virtual
clock: the command is clamped to the speed limits and integrated exactly as a unicycle (an arc
of constant speed and yaw rate). The end pose is checked with MuJoCo's collision detection
(the robot's cylinder against walls and furniture). If it collides, the robot advances along
the arc only as far as is free (found by bisection: it stops at most 2^-bisection_iterations
of the tick's motion short of contact, never in it) and the result says `blocked`. Checking the end
pose suffices because one tick moves at most max_linear / control_rate (2.5 cm by default),
far less than any obstacle's thickness plus the robot's diameter, so the robot cannot jump
through a wall within a tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np
import shapely

from heven.core import (
    Detection,
    Frame,
    HevenError,
    InputError,
    MotionResult,
    Observation,
    Pose2D,
    VelocityCommand,
    VirtualClock,
    motion_steps,
    wrap_angle,
)
from heven.world.mjcf import ModelConfig, RobotBodyConfig, WorldModel, build_world_model
from heven.world.scene import Scene
from heven.world.sensor import CameraConfig, DepthCamera, InstanceImage


@dataclass(frozen=True, slots=True)
class SimRobotConfig:
    """The simulated robot (paper defaults: a quadruped walking indoors).

    max_linear: m/s; max_angular: rad/s; control_rate: Hz, ticks per virtual second;
    bisection_iterations: halvings of a blocked tick's motion to find how far is free.
    """

    body: RobotBodyConfig = field(default_factory=RobotBodyConfig)
    max_linear: float = 0.5
    max_angular: float = 1.0
    control_rate: float = 20.0
    camera: CameraConfig = field(default_factory=CameraConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    bisection_iterations: int = 10

    def __post_init__(self) -> None:
        if self.max_linear <= 0 or self.max_angular <= 0 or self.control_rate <= 0:
            raise InputError(f"robot speed limits and control rate must be positive: {self}")

    @property
    def tick(self) -> float:
        """Seconds per control tick."""
        return 1.0 / self.control_rate


class GroundTruthDetector(Protocol):
    """A world-side detector: like `core.Detector`, but it may read the frame's ground-truth
    instance image (the simulated open-vocabulary detector implements this)."""

    def detect(self, frame: Frame, instances: InstanceImage) -> list[Detection]: ...


@dataclass
class Odometry:
    """What the robot travelled since its last teleport.

    trajectory: (t, x, y, yaw) after every tick, starting with the teleport pose.
    path_length: m; rotation: rad, absolute; steps: benchmark steps (`core.motion_steps`).
    """

    trajectory: list[tuple[float, float, float, float]] = field(default_factory=list)
    path_length: float = 0.0
    rotation: float = 0.0
    steps: float = 0.0


def unicycle(pose: Pose2D, linear: float, angular: float, duration: float) -> Pose2D:
    """The pose after moving `duration` s at constant forward speed and yaw rate (exact arc)."""
    yaw_change = angular * duration
    if abs(yaw_change) < 1e-12:
        dx = linear * duration * math.cos(pose.yaw)
        dy = linear * duration * math.sin(pose.yaw)
    else:
        radius = linear / angular
        dx = radius * (math.sin(pose.yaw + yaw_change) - math.sin(pose.yaw))
        dy = -radius * (math.cos(pose.yaw + yaw_change) - math.cos(pose.yaw))
    return Pose2D(pose.x + dx, pose.y + dy, wrap_angle(pose.yaw + yaw_change))


def sample_free_pose(robot: SimRobot, rng: np.random.Generator, attempts: int = 1000) -> Pose2D:
    """A collision-free pose inside one of the scene's rooms, drawn from `rng` (room uniformly,
    then a point uniformly in its bounding box, kept if inside the room and free)."""
    rooms = [shapely.Polygon(room.polygon) for room in robot.scene.rooms]
    for _ in range(attempts):
        room = rooms[rng.integers(len(rooms))]
        x0, y0, x1, y1 = room.bounds
        x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        pose = Pose2D(x, y, float(rng.uniform(-math.pi, math.pi)))
        if room.contains(shapely.Point(x, y)) and robot.is_free(pose):
            return pose
    raise HevenError(f"no free pose found in scene {robot.scene.id!r} in {attempts} attempts")


class SimRobot:
    """`core.Robot` in a MuJoCo model of `scene`. Place it with `start` or `teleport`; use it
    as a context manager (or connect/disconnect) around `observe` and `send_command`."""

    def __init__(
        self,
        scene: Scene,
        config: SimRobotConfig | None = None,
        *,
        start: Pose2D | None = None,
        detector: GroundTruthDetector | None = None,
    ) -> None:
        self.config = config or SimRobotConfig()
        self.scene = scene
        self.detector = detector
        self.world: WorldModel = build_world_model(scene, self.config.model, robot=self.config.body)
        self._data = mujoco.MjData(self.world.model)
        self._qpos = self.world.robot_qpos_address()
        self._clock = VirtualClock()
        self._camera: DepthCamera | None = None
        self._pose: Pose2D | None = None
        self._instances: InstanceImage | None = None
        self.odometry = Odometry()
        if start is not None:
            self.teleport(start)

    # -- core.Robot -------------------------------------------------------------------------

    @property
    def pose(self) -> Pose2D:
        if self._pose is None:
            raise HevenError("the robot has not been placed: call teleport(pose) first")
        return self._pose

    @property
    def clock(self) -> VirtualClock:
        return self._clock

    def connect(self) -> None:
        if self._camera is None:
            self._camera = DepthCamera(self.world, self.config.camera)

    def disconnect(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    def __enter__(self) -> SimRobot:
        self.connect()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.disconnect()

    def observe(self) -> Observation:
        """A frame at the current pose and the detector's detections in it (none without one)."""
        if self._camera is None:
            raise HevenError("the robot is not connected: call connect() or use it in a with block")
        pose, now = self.pose, self._clock.now()
        frame, self._instances = self._camera.capture(pose, now)
        detections = self.detector.detect(frame, self._instances) if self.detector else []
        return Observation(time=now, pose=pose, frame=frame, detections=tuple(detections))

    def send_command(self, command: VelocityCommand) -> MotionResult:
        """Apply `command` (clamped to the limits) for one tick; see the module docstring."""
        start, tick = self.pose, self.config.tick
        linear = float(np.clip(command.linear, -self.config.max_linear, self.config.max_linear))
        angular = float(np.clip(command.angular, -self.config.max_angular, self.config.max_angular))
        fraction, blocked = 1.0, not self.is_free(unicycle(start, linear, angular, tick))
        if blocked:
            fraction = self._free_fraction(start, linear, angular, tick)
        end = unicycle(start, linear, angular, fraction * tick)
        distance, rotation = abs(linear) * fraction * tick, abs(angular) * fraction * tick
        self._pose = end
        now = self._clock.advance(tick)
        self._record(now, end, distance, rotation)
        return MotionResult(end, now, blocked=blocked, distance=distance, rotation=rotation)

    # -- simulation only --------------------------------------------------------------------

    def is_free(self, pose: Pose2D) -> bool:
        """Whether the robot's body at `pose` touches no wall or furniture."""
        qpos = self._data.qpos
        qpos[self._qpos : self._qpos + 3] = (pose.x, pose.y, pose.yaw)
        mujoco.mj_kinematics(self.world.model, self._data)
        mujoco.mj_collision(self.world.model, self._data)
        ncon = self._data.ncon
        return ncon == 0 or not (self._data.contact.geom[:ncon] == self.world.robot_geom).any()

    def teleport(self, pose: Pose2D) -> None:
        """Place the robot at `pose` (an episode start) and restart its odometry there."""
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
            raise InputError(f"a robot pose must be finite, got {pose}")
        if not self.is_free(pose):
            raise InputError(f"the robot would collide at ({pose.x:.2f}, {pose.y:.2f})")
        self._pose = Pose2D(pose.x, pose.y, wrap_angle(pose.yaw))
        self.odometry = Odometry(trajectory=[(self._clock.now(), *self._pose.to_list())])

    def ground_truth_instances(self) -> InstanceImage | None:
        """The instance image of the last observation (world side only), or None before one."""
        return self._instances

    def _free_fraction(self, start: Pose2D, linear: float, angular: float, tick: float) -> float:
        """The largest fraction of the tick's arc found free by bisection (0 if none is)."""
        free, blocked = 0.0, 1.0
        for _ in range(self.config.bisection_iterations):
            middle = (free + blocked) / 2.0
            if self.is_free(unicycle(start, linear, angular, middle * tick)):
                free = middle
            else:
                blocked = middle
        return free

    def _record(self, now: float, pose: Pose2D, distance: float, rotation: float) -> None:
        odometry = self.odometry
        odometry.trajectory.append((now, pose.x, pose.y, pose.yaw))
        odometry.path_length += distance
        odometry.rotation += rotation
        odometry.steps += motion_steps(distance, rotation)
