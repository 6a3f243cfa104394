"""SST quality against ground truth: support precision/recall, pillar purity, room and area
assignment, levels and size; on a generated suite or on scene files (imported houses).

Scenes: `--suite multi-room|single-room` takes scenes 0 .. `--homes`-1 of that generated suite
from `--seed`; `--scenes DIR` takes the scene files of a folder instead (e.g. the 195 AI2-THOR
houses `heven scenes import-procthor --ai2thor --out DIR` writes), `--limit N` an evenly
spaced sample of N of them in name order (files i * len / N), so that every kind of house is
in it. Scene i (its position in the run) is explored with seed `--seed` * 1000 + i.

For each scene `heven.bench.sst_eval.build_scene_sst` explores its memory-construction view
(simulated robot and detector) with the object map and builds the SST (default config: depth
3, alpha 0.3, offline VLM captions); `evaluate_sst` scores it against the same view (its
support fields: the generator's, or the house file's receptacles for imported houses). Pooled
figures sum the counts over scenes; imported houses are also pooled by kind (the scene id
without its number, e.g. "ai2thor-kitchens"). A scene that cannot be explored or evaluated is
an error row, printed with its error, and left out of the pooled figures. Targets (issue 5):
support precision and recall >= 0.9, 3 levels, every pillar with a key entity, size far below
the paper's 15.8 MB.

Usage: .venv/bin/python benchmarks/sst_eval.py [--suite multi-room] [--homes 10] [--seed 0]
       [--scenes DIR [--limit N]] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import time
import traceback
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

from heven.bench.sst_eval import build_scene_sst, evaluate_sst
from heven.core.io import write_json_atomic
from heven.vlm import make_vlm
from heven.world.generation import generate_scene
from heven.world.scene import Scene, load_scene

MISSED = (
    "object_undetected",
    "object_undetected_in",
    "object_undetected_thin",
    "furniture_undetected",
    "wrong_supporter",
)


def sample_files(folder: Path, limit: int | None) -> list[Path]:
    """The folder's scene files in name order, or an evenly spaced sample of `limit` of them."""
    files = sorted(folder.glob("*.json"))
    if limit is None or limit >= len(files):
        return files
    return [files[i * len(files) // limit] for i in range(limit)]


def scenes_of(args: argparse.Namespace) -> Iterator[tuple[str, Scene | Exception]]:
    if args.scenes is not None:
        for path in sample_files(args.scenes, args.limit):
            try:
                yield path.stem, load_scene(path)
            except Exception as err:  # a bad file is an error row
                yield path.stem, err
        return
    for index in range(args.homes):
        scene = generate_scene(args.suite, args.seed, index=index)
        yield scene.id, scene


def evaluate_home(scene: Scene, seed: int, vlm) -> dict:
    started = time.perf_counter()
    sst, result = build_scene_sst(scene, seed, vlm)
    row = evaluate_sst(scene.memory_construction_view(), sst)
    return {
        "scene": scene.id,
        **row,
        "rooms_in_scene": len(scene.rooms),
        "steps": round(result.steps, 1),
        "wall_seconds": round(time.perf_counter() - started, 1),
    }


def kind_of(scene_id: str) -> str:
    """The scene id without its trailing number ("ai2thor-kitchens-07" -> "ai2thor-kitchens")."""
    return re.sub(r"-\d+$", "", scene_id)


def _pooled(rows: list[dict], numerator: str, denominator: str) -> float | None:
    total = sum(r["support"][denominator] for r in rows)
    return round(sum(r["support"][numerator] for r in rows) / total, 4) if total else None


def summarize(rows: list[dict]) -> dict:
    def mean(key: str) -> float | None:
        values = [r[key] for r in rows if r[key] is not None]
        return round(statistics.mean(values), 4) if values else None

    def stat_mean(key: str) -> float:
        return round(statistics.mean(r["stats"][key] for r in rows), 2)

    return {
        "homes": len(rows),
        "support_precision": _pooled(rows, "correct", "relations_predicted"),
        "support_recall": _pooled(rows, "held", "relations_detected"),
        "support_recall_all": _pooled(rows, "held", "relations_truth"),
        "relations_truth": sum(r["support"]["relations_truth"] for r in rows),
        "relations_detected": sum(r["support"]["relations_detected"] for r in rows),
        "relations_predicted": sum(r["support"]["relations_predicted"] for r in rows),
        "held": sum(r["support"]["held"] for r in rows),
        "missed": {k: sum(r["support"]["missed"][k] for r in rows) for k in MISSED},
        "wrong_by_truth_and_sst": dict(
            Counter(
                f"{w['truth']} -> {w['sst']}" for r in rows for w in r["support"]["wrong"]
            ).most_common()
        ),
        "pillar_purity_mean": mean("pillar_purity"),
        "room_accuracy_mean": mean("room_accuracy"),
        "area_accuracy_mean": mean("area_accuracy"),
        "keyless_pillars": sum(r["keyless_pillars"] for r in rows),
        "levels": sorted({r["levels"] for r in rows}),
        "rooms_mean": stat_mean("rooms"),
        "areas_mean": stat_mean("areas"),
        "pillars_mean": stat_mean("pillars"),
        "members_mean": stat_mean("members"),
        "size_mb_mean": round(statistics.mean(r["stats"]["size_mb"] for r in rows), 4),
        "size_mb_max": round(max(r["stats"]["size_mb"] for r in rows), 4),
        "caption_tokens_mean": stat_mean("caption_tokens"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", choices=["multi-room", "single-room"], default="multi-room")
    parser.add_argument("--homes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenes", type=Path, help="a folder of scene files instead of a suite")
    parser.add_argument("--limit", type=int, help="with --scenes: an even sample of N files")
    parser.add_argument("--out", type=Path, help="also write every home and the summary here")
    args = parser.parse_args()
    vlm = make_vlm("offline")
    rows, errors = [], []
    for index, (name, scene) in enumerate(scenes_of(args)):
        try:
            if isinstance(scene, Exception):
                raise scene
            row = evaluate_home(scene, args.seed * 1000 + index, vlm)
        except Exception as err:
            errors.append({"scene": name, "error": f"{type(err).__name__}: {err}"})
            print(f"{name}: ERROR {errors[-1]['error']}", flush=True)
            traceback.print_exc()
            continue
        rows.append(row)
        support, stats = row["support"], row["stats"]
        print(
            f"{row['scene']}: support P={support['precision']} R={support['recall']} "
            f"(R_all={support['recall_all']}, missed {support['missed']})  "
            f"purity={row['pillar_purity']}  "
            f"rooms {stats['rooms']}/{row['rooms_in_scene']} acc={row['room_accuracy']}  "
            f"areas {stats['areas']} acc={row['area_accuracy']}  pillars {stats['pillars']}  "
            f"members {stats['members']}  {stats['size_mb']:.3f} MB  {row['wall_seconds']} s",
            flush=True,
        )
    summary = summarize(rows) if rows else {"homes": 0}
    summary["errors"] = len(errors)
    kinds = sorted({kind_of(r["scene"]) for r in rows})
    by_kind = (
        {k: summarize([r for r in rows if kind_of(r["scene"]) == k]) for k in kinds}
        if args.scenes is not None
        else {}
    )
    if args.out is not None:
        write_json_atomic(
            args.out, {"homes": rows, "errors": errors, "summary": summary, "by_kind": by_kind}
        )
    for kind, part in by_kind.items():
        print(
            f"{kind}: {part['homes']} houses  P={part['support_precision']} "
            f"R={part['support_recall']} R_all={part['support_recall_all']}  "
            f"missed {part['missed']}  purity={part['pillar_purity_mean']}",
            flush=True,
        )
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
