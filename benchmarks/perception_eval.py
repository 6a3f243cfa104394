"""Memory construction on generated multi-room homes: object recall and precision, rooms, size.

For each home (scene i of the multi-room suite from `--seed`, in its memory-construction view:
target categories removed, clutter and furniture kept) the simulated robot, carrying the
simulated detector (seeded per home), starts at a seeded free pose and runs frontier
exploration (`heven.agent.mapping.explore`, default config) with the object map
(`heven.agent.perception.ObjectMap`, default config, offline MiniLM features) as observer.
`heven.bench.eval_perception.evaluate_perception` then scores the map against the scene.
Totals pool the homes (matched / truth over all homes, not a mean of ratios).
Targets (issue 3): furniture recall >= 0.95 and precision >= 0.9, room purity >= 0.9.

Usage: .venv/bin/python benchmarks/perception_eval.py [--homes 10] [--seed 0] [--json]
       [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from heven.agent.mapping.explore import ExploreConfig, explore
from heven.agent.perception.objects import ObjectMap
from heven.bench.eval_perception import evaluate_perception
from heven.core import SIZE_CLASSES
from heven.core.io import write_json_atomic
from heven.world.detector import DetectorConfig, SimulatedDetector
from heven.world.generation import generate_scene
from heven.world.robot import SimRobot, sample_free_pose


class _TimedObserver:
    """The object map as an exploration observer, with the wall time it takes."""

    def __init__(self, object_map: ObjectMap) -> None:
        self.object_map, self.seconds = object_map, 0.0

    def integrate(self, observation) -> None:
        started = time.perf_counter()
        self.object_map.integrate(observation)
        self.seconds += time.perf_counter() - started


def evaluate_home(index: int, seed: int) -> dict:
    """Explore home `index` of the suite from `seed` and score its object map; a dict."""
    scene = generate_scene("multi-room", seed, index=index).memory_construction_view()
    detector = SimulatedDetector(scene, DetectorConfig(seed=seed * 1000 + index))
    robot = SimRobot(scene, detector=detector)
    robot.teleport(sample_free_pose(robot, np.random.default_rng([seed, index])))
    observer = _TimedObserver(ObjectMap())
    with robot:
        result = explore(robot, ExploreConfig(), observers=[observer])
    scores = evaluate_perception(scene, observer.object_map, result.map, result.rooms)
    scores.pop("map")
    return {
        "scene": scene.id,
        **scores,
        "objects_in_map": len(observer.object_map.objects()),
        "map_mb": round(observer.object_map.size_bytes() / 1e6, 3),
        "fusion": vars(observer.object_map.stats),
        "steps": round(result.steps, 1),
        "stop_reason": result.stop_reason,
        "wall_seconds": round(result.wall_seconds, 1),
        "object_map_seconds": round(observer.seconds, 1),
    }


def _pooled(rows: list[dict], group: str) -> dict:
    truth = sum(r[group]["truth"] for r in rows)
    found = sum(r[group]["found"] for r in rows)
    matched = sum(r[group]["matched"] for r in rows)
    true_positive_share = [
        r[group]["precision"] * r[group]["found"] for r in rows if r[group]["found"]
    ]
    ious = [r[group]["mean_iou"] * r[group]["matched"] for r in rows if r[group]["matched"]]
    return {
        "truth": truth,
        "matched": matched,
        "recall": round(matched / truth, 4) if truth else None,
        "precision": round(sum(true_positive_share) / found, 4) if found else None,
        "mean_iou": round(sum(ious) / matched, 3) if matched else None,
    }


def summarize(rows: list[dict]) -> dict:
    """Pooled figures over the homes."""
    by_class = {}
    for size in SIZE_CLASSES:
        truth = sum(r["objects"]["by_size_class"][size]["truth"] for r in rows)
        matched = sum(r["objects"]["by_size_class"][size]["matched"] for r in rows)
        by_class[size] = {
            "truth": truth,
            "matched": matched,
            "recall": round(matched / truth, 4) if truth else None,
        }
    return {
        "homes": len(rows),
        "furniture": _pooled(rows, "furniture"),
        "objects": _pooled(rows, "objects") | {"by_size_class": by_class},
        "room_purity_mean": round(statistics.mean(r["rooms"]["purity"] for r in rows), 4),
        "room_coverage_mean": round(statistics.mean(r["rooms"]["coverage"] for r in rows), 4),
        "free_space_coverage_mean": round(
            statistics.mean(r["free_space"]["coverage"] for r in rows), 4
        ),
        "map_mb_mean": round(statistics.mean(r["map_mb"] for r in rows), 3),
        "map_mb_max": max(r["map_mb"] for r in rows),
        "wall_seconds_mean": round(statistics.mean(r["wall_seconds"] for r in rows), 1),
        "object_map_seconds_mean": round(statistics.mean(r["object_map_seconds"] for r in rows), 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--homes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print every home and the summary")
    parser.add_argument("--out", type=Path, help="also write every home and the summary here")
    args = parser.parse_args()
    rows = []
    for index in range(args.homes):
        row = evaluate_home(index, args.seed)
        rows.append(row)
        if not args.json:
            furniture, objects = row["furniture"], row["objects"]
            print(
                f"{row['scene']}: furniture R={furniture['recall']:.3f} "
                f"P={furniture['precision']:.3f}  objects R={objects['recall']:.3f} "
                f"P={objects['precision']:.3f}  rooms purity={row['rooms']['purity']:.3f}  "
                f"coverage={row['free_space']['coverage']:.3f} ({row['stop_reason']}, "
                f"{row['steps']} steps)  map {row['map_mb']} MB  {row['wall_seconds']} s "
                f"({row['object_map_seconds']} s object map)",
                flush=True,
            )
    summary = summarize(rows)
    if args.out is not None:
        write_json_atomic(args.out, {"homes": rows, "summary": summary})
    if args.json:
        print(json.dumps({"homes": rows, "summary": summary}, indent=1))
    else:
        print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
