"""Derive the offline VLM's packaged data from the shared Housekeep CSV.

Usage: python scripts/build_housekeep_table.py [PLACEMENTS_CSV]
(default: ../shared/data/housekeep/placements.csv next to the repository). Writes
src/heven/vlm/data/housekeep_placements.json, copies Housekeep's MIT license beside it, and
writes minilm_vocabulary.json: MiniLM embeddings of the table's names, so that loading the
offline model does not have to embed them.
"""

import shutil
import sys
from pathlib import Path

from heven.core import TARGET_CATEGORIES
from heven.vlm.offline.embedder import VOCABULARY_FILE, MiniLMEmbedder, save_vocabulary
from heven.vlm.offline.placements import PACKAGED_TABLE, table_from_csv
from heven.vlm.offline.vocabulary import normalize

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CSV = REPO.parent / "shared" / "data" / "housekeep" / "placements.csv"
DATA_DIR = REPO / "src" / "heven" / "vlm" / "data"


def main() -> None:
    source = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_CSV
    table = table_from_csv(source)
    table.save(DATA_DIR / PACKAGED_TABLE)
    shutil.copyfile(source.parent / "LICENSE", DATA_DIR / "HOUSEKEEP_LICENSE.txt")
    names = table.objects + table.rooms + table.receptacles + TARGET_CATEGORIES
    texts = list(dict.fromkeys(normalize(name) for name in names))
    save_vocabulary(DATA_DIR / VOCABULARY_FILE, texts, MiniLMEmbedder().embed(texts))
    print(f"{len(table.objects)} objects, {len(table.pairs)} pairs -> {DATA_DIR / PACKAGED_TABLE}")


if __name__ == "__main__":
    main()
