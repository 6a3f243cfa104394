"""Derive the packaged Housekeep placement table from the shared CSV.

Usage: python scripts/build_housekeep_table.py [PLACEMENTS_CSV]
(default: ../shared/data/housekeep/placements.csv next to the repository). Writes
src/heven/vlm/data/housekeep_placements.json and copies Housekeep's MIT license beside it.
"""

import shutil
import sys
from pathlib import Path

from heven.vlm.offline.placements import PACKAGED_TABLE, table_from_csv

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CSV = REPO.parent / "shared" / "data" / "housekeep" / "placements.csv"
DATA_DIR = REPO / "src" / "heven" / "vlm" / "data"


def main() -> None:
    source = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_CSV
    table = table_from_csv(source)
    table.save(DATA_DIR / PACKAGED_TABLE)
    shutil.copyfile(source.parent / "LICENSE", DATA_DIR / "HOUSEKEEP_LICENSE.txt")
    print(f"{len(table.objects)} objects, {len(table.pairs)} pairs -> {DATA_DIR / PACKAGED_TABLE}")


if __name__ == "__main__":
    main()
