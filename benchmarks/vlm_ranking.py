"""Ranking quality of the offline VLM on Housekeep with each object held out of retrieval.

For every Housekeep object, the candidates are Housekeep's 17 room types (then its 32
receptacle types) named as plain text; the right answer is the room (receptacle) of the
room|receptacle pair with the most votes for that object (correct + 0.5 x misplaced; ties
all count). The
object itself is excluded from the retrieval set, so its placement must come from its
neighbours in embedding space, as it does for keys or a wallet. Compared against random
ranking (exact expectation) and embedding-only ranking (cosine of object and candidate name).

Usage: .venv/bin/python benchmarks/vlm_ranking.py [--json]
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from heven.vlm.config import OfflineConfig
from heven.vlm.offline.backend import load_reasoner

COVERED_TARGETS = (
    "backpack",
    "book",
    "camera",
    "hat",
    "handbag",
    "laptop",
    "headphones",
    "remote control",
)
UNCOVERED_TARGETS = ("keys", "wallet", "cellphone", "watch")
KS = (1, 3)
#: Weight of a misplaced vote in the definition of the right answer (fixed, whatever the
#: model's own misplaced_weight).
TRUTH_MISPLACED_WEIGHT = 0.5


def random_hit_rate(n: int, right: int, k: int) -> float:
    """Probability that a uniformly random ranking of n puts one of `right` items in its top k."""
    return 1.0 - math.comb(n - right, k) / math.comb(n, k)


def truth_sets(reasoner) -> tuple[list[set[int]], list[set[int]]]:
    """Per object: indices of its best rooms and of its best receptacles (mean vote)."""
    table = reasoner.commonsense.table
    votes = table.correct + TRUTH_MISPLACED_WEIGHT * table.misplaced
    rooms, receptacles = [], []
    for column, out, size in (
        (0, rooms, len(table.rooms)),
        (1, receptacles, len(table.receptacles)),
    ):
        onehot = np.eye(size)[table.pairs[:, column]]
        mean = (votes @ onehot) / onehot.sum(axis=0)
        for row in mean:
            out.append(set(np.flatnonzero(np.isclose(row, row.max())).tolist()))
    return rooms, receptacles


def hits(order: np.ndarray, right: set[int]) -> dict[int, bool]:
    return {k: bool(right & set(order[:k].tolist())) for k in KS}


def evaluate(config: OfflineConfig | None = None) -> dict:
    """Hit rates per level and method, and the top-3 answers for the uncovered targets."""
    config = config or OfflineConfig()
    reasoner = load_reasoner(config)
    commonsense = reasoner.commonsense
    room_truth, receptacle_truth = truth_sets(reasoner)
    levels = {
        "room": (commonsense.room_names, room_truth),
        "receptacle": (commonsense.receptacle_names, receptacle_truth),
    }
    report: dict = {"objects": len(commonsense.object_names), "levels": {}}
    for level, (names, truth) in levels.items():
        name_vectors = commonsense.embedder.embed(names)
        totals = {m: dict.fromkeys(KS, 0.0) for m in ("random", "embedding", "offline")}
        for obj, right in zip(commonsense.object_names, truth, strict=True):
            for k in KS:
                totals["random"][k] += random_hit_rate(len(names), len(right), k)
            similarity = name_vectors @ commonsense.embedder.embed([obj])[0]
            scores = reasoner.score(obj, names, exclude={obj})
            for method, values in (("embedding", similarity), ("offline", scores)):
                for k, hit in hits(np.argsort(-values, kind="stable"), right).items():
                    totals[method][k] += hit
        count = len(truth)
        report["levels"][level] = {
            m: {f"top{k}": round(v / count, 3) for k, v in t.items()} for m, t in totals.items()
        }
    report["uncovered_targets"] = {
        target: {
            level: [names[i] for i in np.argsort(-reasoner.score(target, names))[:3]]
            for level, (names, _) in levels.items()
        }
        for target in UNCOVERED_TARGETS
    }
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    report = evaluate()
    if parser.parse_args().json:
        print(json.dumps(report, indent=1))
        return
    print(f"Housekeep, {report['objects']} objects, each held out of retrieval")
    for level, methods in report["levels"].items():
        for method, rates in methods.items():
            print(f"  {level:10s} {method:9s} top-1 {rates['top1']:.3f}  top-3 {rates['top3']:.3f}")
    for target, levels in report["uncovered_targets"].items():
        rooms, receptacles = ", ".join(levels["room"]), ", ".join(levels["receptacle"])
        print(f"  {target}: rooms {rooms}; receptacles {receptacles}")


if __name__ == "__main__":
    main()
