"""`ChatVLM`: the `core.VLM` protocol over any chat backend, with deadlines and retries.

Each operation renders its versioned prompt, sends it to the backend, and reads the JSON
answer (repairing what can be repaired). A failed attempt (timeout, HTTP 429/5xx, broken
connection, malformed answer) is retried after an exponential backoff with seeded jitter while
the call's deadline allows; after that the call returns a result with `error` set, never an
exception, so the search can fall back to the last scores or to uniform.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np

from heven.core import (
    Candidate,
    Caption,
    InputError,
    ObjectView,
    ParsedQuery,
    Scores,
    Usage,
    Verification,
)
from heven.vlm import answers, prompts
from heven.vlm.backend import BackendError, ChatAnswer, ChatBackend, ChatRequest
from heven.vlm.config import ClientConfig
from heven.vlm.schemas import SCHEMAS

logger = logging.getLogger(__name__)

T = TypeVar("T")

#: An attempt is not started with less than this many seconds left before the deadline.
MIN_ATTEMPT_S = 0.05
#: A realtime attempt is abandoned this long after its timeout if the backend has not returned.
ABANDON_GRACE_S = 0.05


class ChatVLM:
    """A `core.VLM` answering through `backend` under the deadlines and retries of `config`."""

    def __init__(self, backend: ChatBackend, config: ClientConfig | None = None) -> None:
        self.backend = backend
        self.config = config or ClientConfig()
        self._rng = np.random.default_rng(self.config.seed)

    def parse_query(self, query: str) -> ParsedQuery:
        query = _checked_query(query)
        request = ChatRequest(
            "parse_query",
            prompts.parse_query_messages(query),
            SCHEMAS["parse_query"],
            {"query": query},
            max_output_tokens=128,
        )
        parsed, usage, error = self._call(request, answers.read_parsed_query)
        category, attributes = parsed if parsed else ("", {})
        return ParsedQuery(query, category, attributes, usage, error)

    def score(self, query: str, candidates: Sequence[Candidate]) -> Scores:
        """Scores of `candidates` (unique ids); one or no candidate is answered without a call."""
        query = _checked_query(query)
        ids = [c.id for c in candidates]
        if len(set(ids)) != len(ids):
            raise InputError("candidate ids must be unique")
        if len(ids) <= 1:
            return Scores({key: 1.0 for key in ids})
        detail = self.config.image_detail
        request = ChatRequest(
            "score",
            prompts.score_messages(query, candidates, detail),
            SCHEMAS["score"],
            {"query": query, "candidates": [{"id": c.id, "text": c.text} for c in candidates]},
            tuple((im.width, im.height) for c in candidates for im in c.images),
            max_output_tokens=32 + 16 * len(ids),
        )
        repaired, usage, error = self._call(request, lambda a: answers.repair_scores(a, ids))
        if repaired is None:
            return Scores({}, usage, error)
        scores, repairs = repaired
        if repairs:
            logger.info("repaired a score answer: %s", "; ".join(repairs))
        return Scores(scores, usage, None, repairs)

    def verify(self, query: str, view: ObjectView) -> Verification:
        query = _checked_query(query)
        request = ChatRequest(
            "verify",
            prompts.verify_messages(query, view, self.config.image_detail),
            SCHEMAS["verify"],
            {"query": query, "label": view.label, "attributes": dict(view.attributes)},
            ((view.crop.width, view.crop.height),) if view.crop else (),
            max_output_tokens=32,
        )
        verdict, usage, error = self._call(request, answers.read_verification)
        is_target, confidence = verdict if verdict else (False, 0.0)
        return Verification(is_target, confidence, usage, error)

    def caption(self, children: Sequence[str]) -> Caption:
        children = [str(child) for child in children]
        request = ChatRequest(
            "caption",
            prompts.caption_messages(children),
            SCHEMAS["caption"],
            {"children": children},
            max_output_tokens=64,
        )
        text, usage, error = self._call(request, answers.read_caption)
        return Caption(text or "", usage, error)

    def _backoff_s(self, attempt: int) -> float:
        config = self.config
        delay = min(config.backoff_max_s, config.backoff_base_s * 2.0**attempt)
        return delay * (0.5 + float(self._rng.random()))

    def _attempt(self, request: ChatRequest, timeout: float) -> ChatAnswer:
        """One backend call; a realtime one runs in a daemon thread that is abandoned if it
        outlives `timeout`, so no SDK or network stall can hold the caller past it."""
        if not self.backend.realtime:
            return self.backend.complete(request, timeout)
        outcome: dict[str, Any] = {}

        def run() -> None:
            try:
                outcome["answer"] = self.backend.complete(request, timeout)
            except BaseException as error:
                outcome["error"] = error

        worker = threading.Thread(target=run, name="heven-vlm-attempt", daemon=True)
        worker.start()
        worker.join(timeout + ABANDON_GRACE_S)
        if worker.is_alive():
            raise BackendError("timeout", "no answer within the attempt timeout", True, timeout)
        if "error" in outcome:
            raise outcome["error"]
        return outcome["answer"]

    def _spent(self, spent: float, call_started: float) -> float:
        """`spent`, and for a realtime backend at least the wall time since `call_started`."""
        return max(spent, time.monotonic() - call_started) if self.backend.realtime else spent

    def _took(self, started: float, reported_s: float) -> float:
        if self.backend.realtime:
            return max(time.monotonic() - started, reported_s)
        return reported_s

    def _call(
        self, request: ChatRequest, read: Callable[[dict[str, Any]], T]
    ) -> tuple[T | None, Usage, str | None]:
        """(value, usage, None) on success, (None, usage, reason) once attempts or time run out.

        Time spent is what the backend reports (modelled seconds for the offline model, the
        recorded seconds for a replay), and for a realtime backend at least the wall time
        since the call began.
        """
        deadline = self.config.deadline_s
        call_started = time.monotonic()
        spent, input_tokens, output_tokens = 0.0, 0, 0
        reason = "no attempt fitted in the deadline"
        images = len(request.image_sizes)
        for attempt in range(self.config.max_attempts):
            spent = self._spent(spent, call_started)
            remaining = deadline - spent
            if remaining < MIN_ATTEMPT_S:
                break
            timeout = min(self.config.attempt_timeout_s, remaining)
            started = time.monotonic()
            try:
                answer = self._attempt(request, timeout)
            except BackendError as error:
                spent += min(timeout, self._took(started, error.elapsed_s))
                reason, retryable = str(error), error.retryable
            except Exception as error:  # a backend bug must not kill the search either
                logger.exception("%s: unexpected backend failure", request.operation)
                spent += min(timeout, self._took(started, 0.0))
                reason, retryable = f"unexpected {type(error).__name__}: {error}", False
            else:
                took = self._took(started, answer.latency_s)
                input_tokens += answer.input_tokens
                output_tokens += answer.output_tokens
                if took > timeout:
                    spent += timeout
                    reason, retryable = "timeout: the answer came too late", True
                else:
                    spent += took
                    try:
                        value = read(answers.parse_json_object(answer.text))
                    except answers.MalformedAnswer as error:
                        reason, retryable = f"malformed: {error}", True
                    else:
                        spent = self._spent(spent, call_started)
                        return value, Usage(input_tokens, output_tokens, images, spent), None
            logger.warning("%s attempt %d failed: %s", request.operation, attempt + 1, reason)
            if not retryable or attempt + 1 == self.config.max_attempts:
                break
            pause = min(self._backoff_s(attempt), max(0.0, deadline - spent - MIN_ATTEMPT_S))
            if self.backend.realtime:
                time.sleep(pause)
            spent += pause
        usage = Usage(input_tokens, output_tokens, images, self._spent(spent, call_started))
        return None, usage, f"{request.operation} failed: {reason}"


def _checked_query(query: str) -> str:
    if not isinstance(query, str) or not query.strip():
        raise InputError("the query must be a non-empty string")
    return query.strip()
