"""The oracle: the benchmark's upper bound. It knows the target (ground truth) and drives the
shortest path into the target's success region with the same path follower and robot as every
other method, then calls STOP."""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from heven.agent.runtime.follower import CLOSE_QUARTERS, FollowerConfig, FollowStatus, PathFollower
from heven.core import InputError, Robot, VelocityCommand, motion_steps
from heven.core.grid import FloorGrid
from heven.world.navigation import NavGrid
from heven.world.scene import Scene

log = logging.getLogger(__name__)


# Close-quarters driving that stops within 5 cm of the path's end, well inside the goal region.
ORACLE_FOLLOWER = dataclasses.replace(CLOSE_QUARTERS, goal_tolerance=0.05)
# After a blocked motion: a short look-ahead and turning in place from 10 degrees, so that the
# follower keeps to the path round the corner it cut instead of cutting it again.
CAREFUL_FOLLOWER = dataclasses.replace(ORACLE_FOLLOWER, lookahead=0.15, turn_in_place=0.17)


@dataclass(frozen=True)
class OracleConfig:
    """step_limit: benchmark steps after which the drive ends unfinished. observe_every: take a
    camera frame every this many steps of motion (sensing cost, as an agent would pay it).
    max_replans: new shortest paths allowed after the robot reports a blocked motion, each after
    reversing `backoff_ticks` ticks at `backoff_speed` m/s (or until that is blocked too) and
    followed with `careful_follower`.
    safety_margin: m, paths keep this much more than the robot's radius from obstacles, so
    that the follower's corner cutting and contact tolerances never touch one, where there is
    room: cells within the margin count as `margin_speed` times slower, so that a path goes
    through them only where no roomier way exists. goal_radius: m,
    the oracle drives to floor within this distance of the target, inside the 1.0 m success
    radius by more than the follower's arrival tolerance. (`plan_route` gives both up where
    they leave no way.)"""

    step_limit: float = 500.0
    safety_margin: float = 0.1
    margin_speed: float = 0.2
    goal_radius: float = 0.8
    observe_every: float = 1.0
    max_replans: int = 20
    follower: FollowerConfig = ORACLE_FOLLOWER
    careful_follower: FollowerConfig = CAREFUL_FOLLOWER
    backoff_ticks: int = 8
    backoff_speed: float = 0.2


@dataclass
class Drive:
    """What a drive did: poses (T, 3) [x, y, yaw] after every tick from the start, how it
    ended ("stop" or "step_limit"), virtual seconds spent moving, and frames taken."""

    trajectory: np.ndarray
    end_reason: str
    moving_seconds: float
    frames: int
    replans: int


def plan_route(
    scene: Scene,
    robot_radius: float,
    start_xy: np.ndarray,
    target_xy: np.ndarray,
    config: OracleConfig | None = None,
    success_radius: float = 1.0,
) -> tuple[FloorGrid, np.ndarray]:
    """The ground-truth grid the oracle drives on and its goal region (H, W) bool. The grid is
    the robot's free space whose cells nearer an obstacle than `safety_margin` beyond the
    robot's radius are slow (`margin_speed`): paths keep that margin wherever they can (the
    middle of a doorway, not its jamb: the follower cuts corners) and give it up only where
    there is no other way. The goal is the floor within `goal_radius` of the target, else
    within the success radius less twice the follower's arrival tolerance, else on it.
    InputError if no goal can be reached."""
    cfg = config or OracleConfig()
    plain = NavGrid.from_scene(scene, robot_radius=robot_radius)
    inward = ndimage.distance_transform_edt(plain.free) * plain.resolution  # m into the free
    speed = np.where(inward > cfg.safety_margin, 1.0, cfg.margin_speed)
    grid = FloorGrid(plain.free, plain.origin, plain.resolution, plain.snap_distance, speed=speed)
    inside = success_radius - 2.0 * cfg.follower.goal_tolerance
    for radius in (cfg.goal_radius, inside, success_radius):
        goal = grid.success_region(target_xy, radius)
        if math.isfinite(grid.geodesic_distance(start_xy, goal)):
            return grid, goal
    x, y = (float(v) for v in start_xy)
    raise InputError(f"the oracle finds no way from ({x:.2f}, {y:.2f}) to the target")


def drive_to_region(
    robot: Robot, grid: FloorGrid, goal: np.ndarray, config: OracleConfig | None = None
) -> Drive:
    """Drive `robot` along shortest paths on `grid` into the (H, W) bool `goal` region, then
    STOP. Replans from the current pose whenever a motion is blocked."""
    cfg = config or OracleConfig()
    follower = PathFollower(cfg.follower)
    start_time = robot.clock.now()
    pose = robot.pose
    poses = [pose.to_list()]
    steps = since_frame = 0.0
    frames = replans = 0
    end_reason = "stop"
    follower.set_path(grid.shortest_path(pose.xy, goal))
    while not follower.arrived:
        if steps >= cfg.step_limit:
            end_reason = "step_limit"
            break
        if follower.status is FollowStatus.BLOCKED:
            if replans >= cfg.max_replans:
                log.warning("oracle gave up after %d replans", replans)
                end_reason = "step_limit"
                break
            replans += 1
            for _ in range(cfg.backoff_ticks):
                result = robot.send_command(VelocityCommand(-cfg.backoff_speed, 0.0))
                steps += motion_steps(result.distance, result.rotation)
                poses.append(result.pose.to_list())
                if result.blocked:
                    break
            follower = PathFollower(cfg.careful_follower)
            follower.set_path(grid.shortest_path(robot.pose.xy, goal))
        result = robot.send_command(follower.command(robot.pose))
        follower.report(result)
        moved = motion_steps(result.distance, result.rotation)
        steps, since_frame = steps + moved, since_frame + moved
        if since_frame >= cfg.observe_every:
            robot.observe()
            frames, since_frame = frames + 1, 0.0
        poses.append(result.pose.to_list())
    return Drive(np.array(poses), end_reason, robot.clock.now() - start_time, frames, replans)
