"""The offline chat backend: answers each request as JSON from the offline reasoner.

It counts the tokens of the prompt a real model would have been sent and of its JSON answer,
and reports the latency model's seconds for them (simulated; `realtime` is False).
"""

from __future__ import annotations

import json
import logging
import time
from typing import Any

from heven.core import InputError
from heven.vlm.backend import BackendError, ChatAnswer, ChatRequest
from heven.vlm.config import OfflineConfig
from heven.vlm.offline.commonsense import Commonsense
from heven.vlm.offline.embedder import MiniLMEmbedder, packaged_vocabulary
from heven.vlm.offline.placements import load_table
from heven.vlm.offline.reasoner import OfflineReasoner
from heven.vlm.tokens import message_tokens, text_tokens

logger = logging.getLogger(__name__)

MODEL_NAME = "heven-offline-minilm-housekeep-v1"


def load_reasoner(config: OfflineConfig) -> OfflineReasoner:
    """The embedder, the placement table and the reasoner over them."""
    started = time.perf_counter()
    embedder = MiniLMEmbedder(config.threads)
    vocabulary = packaged_vocabulary()
    if vocabulary is not None:
        embedder.remember(*vocabulary)
    commonsense = Commonsense(
        load_table(config.placements),
        embedder,
        config.misplaced_weight,
        config.neighbours,
        config.neighbour_temperature,
        config.match_temperature,
    )
    logger.info("offline VLM loaded in %.2f s", time.perf_counter() - started)
    return OfflineReasoner(commonsense, config)


class OfflineBackend:
    """A `ChatBackend` whose answers come from `OfflineReasoner`."""

    model = MODEL_NAME
    realtime = False

    def __init__(self, config: OfflineConfig | None = None) -> None:
        self.config = config or OfflineConfig()
        self.reasoner = load_reasoner(self.config)

    def complete(self, request: ChatRequest, timeout_s: float) -> ChatAnswer:
        text = json.dumps(self._answer(request.operation, request.payload))
        input_tokens = message_tokens(request.messages, request.image_sizes)
        output_tokens = text_tokens(text)
        latency = self.config.latency.seconds(input_tokens, output_tokens)
        if latency > timeout_s:
            raise BackendError("timeout", f"modelled {latency:.2f} s", True, timeout_s)
        return ChatAnswer(text, input_tokens, output_tokens, latency)

    def _answer(self, operation: str, payload: dict[str, Any]) -> dict[str, Any]:
        reasoner = self.reasoner
        if operation == "score":
            candidates = payload["candidates"]
            scores = reasoner.score(payload["query"], [c["text"] for c in candidates])
            return {
                "scores": [
                    {"id": c["id"], "score": round(float(s), 6)}
                    for c, s in zip(candidates, scores, strict=True)
                ]
            }
        if operation == "verify":
            is_target, confidence = reasoner.verify(
                payload["query"], payload["label"], payload["attributes"]
            )
            return {"is_target": is_target, "confidence": round(confidence, 4)}
        if operation == "caption":
            return {"caption": reasoner.caption(payload["children"])}
        if operation == "parse_query":
            category, attributes = reasoner.parse_query(payload["query"])
            return {
                "category": category,
                **{k: "" for k in ("color", "material", "detail")},
                **attributes,
            }
        raise InputError(f"the offline VLM has no operation {operation!r}")
