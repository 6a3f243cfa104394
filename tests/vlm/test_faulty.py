import contextlib
import json

import pytest

from heven.core import Candidate
from heven.vlm import ChatVLM, ClientConfig, FaultConfig
from heven.vlm.backend import BackendError, ChatAnswer, ChatRequest
from heven.vlm.faulty import UNKNOWN_ID, FaultyBackend

KINDS = ("timeout", "http_429", "http_500", "malformed_json", "unknown_id", "slow")


class EchoBackend:
    model = "echo"
    realtime = False

    def complete(self, request, timeout_s):
        ids = [c["id"] for c in request.payload.get("candidates", [])]
        scores = [{"id": key, "score": 1.0} for key in ids]
        return ChatAnswer(json.dumps({"scores": scores}), 10, 5, 1.0)


def only(kind, **extra):
    return FaultConfig(**({k: 0.0 for k in KINDS} | {kind: 1.0} | extra))


REQUEST = ChatRequest("score", [], {}, {"candidates": [{"id": "a"}, {"id": "b"}]})


def test_no_faults_passes_answers_through():
    backend = FaultyBackend(EchoBackend(), FaultConfig(**{k: 0.0 for k in KINDS}))
    assert backend.complete(REQUEST, 5.0) == EchoBackend().complete(REQUEST, 5.0)
    assert sum(backend.counts.values()) == 0


@pytest.mark.parametrize(
    ("kind", "retryable_error"), [("timeout", True), ("http_429", True), ("http_500", True)]
)
def test_error_faults_raise_retryable_backend_errors(kind, retryable_error):
    backend = FaultyBackend(EchoBackend(), only(kind))
    with pytest.raises(BackendError) as caught:
        backend.complete(REQUEST, 5.0)
    assert caught.value.kind == kind and caught.value.retryable is retryable_error
    assert backend.counts[kind] == 1


def test_answer_faults_corrupt_delay_or_extend_the_answer():
    cut = FaultyBackend(EchoBackend(), only("malformed_json")).complete(REQUEST, 5.0)
    with pytest.raises(json.JSONDecodeError):
        json.loads(cut.text)
    extended = FaultyBackend(EchoBackend(), only("unknown_id")).complete(REQUEST, 5.0)
    assert UNKNOWN_ID in [s["id"] for s in json.loads(extended.text)["scores"]]
    slow = FaultyBackend(EchoBackend(), only("slow", slow_extra_s=2.0)).complete(REQUEST, 5.0)
    assert slow.latency_s == pytest.approx(3.0)
    with pytest.raises(BackendError, match="slow"):
        FaultyBackend(EchoBackend(), only("slow", slow_extra_s=9.0)).complete(REQUEST, 5.0)


def test_rates_are_respected_and_seeded():
    config = FaultConfig(seed=3)  # 5 % of each kind, 30 % in all
    runs = []
    for _ in range(2):
        backend = FaultyBackend(EchoBackend(), config)
        for _ in range(2000):
            with contextlib.suppress(BackendError):
                backend.complete(REQUEST, 10.0)
        runs.append(backend.counts)
    assert runs[0] == runs[1]
    assert set(runs[0]) == set(KINDS)
    assert sum(runs[0].values()) / 2000 == pytest.approx(0.30, abs=0.04)


def test_unknown_ids_are_repaired_by_the_client():
    vlm = ChatVLM(FaultyBackend(EchoBackend(), only("unknown_id")), ClientConfig())
    result = vlm.score("keys", [Candidate("a", "x"), Candidate("b", "y")])
    assert result.scores == {"a": 0.5, "b": 0.5}
    assert any(UNKNOWN_ID in r for r in result.repairs)
