"""Record and replay: a cassette of answers, so a run on a paid model repeats for free.

The cassette is JSON lines, one recorded answer per line, keyed by the sha256 of the model
name, the messages and the request parameters. Modes: "record" asks the inner backend always
and appends; "replay" answers only from the cassette (a missing key is a non-retryable
failure); "replay_or_record" replays what it has and records the rest. A replayed answer
(text, token counts, latency) is bit-identical to the recorded one. Each line is appended with
one write under an exclusive lock and flushed to disk, so concurrent recorders and a crash
leave only whole lines; a torn last line is skipped on reading.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path

from heven.core import InputError
from heven.vlm.backend import BackendError, ChatAnswer, ChatBackend, ChatRequest
from heven.vlm.config import ReplayConfig

logger = logging.getLogger(__name__)

CASSETTE_VERSION = 1


def request_key(model: str, request: ChatRequest) -> str:
    """sha256 of the model, the messages and the parameters that shape the answer."""
    material = {
        "model": model,
        "messages": request.messages,
        "params": {
            "operation": request.operation,
            "schema": request.schema,
            "max_output_tokens": request.max_output_tokens,
        },
    }
    blob = json.dumps(material, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def read_cassette(path: Path) -> dict[str, ChatAnswer]:
    """Recorded answers by key; the first record of a key wins."""
    answers: dict[str, ChatAnswer] = {}
    if not path.exists():
        return answers
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        try:
            record = json.loads(line)
            if record["version"] != CASSETTE_VERSION:
                raise InputError(f"{path}: line {number}: cassette version {record['version']}")
            answer = ChatAnswer(
                record["text"], record["input_tokens"], record["output_tokens"], record["latency_s"]
            )
        except (json.JSONDecodeError, KeyError, TypeError):
            logger.warning("%s: line %d is not a whole record; skipped", path, number)
            continue
        answers.setdefault(record["key"], answer)
    return answers


def append_record(path: Path, key: str, model: str, answer: ChatAnswer) -> None:
    """Append one record as a single locked write, flushed to disk."""
    record = {
        "version": CASSETTE_VERSION,
        "key": key,
        "model": model,
        "text": answer.text,
        "input_tokens": answer.input_tokens,
        "output_tokens": answer.output_tokens,
        "latency_s": answer.latency_s,
    }
    line = (json.dumps(record, ensure_ascii=False, separators=(",", ":")) + "\n").encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


class ReplayBackend:
    """A `ChatBackend` answering from a cassette, recording through an inner backend.

    `model` names the inner backend's model (it is part of every key); `make_inner` builds
    that backend on first need, so a pure replay never loads a model or needs an API key.
    `realtime` says whether recording goes to a realtime backend (then retries really wait);
    replayed answers report their recorded latency.
    """

    def __init__(
        self,
        config: ReplayConfig,
        model: str,
        make_inner: Callable[[], ChatBackend],
        realtime: bool = False,
    ) -> None:
        self.config = config
        self.model = model
        self.realtime = realtime and config.mode != "replay"
        self.path = Path(config.cassette)
        self._make_inner = make_inner
        self._inner: ChatBackend | None = None
        self._answers = read_cassette(self.path)

    def complete(self, request: ChatRequest, timeout_s: float) -> ChatAnswer:
        key = request_key(self.model, request)
        if self.config.mode != "record" and key in self._answers:
            return self._answers[key]
        if self.config.mode == "replay":
            raise BackendError("replay_miss", f"request {key[:12]} not in {self.path}", False)
        if self._inner is None:
            self._inner = self._make_inner()
        answer = self._inner.complete(request, timeout_s)
        append_record(self.path, key, self.model, answer)
        self._answers.setdefault(key, answer)
        return answer
