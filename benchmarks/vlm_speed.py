"""Speed of the offline VLM: model load, and scoring 20 candidates cold and warm.

Cold: 20 candidates whose texts the embedder has never seen (every phrase is embedded).
Warm: the same candidates again (phrases cached, as the SST's node texts are across calls).
Household: 20 pillar texts of furniture and everyday objects, first seen by this process, as
an SST's pillars are (their names are mostly in the vocabulary shipped with the model).
Usage: .venv/bin/python benchmarks/vlm_speed.py  (HF_HUB_OFFLINE=1 makes no difference:
nothing is downloaded)
"""

from __future__ import annotations

import statistics
import time

from heven.core import Candidate
from heven.vlm import ChatVLM
from heven.vlm.offline.backend import OfflineBackend

REPEATS = 5


def candidates(run: int) -> list[Candidate]:
    return [
        Candidate(f"p{i}", f"cabinet {run}-{i}: gadget {run}-{i}, ornament {i}, lamp")
        for i in range(20)
    ]


FURNITURE = ("side table", "dresser", "desk", "counter", "shelving unit", "coffee table", "bed")
THINGS = ("remote control", "vase", "book", "cup", "lamp", "bowl", "plant", "laptop", "box")


def household(run: int) -> list[Candidate]:
    """20 pillar texts "<furniture>: <thing>, <thing>", a different mix for each run."""
    return [
        Candidate(
            f"h{i}",
            f"{FURNITURE[(i + run) % len(FURNITURE)]}: {THINGS[(i * 2 + run) % len(THINGS)]}, "
            f"{THINGS[(i * 3 + 2 * run + 1) % len(THINGS)]}",
        )
        for i in range(20)
    ]


def main() -> None:
    started = time.perf_counter()
    vlm = ChatVLM(OfflineBackend())
    load = time.perf_counter() - started
    started = time.perf_counter()
    vlm.parse_query("warm up the tokenizer")  # loads the o200k encoding for token counts
    first_call = time.perf_counter() - started
    started = time.perf_counter()
    vlm.score("find my keys", household(0))
    first_household = time.perf_counter() - started
    cold, warm = [], []
    for run in range(REPEATS):
        batch = candidates(run)
        started = time.perf_counter()
        vlm.score("my keys", batch)
        cold.append(time.perf_counter() - started)
        started = time.perf_counter()
        vlm.score("my wallet", batch)
        warm.append(time.perf_counter() - started)
    print(f"model load {load:.2f} s; first call (loads the o200k encoding) {first_call:.2f} s")
    print(f"score 20 candidates, cold: median {statistics.median(cold) * 1e3:.0f} ms")
    print(f"score 20 candidates, warm: median {statistics.median(warm) * 1e3:.1f} ms")
    print(f"score 20 household pillars, first seen: {first_household * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
