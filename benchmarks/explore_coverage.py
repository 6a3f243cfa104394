"""Frontier exploration on generated multi-room homes: coverage, steps and wall time per home.

For each home (scene i of the `--suite` from `--seed`, in its memory-construction view)
the simulated robot starts at a seeded free pose and runs `heven.agent.mapping.explore` with
the default `ExploreConfig` (and `--budget` steps). Coverage is the fraction of the
ground-truth free space (`NavGrid.free`, robot radius 0.25 m) that the agent's map knows.
Room purity: the share of the agent's room cells lying in the scene room that holds most of
their room; room completeness: the share of each scene room's segmented cells that fall in its
best-matching agent room (both area-weighted).
Targets (issue 3): coverage >= 0.95 within the budget, well under a minute of wall time a home.

Usage: .venv/bin/python benchmarks/explore_coverage.py [--homes 10] [--seed 0] [--budget 2000]
       [--suite multi-room|single-room] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time

import numpy as np
import shapely

from heven.agent.mapping.explore import ExploreConfig, explore
from heven.world.generation import SUITES, generate_scene
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot, sample_free_pose


def room_scores(result, scene) -> tuple[float, float]:
    """Purity and completeness (see the module docstring) of the agent's rooms."""
    labels = result.rooms.labels
    rows, cols = np.nonzero(labels)
    if rows.size == 0:
        return 0.0, 0.0
    xy = result.map.origin + (np.stack([cols, rows], axis=1) + 0.5) * result.map.resolution
    truth = np.zeros(rows.size, dtype=int)  # 0: in no scene room (a wall, a door)
    for index, room in enumerate(scene.rooms, start=1):
        inside = shapely.contains_xy(shapely.Polygon(room.polygon), xy[:, 0], xy[:, 1])
        truth[inside & (truth == 0)] = index
    agent = labels[rows, cols]
    table = np.zeros((agent.max() + 1, len(scene.rooms) + 1))
    np.add.at(table, (agent, truth), 1)
    table = table[1:, 1:]  # cells of both an agent room and a scene room
    purity = table.max(axis=1).sum() / table.sum()
    completeness = table.max(axis=0).sum() / table.sum()
    return float(purity), float(completeness)


def explore_home(index: int, seed: int, budget: float, suite: str = "multi-room") -> dict:
    """Explore home `index` of `suite` from `seed`; its figures as a dict."""
    scene = generate_scene(suite, seed, index=index).memory_construction_view()
    truth = NavGrid.from_scene(scene)
    robot = SimRobot(scene)
    robot.teleport(sample_free_pose(robot, np.random.default_rng([seed, index])))
    config = dataclasses.replace(ExploreConfig(), step_budget=budget)
    with robot:
        result = explore(robot, config)
    purity, completeness = room_scores(result, scene)
    return {
        "scene": scene.id,
        "rooms_true": len(scene.rooms),
        "rooms_found": len(result.rooms.rooms),
        "room_purity": round(purity, 3),
        "room_completeness": round(completeness, 3),
        "free_area_m2": round(float(truth.free.sum()) * truth.resolution**2, 1),
        "coverage": round(
            result.map.explored_fraction(truth.free, truth.origin, truth.resolution), 4
        ),
        "steps": round(result.steps, 1),
        "stop_reason": result.stop_reason,
        "virtual_seconds": round(result.virtual_seconds, 1),
        "wall_seconds": round(result.wall_seconds, 2),
        "collisions": result.stats["collisions"],
        "bad_frames": result.stats["frames"] - result.stats["integrated"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--homes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--budget", type=float, default=ExploreConfig().step_budget)
    parser.add_argument("--suite", choices=SUITES, default="multi-room")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    started = time.perf_counter()
    for index in range(args.homes):
        row = explore_home(index, args.seed, args.budget, args.suite)
        rows.append(row)
        if not args.json:
            print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)
    summary = {
        "homes": len(rows),
        "coverage_mean": round(statistics.mean(r["coverage"] for r in rows), 4),
        "coverage_min": min(r["coverage"] for r in rows),
        "homes_at_0.95": sum(r["coverage"] >= 0.95 for r in rows),
        "room_purity_mean": round(statistics.mean(r["room_purity"] for r in rows), 3),
        "room_purity_min": min(r["room_purity"] for r in rows),
        "steps_mean": round(statistics.mean(r["steps"] for r in rows), 1),
        "wall_seconds_mean": round(statistics.mean(r["wall_seconds"] for r in rows), 2),
        "wall_seconds_max": max(r["wall_seconds"] for r in rows),
        "total_seconds": round(time.perf_counter() - started, 1),
    }
    if args.json:
        print(json.dumps({"homes": rows, "summary": summary}, indent=1))
    else:
        print(" ".join(f"{k}={v}" for k, v in summary.items()))


if __name__ == "__main__":
    main()
