"""What the importer makes of every AI2-THOR scene that the `procthor` package ships.

Imports all scenes of `ai2thor-object-metadata.json` and sums, per kind and in total: the
source objects, the furniture and small objects built, the issues by kind (skipped,
approximated, snapped), the assets missing from the asset database, how many supported
objects' footprints overlap their furniture's and how many scenes pass validation with no
error. The ten most common reasons for skipping follow the table.

Usage: .venv/bin/python benchmarks/ai2thor_import.py [--json]
"""

from __future__ import annotations

import argparse
import json
import re
import time
from collections import Counter

import shapely

from heven.world.importers import AI2THOR_KINDS, import_ai2thor_metadata
from heven.world.validate import validate_scene

COLUMNS = (
    "scenes",
    "source_elements",
    "furniture",
    "objects",
    "skipped",
    "approximated",
    "snapped",
    "unknown_assets",
    "supported",
    "overlapping",
    "valid_scenes",
)


def _overlapping(scene) -> tuple[int, int]:
    furniture = scene.furniture_by_id()
    supported = [o for o in scene.objects if o.support is not None]
    overlap = sum(
        shapely.Polygon(o.box.to_box().footprint()).intersects(
            shapely.Polygon(furniture[o.support.furniture].box.to_box().footprint())
        )
        for o in supported
    )
    return len(supported), overlap


def _reason_kind(reason: str) -> str:
    """A reason with its ids and figures blanked, so that alike reasons count together."""
    return re.sub(r"-?\d+\.\d+", "#", re.sub(r"'?[^\s']*\|[^\s']*'?", "<id>", reason))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    rows, reasons = {}, Counter()
    start = time.perf_counter()
    for scene, report in import_ai2thor_metadata():
        row = rows.setdefault(scene.meta["kind"], Counter())
        row["scenes"] += 1
        row.update(report.counts())
        supported, overlap = _overlapping(scene)
        row["supported"] += supported
        row["overlapping"] += overlap
        row["valid_scenes"] += not any(p.is_error for p in validate_scene(scene))
        reasons.update(_reason_kind(i.reason) for i in report.of_kind("skipped"))
    seconds = time.perf_counter() - start
    rows["total"] = sum(rows.values(), Counter())
    if args.json:
        print(json.dumps({"rows": rows, "skip_reasons": dict(reasons), "seconds": seconds}))
        return
    print(f"{'kind':<13}" + "".join(f"{c:>16}" for c in COLUMNS))
    for kind in (*AI2THOR_KINDS, "total"):
        print(f"{kind:<13}" + "".join(f"{rows[kind][c]:>16}" for c in COLUMNS))
    print(f"\n{seconds:.1f} s. Most common reasons for skipping:")
    for reason, count in reasons.most_common(10):
        print(f"{count:>6}  {reason}")


if __name__ == "__main__":
    main()
