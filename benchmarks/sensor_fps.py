"""Speed of the simulated world: depth frames per second, collision-checked robot ticks per
second, object settling, and what sensing costs a 500-step episode.

On each of a few generated multi-room homes (a hand-made 3 x 3-room home if the generator is
not importable), the robot starts at a seeded free pose and wanders: full speed ahead on a
gently varying curve, turning in place while blocked. Frames are taken along that walk, so
the views are those of a moving robot (walls near and far, furniture, open doors).

Each camera backend (`CameraConfig.backend`: "numba" when numba imports, and "mujoco") casts
the same frames, from the poses of one walk; a backend's first frame (numba compiles or loads
its kernel then) is timed apart as first_frame_s and left out of frames/s.

Episode cost: a step is 0.25 m (DESIGN.md); at 0.5 m/s and 20 Hz a tick moves 0.025 m, so a
500-step episode of straight travel is 5000 ticks. Sensing is costed for two observation
rates: one frame per step (500 frames) and one frame per tick (5000 frames).

Usage: .venv/bin/python benchmarks/sensor_fps.py [--seeds 3] [--width 128 --height 96]
       [--backends numba mujoco] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import time

import numpy as np

from heven.core import VelocityCommand
from heven.world import raycast
from heven.world.physics import settle
from heven.world.robot import SimRobot, SimRobotConfig, sample_free_pose
from heven.world.scene import Scene, parse_scene
from heven.world.sensor import CameraConfig, DepthCamera

EPISODE_STEPS = 500
TICKS_PER_STEP = 10  # 0.25 m per step / (0.5 m/s / 20 Hz)


def _piece(piece_id: str, center, size, shape="solid", surfaces=()) -> dict:
    return {
        "id": piece_id,
        "category": shape,
        "shape": shape,
        "box": {"center": list(center), "size": list(size)},
        "surfaces": list(surfaces),
    }


def hand_made_home(rooms_per_side: int = 3, room_size: float = 4.0) -> Scene:
    """A grid of square rooms joined by 1 m doors, each with a table carrying six cups, a
    shelf and a sofa: a stand-in while the generator is unavailable."""
    rooms, walls, furniture, objects = [], [], [], []
    for i in range(rooms_per_side):
        for j in range(rooms_per_side):
            x0, y0, x1, y1, rid = *np.array([i, j, i + 1, j + 1]) * room_size, f"r{i}{j}"
            polygon = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
            rooms.append({"id": rid, "type": "living_room", "polygon": polygon})
            top = {"name": "top", "z": 0.75}
            level = {"name": "level", "z": 0.45, "relation": "in"}
            furniture += [
                _piece(
                    f"{rid}-table", (x0 + 1.5, y0 + 2.0, 0.375), (1.2, 0.8, 0.75), "table", [top]
                ),
                _piece(
                    f"{rid}-shelf", (x1 - 0.3, y0 + 2.0, 0.9), (0.4, 1.2, 1.8), "shelf", [level]
                ),
                _piece(f"{rid}-sofa", (x0 + 1.5, y0 + 0.5, 0.4), (1.8, 0.8, 0.8)),
            ]
            for k in range(6):
                cup = {"center": [x0 + 1.1 + 0.15 * k, y0 + 2.0, 0.8], "size": [0.08, 0.08, 0.1]}
                support = {"furniture": f"{rid}-table"}
                objects.append(
                    {"id": f"{rid}-cup{k}", "category": "cup", "box": cup, "support": support}
                )
    for k in range(rooms_per_side + 1):
        for m in range(rooms_per_side):
            c, lo, hi = k * room_size, m * room_size, (m + 1) * room_size
            door_lo, door_hi = (lo + hi) / 2.0 - 0.5, (lo + hi) / 2.0 + 0.5
            for a, b in ((lo, door_lo), (door_hi, hi)):
                walls.append({"id": f"x{k}-{a:g}", "a": [c, a], "b": [c, b]})
                walls.append({"id": f"y{k}-{a:g}", "a": [a, c], "b": [b, c]})
    return parse_scene(
        {
            "id": "hand-made-home",
            "rooms": rooms,
            "walls": walls,
            "furniture": furniture,
            "objects": objects,
        }
    )


def homes(seeds: int) -> list[Scene]:
    try:
        from heven.world.generation import generate_scene
    except ImportError:
        return [hand_made_home()]
    return [generate_scene("multi-room", seed) for seed in range(seeds)]


def wander(robot: SimRobot, tick: int) -> None:
    """One tick of the benchmark's walk: ahead on a slow sine curve, turn in place if blocked."""
    result = robot.send_command(VelocityCommand(0.5, 0.4 * math.sin(tick / 40.0)))
    if result.blocked:
        robot.send_command(VelocityCommand(0.0, 1.0))


def walk_poses(robot: SimRobot, frames: int) -> list:
    """The robot's pose every TICKS_PER_STEP ticks of the walk, `frames` of them."""
    poses = []
    for tick in range(frames):
        for _ in range(TICKS_PER_STEP):
            wander(robot, tick)
        poses.append(robot.pose)
    return poses


def time_backend(robot: SimRobot, camera: CameraConfig, backend: str, poses: list) -> dict:
    start = time.perf_counter()
    sensor = DepthCamera(robot.world, dataclasses.replace(camera, backend=backend))
    init_s = time.perf_counter() - start
    start = time.perf_counter()
    sensor.capture(poses[0], 0.0)
    first_s = time.perf_counter() - start
    start = time.perf_counter()
    for pose in poses:
        sensor.capture(pose, 0.0)
    frame_s = (time.perf_counter() - start) / len(poses)
    sensor.close()
    return {
        "backend": sensor.backend,
        "camera_init_s": init_s,
        "first_frame_s": first_s,
        "frames_per_s": 1.0 / frame_s,
        "episode_sensing_s_frame_per_step": EPISODE_STEPS * frame_s,
        "episode_sensing_s_frame_per_tick": EPISODE_STEPS * TICKS_PER_STEP * frame_s,
    }


def compare_backends(robot: SimRobot, camera: CameraConfig, poses: list) -> dict:
    """Pixels on which the numba and mujoco backends disagree over `poses`: NaN pattern,
    depth by more than 1e-4 m where both measured, instance id."""
    fast = DepthCamera(robot.world, dataclasses.replace(camera, backend="numba"))
    slow = DepthCamera(robot.world, dataclasses.replace(camera, backend="mujoco"))
    counts = {"pixels": 0, "nan_pattern": 0, "depth_1e-4": 0, "instance": 0}
    for pose in poses:
        (a, a_ids), (b, b_ids) = fast.capture(pose, 0.0), slow.capture(pose, 0.0)
        nan_a, nan_b = np.isnan(a.depth), np.isnan(b.depth)
        both = ~nan_a & ~nan_b
        counts["pixels"] += a.depth.size
        counts["nan_pattern"] += int((nan_a != nan_b).sum())
        counts["depth_1e-4"] += int((np.abs(a.depth - b.depth)[both] > 1e-4).sum())
        counts["instance"] += int((a_ids.ids != b_ids.ids).sum())
    return counts


def measure(
    scene: Scene, camera: CameraConfig, backends: list[str], frames: int, ticks: int, seed: int
) -> dict:
    t0 = time.perf_counter()
    robot = SimRobot(scene, SimRobotConfig(camera=camera))
    build_s = time.perf_counter() - t0
    robot.teleport(sample_free_pose(robot, np.random.default_rng(seed)))
    start = time.perf_counter()
    for tick in range(ticks):
        wander(robot, tick)
    tick_s = (time.perf_counter() - start) / ticks
    poses = walk_poses(robot, frames)
    sensing = {backend: time_backend(robot, camera, backend, poses) for backend in backends}
    compared = None
    if {"numba", "mujoco"} <= set(backends):
        compared = compare_backends(robot, camera, poses)
    start = time.perf_counter()
    settled = settle(scene)
    return {
        "scene": scene.id,
        "geoms": int(robot.world.model.ngeom),
        "objects": len(scene.objects),
        "model_build_s": build_s,
        "ticks_per_s": 1.0 / tick_s,
        "settle_s": time.perf_counter() - start,
        "settle_issues": len(settled.issues),
        "episode_ticking_s": EPISODE_STEPS * TICKS_PER_STEP * tick_s,
        "sensing": sensing,
        "backends_disagree": compared,
    }


def main() -> None:
    default_backends = ["numba", "mujoco"] if raycast.available() else ["mujoco"]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="generated homes to measure")
    parser.add_argument("--width", type=int, default=CameraConfig().width)
    parser.add_argument("--height", type=int, default=CameraConfig().height)
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument(
        "--backends", nargs="+", choices=["numba", "mujoco"], default=default_backends
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    camera = CameraConfig(width=args.width, height=args.height)
    rows = [
        measure(s, camera, args.backends, args.frames, args.ticks, i)
        for i, s in enumerate(homes(args.seeds))
    ]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"camera {camera.width}x{camera.height}, {camera.hfov_deg:g} deg; 500 steps = 5000 ticks")
    print(f"{'scene':<24}{'geoms':>6}{'ticks/s':>9}{'settle s':>10}  {'backend':<8}{'fps':>7}"
          f"{'first s':>9}{'500 frames s':>14}{'5000 frames s':>15}")  # fmt: skip
    for row in rows:
        head = (
            f"{row['scene']:<24}{row['geoms']:>6}{row['ticks_per_s']:>9.0f}{row['settle_s']:>10.2f}"
        )
        for sensed in row["sensing"].values():
            print(
                f"{head}  {sensed['backend']:<8}{sensed['frames_per_s']:>7.0f}"
                f"{sensed['first_frame_s']:>9.3f}"
                f"{sensed['episode_sensing_s_frame_per_step']:>14.2f}"
                f"{sensed['episode_sensing_s_frame_per_tick']:>15.1f}"
            )
            head = " " * len(head)
    compared = [row["backends_disagree"] for row in rows if row["backends_disagree"]]
    if compared:
        total = {key: sum(c[key] for c in compared) for key in compared[0]}
        print(
            f"numba vs mujoco on the same {total['pixels']} pixels: NaN pattern differs on"
            f" {total['nan_pattern']}, depth by > 1e-4 m on {total['depth_1e-4']},"
            f" instance id on {total['instance']}"
        )
    for backend in args.backends:
        fps = statistics.median(row["sensing"][backend]["frames_per_s"] for row in rows)
        print(
            f"{backend}: median {fps:.0f} frames/s, one frame per step costs"
            f" {EPISODE_STEPS / fps:.2f} s of sensing per 500-step episode"
            f" ({EPISODE_STEPS * TICKS_PER_STEP / fps:.1f} s at one frame per tick)"
        )


if __name__ == "__main__":
    main()
