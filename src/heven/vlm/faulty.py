"""Fault injection around any chat backend, for reliability tests.

Per attempt, one fault kind (or none) is drawn from a Generator seeded by the config, at the
configured rates: "timeout" (the attempt uses its whole timeout), "http_429" and "http_500"
(the server refuses), "malformed_json" (the answer is cut in half), "unknown_id" (a score
answer gains an id that was not offered) and "slow" (the answer arrives `slow_extra_s` later,
a timeout if that is past the attempt's timeout). Injected delays are charged to the attempt's
time (`elapsed_s`, `latency_s`), not slept. `counts` tallies each injected kind.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from collections import Counter

import numpy as np

from heven.vlm.backend import BackendError, ChatAnswer, ChatBackend, ChatRequest
from heven.vlm.config import FaultConfig

logger = logging.getLogger(__name__)

#: Simulated seconds an HTTP error response takes.
ERROR_RESPONSE_S = 0.05
UNKNOWN_ID = "not-offered"


class FaultyBackend:
    """A `ChatBackend` that injects faults into `inner` at the rates of `config`."""

    def __init__(self, inner: ChatBackend, config: FaultConfig | None = None) -> None:
        self.inner = inner
        self.config = config or FaultConfig()
        self.counts: Counter[str] = Counter()
        self._rng = np.random.default_rng(self.config.seed)
        self._kinds = list(self.config.rates)
        self._bounds = np.cumsum(list(self.config.rates.values()))

    @property
    def model(self) -> str:
        return self.inner.model

    @property
    def realtime(self) -> bool:
        return self.inner.realtime

    def _draw(self) -> str | None:
        index = int(np.searchsorted(self._bounds, self._rng.random(), side="right"))
        return self._kinds[index] if index < len(self._kinds) else None

    def _inject(self, kind: str) -> None:
        self.counts[kind] += 1
        logger.info("injected fault: %s", kind)

    def complete(self, request: ChatRequest, timeout_s: float) -> ChatAnswer:
        kind = self._draw()
        if kind == "unknown_id" and request.operation != "score":
            kind = None
        if kind == "timeout":
            self._inject(kind)
            raise BackendError("timeout", "injected", True, timeout_s)
        if kind in ("http_429", "http_500"):
            self._inject(kind)
            raise BackendError(kind, "injected", True, ERROR_RESPONSE_S)
        answer = self.inner.complete(request, timeout_s)
        if kind is None:
            return answer
        self._inject(kind)
        if kind == "malformed_json":
            return dataclasses.replace(answer, text=answer.text[: len(answer.text) // 2])
        if kind == "unknown_id":
            payload = json.loads(answer.text)
            payload["scores"].append({"id": UNKNOWN_ID, "score": 0.9})
            return dataclasses.replace(answer, text=json.dumps(payload))
        latency = answer.latency_s + self.config.slow_extra_s
        if latency > timeout_s:
            raise BackendError(
                "timeout", f"injected slow answer ({latency:.1f} s)", True, timeout_s
            )
        return dataclasses.replace(answer, latency_s=latency)
