"""SST quality on generated multi-room homes: support precision/recall, pillar purity, room and
area assignment, levels and size.

For each home (scene i of the multi-room suite from `--seed`) `heven.bench.sst_eval.
build_scene_sst` explores its memory-construction view (simulated robot and detector, seed
seed * 1000 + i) with the object map, builds the SST (default config: depth 3, alpha 0.3,
offline VLM captions) and `evaluate_sst` scores it against the scene. Pooled figures sum the
counts over homes. Targets (issue 5): support precision and recall >= 0.9, 3 levels, every
pillar with a key entity, size far below the paper's 15.8 MB.

Usage: .venv/bin/python benchmarks/sst_eval.py [--homes 10] [--seed 0] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from heven.bench.sst_eval import build_scene_sst, evaluate_sst
from heven.core.io import write_json_atomic
from heven.vlm import make_vlm
from heven.world.generation import generate_scene


def evaluate_home(index: int, seed: int, vlm) -> dict:
    scene = generate_scene("multi-room", seed, index=index)
    started = time.perf_counter()
    sst, result = build_scene_sst(scene, seed * 1000 + index, vlm)
    row = evaluate_sst(scene.memory_construction_view(), sst)
    return {
        "scene": scene.id,
        **row,
        "rooms_in_scene": len(scene.rooms),
        "steps": round(result.steps, 1),
        "wall_seconds": round(time.perf_counter() - started, 1),
    }


def _pooled(rows: list[dict], numerator: str, denominator: str) -> float | None:
    total = sum(r["support"][denominator] for r in rows)
    return round(sum(r["support"][numerator] for r in rows) / total, 4) if total else None


def summarize(rows: list[dict]) -> dict:
    def mean(key: str) -> float:
        return round(statistics.mean(r[key] for r in rows if r[key] is not None), 4)

    return {
        "homes": len(rows),
        "support_precision": _pooled(rows, "correct", "relations_predicted"),
        "support_recall": _pooled(rows, "held", "relations_detected"),
        "support_recall_all": _pooled(rows, "held", "relations_truth"),
        "pillar_purity_mean": mean("pillar_purity"),
        "room_accuracy_mean": mean("room_accuracy"),
        "area_accuracy_mean": mean("area_accuracy"),
        "keyless_pillars": sum(r["keyless_pillars"] for r in rows),
        "levels": sorted({r["levels"] for r in rows}),
        "rooms_mean": statistics.mean(r["stats"]["rooms"] for r in rows),
        "areas_mean": statistics.mean(r["stats"]["areas"] for r in rows),
        "pillars_mean": statistics.mean(r["stats"]["pillars"] for r in rows),
        "members_mean": statistics.mean(r["stats"]["members"] for r in rows),
        "size_mb_mean": round(statistics.mean(r["stats"]["size_mb"] for r in rows), 4),
        "size_mb_max": round(max(r["stats"]["size_mb"] for r in rows), 4),
        "caption_tokens_mean": statistics.mean(r["stats"]["caption_tokens"] for r in rows),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--homes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="also write every home and the summary here")
    args = parser.parse_args()
    vlm = make_vlm("offline")
    rows = []
    for index in range(args.homes):
        row = evaluate_home(index, args.seed, vlm)
        rows.append(row)
        support, stats = row["support"], row["stats"]
        print(
            f"{row['scene']}: support P={support['precision']} R={support['recall']} "
            f"(R_all={support['recall_all']})  purity={row['pillar_purity']}  "
            f"rooms {stats['rooms']}/{row['rooms_in_scene']} acc={row['room_accuracy']}  "
            f"areas {stats['areas']} acc={row['area_accuracy']}  pillars {stats['pillars']}  "
            f"members {stats['members']}  {stats['size_mb']:.3f} MB  {row['wall_seconds']} s",
            flush=True,
        )
    summary = summarize(rows)
    if args.out is not None:
        write_json_atomic(args.out, {"homes": rows, "summary": summary})
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
