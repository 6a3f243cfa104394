"""Speed of the procedural scene generator: seconds per scene for both suites.

For each suite, scenes 0..N-1 of one seed are generated (after one warm-up scene that pays
for loading the asset catalogue and importing MuJoCo); the table gives the mean, median and
maximum seconds per scene, with and without physics settling, plus what the scenes hold.

Usage: .venv/bin/python benchmarks/scene_generation.py [--scenes 10] [--seed 0] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from heven.world.generation import MultiRoomConfig, SingleRoomConfig, generate_scene


def time_suite(suite: str, config, scenes: int, seed: int) -> dict:
    generate_scene(suite, seed + 1000, config)  # warm-up
    seconds, rooms, furniture, objects, attempts = [], [], [], [], []
    for index in range(scenes):
        start = time.perf_counter()
        scene = generate_scene(suite, seed, config, index=index)
        seconds.append(time.perf_counter() - start)
        rooms.append(len(scene.rooms))
        furniture.append(len(scene.furniture))
        objects.append(len(scene.objects))
        attempts.append(scene.meta["attempts"])
    return {
        "suite": suite,
        "settle": config.settle,
        "scenes": scenes,
        "mean_s": statistics.mean(seconds),
        "median_s": statistics.median(seconds),
        "max_s": max(seconds),
        "rooms": statistics.mean(rooms),
        "furniture": statistics.mean(furniture),
        "objects": statistics.mean(objects),
        "attempts": statistics.mean(attempts),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    rows = []
    for settle in (True, False):
        rows.append(
            time_suite("multi-room", MultiRoomConfig(settle=settle), args.scenes, args.seed)
        )
        rows.append(
            time_suite("single-room", SingleRoomConfig(settle=settle), args.scenes, args.seed)
        )
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    header = (
        f"{'suite':<12} {'settle':<6} {'mean s':>7} {'median s':>8} {'max s':>6}"
        f" {'rooms':>5} {'furn.':>5} {'objects':>7} {'tries':>5}"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r['suite']:<12} {r['settle']!s:<6} {r['mean_s']:7.3f} {r['median_s']:8.3f}"
            f" {r['max_s']:6.2f}"
            f" {r['rooms']:5.1f} {r['furniture']:5.1f} {r['objects']:7.1f} {r['attempts']:5.2f}"
        )


if __name__ == "__main__":
    main()
