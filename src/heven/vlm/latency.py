"""The offline backend's latency model: seconds = base + per_token * (input + output tokens).

Fitted by least squares to the paper's Table 2 (per episode: HEVEN 16.4 s for 7.22k tokens,
3D-Mem 73.2 s for 37.28k, UniGoal 39.8 s for 12.52k). Table 2 gives no call counts, so the fit
assumes calls per episode from each method's description: HEVEN 8 (query parsing, room, area
and pillar pruning with k = 2, a few on-the-move verifications), 3D-Mem 4 (blocking rounds of
8 candidates), UniGoal 20 (a query at each decision step). The fit gives 0.753 s per call and
1.877 ms per token; it reproduces the rows as 19.6 s, 73.0 s and 38.6 s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class EpisodeCost:
    """One row of Table 2: a method's VLM seconds and tokens per episode, and assumed calls."""

    method: str
    seconds: float
    tokens: float
    calls: float


TABLE_2: tuple[EpisodeCost, ...] = (
    EpisodeCost("HEVEN", 16.4, 7220.0, 8.0),
    EpisodeCost("3D-Mem", 73.2, 37280.0, 4.0),
    EpisodeCost("UniGoal", 39.8, 12520.0, 20.0),
)


@dataclass(frozen=True, slots=True)
class LatencyModel:
    """Seconds one VLM call takes: `base_s` per call plus `per_token_s` per token in and out."""

    base_s: float = 0.7533
    per_token_s: float = 0.0018773

    def seconds(self, input_tokens: int, output_tokens: int) -> float:
        return self.base_s + self.per_token_s * (input_tokens + output_tokens)


def fit_latency_model(rows: Sequence[EpisodeCost] = TABLE_2) -> LatencyModel:
    """Least-squares (base_s, per_token_s) over per-episode totals: s = base*calls + k*tokens."""
    design = np.array([[row.calls, row.tokens] for row in rows])
    seconds = np.array([row.seconds for row in rows])
    (base, per_token), *_ = np.linalg.lstsq(design, seconds, rcond=None)
    return LatencyModel(float(base), float(per_token))
