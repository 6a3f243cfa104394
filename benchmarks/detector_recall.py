"""Recall of the simulated detector against pixel count and distance, per size class.

On generated multi-room homes (all objects in place, targets included), the simulated robot is
put at `--views` seeded free poses per home (random heading); at each it observes once with the
simulated detector (default `DetectorConfig`, seeded per home). Every visible piece of
furniture and every visible small object counts as one trial: its visible pixel count, its
median depth (m) and whether a detection's mask is its mask (this script is world side and may
look at the instance image; the agent never can). Classes: the target categories' size classes
(large, medium, small, `heven.core.SIZE_CLASS_OF`), "clutter" (other small objects) and
"furniture". Recall is tabulated per pixel-count bin (powers of two) and per 0.5 m distance
bin, written as JSON and plotted in a PNG (docs/detector.md shows both).

Usage: .venv/bin/python benchmarks/detector_recall.py [--homes 10] [--views 60] [--seed 0]
       [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import io
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from heven.core import SIZE_CLASS_OF
from heven.core.io import write_bytes_atomic, write_json_atomic
from heven.world.detector import DETECTED_KINDS, DetectorConfig, SimulatedDetector
from heven.world.generation import generate_scene
from heven.world.robot import SimRobot, sample_free_pose

CLASSES = ("furniture", "large", "medium", "small", "clutter")
PIXEL_EDGES = [2**k for k in range(0, 14)]  # bins [1, 2), [2, 4), ... pixels
DISTANCE_EDGES = [0.5 * k for k in range(0, 13)]  # bins [0, 0.5), ... metres


def element_classes(scene) -> dict[tuple[str, str], str]:
    """The benchmark class of every detectable element, by (kind, id)."""
    classes = {("furniture", f.id): "furniture" for f in scene.furniture}
    for obj in scene.objects:
        classes["object", obj.id] = SIZE_CLASS_OF.get(obj.category, "clutter")
    return classes


def trials_of_home(index: int, seed: int, views: int) -> list[tuple[str, int, float, bool]]:
    """(class, pixels, median depth m, detected) for every visible element at every view."""
    scene = generate_scene("multi-room", seed, index=index)
    classes = element_classes(scene)
    detector = SimulatedDetector(scene, DetectorConfig(seed=seed * 1000 + index))
    robot = SimRobot(scene, detector=detector)
    rng = np.random.default_rng([seed, index, 7])
    trials = []
    with robot:
        for _ in range(views):
            robot.teleport(sample_free_pose(robot, rng))
            observation = robot.observe()
            instances = robot.ground_truth_instances()
            detected_ids = {int(instances.ids[d.mask][0]) for d in observation.detections}
            for element, pixels in instances.pixel_counts().items():
                if element.kind not in DETECTED_KINDS:
                    continue
                instance = instances.world.instance_id(element.kind, element.id)
                depth = float(np.nanmedian(observation.frame.depth[instances.ids == instance]))
                trials.append(
                    (classes[element.kind, element.id], pixels, depth, instance in detected_ids)
                )
    return trials


def recall_table(trials, column: int, edges: list[float]) -> dict:
    """Per class, per bin [edges[k], edges[k + 1]): trials and recall."""
    counts: dict[str, dict[int, list[int]]] = defaultdict(lambda: defaultdict(lambda: [0, 0]))
    for trial in trials:
        k = int(np.searchsorted(edges, trial[column], side="right")) - 1
        if 0 <= k < len(edges) - 1:
            counts[trial[0]][k][0] += 1
            counts[trial[0]][k][1] += int(trial[3])
    table = {}
    for cls in CLASSES:
        table[cls] = [
            {
                "bin": [edges[k], edges[k + 1]],
                "trials": counts[cls][k][0],
                "recall": round(counts[cls][k][1] / counts[cls][k][0], 3)
                if counts[cls][k][0]
                else None,
            }
            for k in range(len(edges) - 1)
        ]
    return table


def plot(by_pixels: dict, by_distance: dict, config: DetectorConfig) -> bytes:
    """Two panels: recall against pixel count (with the model's curve) and against distance."""
    figure = Figure(figsize=(11, 4))
    left, right = figure.subplots(1, 2)
    for cls in CLASSES:
        for axis, table, geometric in ((left, by_pixels, True), (right, by_distance, False)):
            rows = [r for r in table[cls] if r["trials"] >= 10]
            if not rows:
                continue
            if geometric:
                xs = [math.sqrt(r["bin"][0] * r["bin"][1]) for r in rows]
            else:
                xs = [(r["bin"][0] + r["bin"][1]) / 2 for r in rows]
            axis.plot(xs, [r["recall"] for r in rows], marker="o", label=cls)
    pixels = np.logspace(0, 13, 200, base=2)
    left.plot(pixels, [config.recall(round(p)) for p in pixels], "k--", lw=1, label="model")
    left.set(xscale="log", xlabel="visible pixels", ylabel="recall", ylim=(0, 1.02))
    right.set(xlabel="median depth (m)", ylabel="recall", ylim=(0, 1.02))
    left.legend(fontsize=8)
    right.legend(fontsize=8)
    figure.suptitle("Simulated detector recall (128 x 96 camera, 90 deg hfov)")
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    return buffer.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--homes", type=int, default=10)
    parser.add_argument("--views", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args()
    trials = [t for i in range(args.homes) for t in trials_of_home(i, args.seed, args.views)]
    by_pixels = recall_table(trials, 1, PIXEL_EDGES)
    by_distance = recall_table(trials, 2, DISTANCE_EDGES)
    totals = {
        cls: {
            "trials": sum(t[0] == cls for t in trials),
            "recall": round(float(np.mean([t[3] for t in trials if t[0] == cls])), 3)
            if any(t[0] == cls for t in trials)
            else None,
        }
        for cls in CLASSES
    }
    result = {
        "homes": args.homes,
        "views_per_home": args.views,
        "seed": args.seed,
        "overall": totals,
        "by_pixels": by_pixels,
        "by_distance": by_distance,
    }
    write_json_atomic(args.out / "detector_recall.json", result)
    write_bytes_atomic(
        args.out / "detector_recall.png", plot(by_pixels, by_distance, DetectorConfig())
    )
    print(json.dumps({"overall": totals}, indent=1))
    for name, table in (("pixels", by_pixels), ("depth m", by_distance)):
        print(f"\nrecall by {name}: " + "  ".join(CLASSES))
        for k in range(len(table["furniture"])):
            cells = [table[c][k] for c in CLASSES]
            if not any(cell["trials"] for cell in cells):
                continue
            values = [
                f"{cell['recall']:.2f}({cell['trials']})" if cell["trials"] else "-"
                for cell in cells
            ]
            print(f"[{cells[0]['bin'][0]:g}, {cells[0]['bin'][1]:g})  " + "  ".join(values))


if __name__ == "__main__":
    main()
