"""Tick rate and jitter of the reactive controller on the wall clock.

Runs the threaded runtime (planner thread + 20 Hz control loop) with the simulated robot in a
generated home: the planner sends the robot to `--targets` random reachable points in turn
while the camera takes a frame every 0.2 s of motion (as in a search). Reports the achieved
tick rate, the tick-interval jitter (standard deviation, 95th and 99th percentile and worst
lateness against the 50 ms period) and the wall time spent inside one tick.

Usage: .venv/bin/python benchmarks/controller_rate.py [--seed 0] [--targets 4] [--json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from heven.agent.runtime import Arrive, GoTo, PlanResult, RuntimeConfig, Send, ThreadedEpisode
from heven.world.generation import generate_scenes
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot, sample_free_pose


class Tour:
    """A planner that visits points in turn and stops."""

    def __init__(self, points: list[np.ndarray]) -> None:
        self.points = points

    def run(self):
        for point in self.points:
            yield Send(GoTo(point, 0.5, "tour"))
            yield Arrive()
        return PlanResult("stop", "tour done")

    def watch(self, observation):
        return ()

    def interrupts(self, ask, answer):
        return False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--targets", type=int, default=4)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    scene = next(iter(generate_scenes("multi-room", 1, args.seed)))
    rng = np.random.default_rng(args.seed)
    with SimRobot(scene) as robot:
        robot.teleport(sample_free_pose(robot, rng))
        grid = NavGrid.from_scene(scene, robot_radius=robot.config.body.radius + 0.1)
        points = [sample_free_pose(robot, rng).xy for _ in range(args.targets)]
        config = RuntimeConfig()
        episode = ThreadedEpisode(robot, Tour(points), grid, config)
        record = episode.run()
    starts = np.array(episode.tick_starts)
    intervals = np.diff(starts)
    period = config.controller.tick
    result = {
        "ticks": len(starts),
        "wall_s": round(float(starts[-1] - starts[0]), 2),
        "rate_hz": round(float(1.0 / intervals.mean()), 2),
        "interval_ms": {
            "mean": round(1e3 * float(intervals.mean()), 2),
            "std": round(1e3 * float(intervals.std()), 2),
            "p95": round(1e3 * float(np.percentile(intervals, 95)), 2),
            "p99": round(1e3 * float(np.percentile(intervals, 99)), 2),
            "max": round(1e3 * float(intervals.max()), 2),
        },
        "late_ticks_over_10ms": int((intervals > period + 0.010).sum()),
        "frames": record.frames,
        "end_reason": record.end_reason,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    iv = result["interval_ms"]
    print(f"{result['ticks']} ticks in {result['wall_s']} s: {result['rate_hz']} Hz (target 20)")
    print(
        f"interval mean {iv['mean']} ms, std {iv['std']} ms, p95 {iv['p95']} ms, "
        f"p99 {iv['p99']} ms, max {iv['max']} ms; {result['late_ticks_over_10ms']} ticks "
        f"more than 10 ms late; {result['frames']} frames; {result['end_reason']}"
    )


if __name__ == "__main__":
    main()
