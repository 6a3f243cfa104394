"""Housekeep human placement annotations as a compact table of votes.

Housekeep (Kant et al., ECCV 2022, MIT license) asked ten annotators, for 269 objects and 128
room|receptacle pairs, whether the object belongs there ("correct"), is plausibly but untidily
left there ("misplaced"), or not. The table keeps, per object, the correct and misplaced votes
of every pair that got any. `scripts/build_housekeep_table.py` derives the packaged copy from
the shared `placements.csv`.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from heven.core import InputError
from heven.core.io import write_bytes_atomic

TABLE_FORMAT = "heven-housekeep-placements"
TABLE_VERSION = 1
PACKAGED_TABLE = "housekeep_placements.json"
ANNOTATORS = 10
CSV_COLUMNS = ("object", "room", "receptacle", "correct_votes", "misplaced_votes")


@dataclass(frozen=True)
class PlacementTable:
    """Votes per object and room|receptacle pair.

    objects: (O,) names; rooms: (R,); receptacles: (Q,); pairs: (P, 2) int indices into rooms
    and receptacles; correct, misplaced: (O, P) float votes out of ANNOTATORS.
    """

    objects: tuple[str, ...]
    rooms: tuple[str, ...]
    receptacles: tuple[str, ...]
    pairs: np.ndarray
    correct: np.ndarray
    misplaced: np.ndarray

    def weights(self, misplaced_weight: float) -> np.ndarray:
        """(O, P) plausibility in [0, 1]: (correct + w * misplaced) / ANNOTATORS."""
        return (self.correct + misplaced_weight * self.misplaced) / ANNOTATORS

    def to_dict(self) -> dict:
        rows = {}
        for i, name in enumerate(self.objects):
            nonzero = np.flatnonzero(self.correct[i] + self.misplaced[i])
            rows[name] = [
                [int(p), int(self.correct[i, p]), int(self.misplaced[i, p])] for p in nonzero
            ]
        return {
            "format": TABLE_FORMAT,
            "version": TABLE_VERSION,
            "source": "Housekeep (Kant et al., ECCV 2022), cos_eor/scripts/orm/amt_data/data.npy",
            "license": "MIT, Copyright (c) 2022 Yash Kant et al.; see HOUSEKEEP_LICENSE.txt",
            "rooms": list(self.rooms),
            "receptacles": list(self.receptacles),
            "pairs": self.pairs.tolist(),
            "objects": rows,
        }

    @classmethod
    def from_dict(cls, data: dict, source: str) -> PlacementTable:
        if data.get("format") != TABLE_FORMAT or data.get("version") != TABLE_VERSION:
            raise InputError(f"{source}: not a {TABLE_FORMAT} table of version {TABLE_VERSION}")
        objects = tuple(data["objects"])
        pairs = np.array(data["pairs"], dtype=np.int64).reshape(-1, 2)
        correct = np.zeros((len(objects), len(pairs)))
        misplaced = np.zeros_like(correct)
        for i, name in enumerate(objects):
            for pair, c, m in data["objects"][name]:
                correct[i, pair], misplaced[i, pair] = c, m
        return cls(
            objects, tuple(data["rooms"]), tuple(data["receptacles"]), pairs, correct, misplaced
        )

    def save(self, path: str | os.PathLike) -> None:
        """Write the table as compact JSON, atomically."""
        text = json.dumps(self.to_dict(), separators=(",", ":"))
        write_bytes_atomic(path, (text + "\n").encode("utf-8"))


def packaged_table() -> PlacementTable:
    """The table shipped in heven/vlm/data."""
    text = resources.files("heven.vlm").joinpath("data", PACKAGED_TABLE).read_text()
    return PlacementTable.from_dict(json.loads(text), PACKAGED_TABLE)


def table_from_csv(path: str | os.PathLike) -> PlacementTable:
    """The table of a Housekeep `placements.csv` (columns described in its README)."""
    path = Path(path)
    try:
        with path.open(newline="") as handle:
            reader = csv.DictReader(handle)
            missing = set(CSV_COLUMNS) - set(reader.fieldnames or ())
            if missing:
                raise InputError(f"{path}: missing columns {', '.join(sorted(missing))}")
            rows = list(reader)
    except OSError as error:
        raise InputError(f"{path}: cannot read Housekeep placements ({error.strerror})") from None
    objects = tuple(sorted({r["object"] for r in rows}))
    rooms = tuple(sorted({r["room"] for r in rows}))
    receptacles = tuple(sorted({r["receptacle"] for r in rows}))
    pair_list = sorted({(rooms.index(r["room"]), receptacles.index(r["receptacle"])) for r in rows})
    pair_index = {pair: i for i, pair in enumerate(pair_list)}
    object_index = {name: i for i, name in enumerate(objects)}
    correct = np.zeros((len(objects), len(pair_list)))
    misplaced = np.zeros_like(correct)
    for line, r in enumerate(rows, start=2):
        pair = pair_index[(rooms.index(r["room"]), receptacles.index(r["receptacle"]))]
        try:
            correct[object_index[r["object"]], pair] = int(r["correct_votes"])
            misplaced[object_index[r["object"]], pair] = int(r["misplaced_votes"])
        except ValueError:
            raise InputError(f"{path}: line {line}: votes are not integers") from None
    return PlacementTable(objects, rooms, receptacles, np.array(pair_list), correct, misplaced)


def load_table(placements: str) -> PlacementTable:
    """The packaged table for "packaged", else the table of the CSV at `placements`."""
    return packaged_table() if placements == "packaged" else table_from_csv(placements)
