"""ChatVLM's deadlines, retries and failure results, against a scripted backend."""

import json

import pytest

from heven.core import Candidate, InputError
from heven.vlm import ChatVLM, ClientConfig
from heven.vlm.backend import BackendError, ChatAnswer

CANDIDATES = [Candidate("a", "kitchen"), Candidate("b", "bedroom")]
GOOD = json.dumps({"scores": [{"id": "a", "score": 1}, {"id": "b", "score": 3}]})


class ScriptedBackend:
    """Plays `steps` in order: a BackendError to raise, or (text, latency_s) to answer."""

    model = "scripted"
    realtime = False

    def __init__(self, *steps):
        self.steps = list(steps)
        self.timeouts = []

    def complete(self, request, timeout_s):
        self.timeouts.append(timeout_s)
        step = self.steps.pop(0)
        if isinstance(step, BackendError):
            raise step
        text, latency = step
        return ChatAnswer(text, 10, 5, latency)


def config(**overrides):
    values = {"deadline_s": 10.0, "attempt_timeout_s": 4.0, "backoff_base_s": 0.5, "seed": 7}
    return ClientConfig(**(values | overrides))


def test_success_reports_usage_and_latency():
    vlm = ChatVLM(ScriptedBackend((GOOD, 1.25)), config())
    result = vlm.score("keys", CANDIDATES)
    assert result.ok and result.scores == {"a": 0.25, "b": 0.75}
    assert (result.usage.input_tokens, result.usage.output_tokens) == (10, 5)
    assert result.usage.latency_s == pytest.approx(1.25)


def test_transient_errors_are_retried_with_seeded_jittered_backoff():
    steps = [BackendError("http_429", "x", True, 0.1), BackendError("http_500", "x", True, 0.1)]
    results = [
        ChatVLM(ScriptedBackend(*steps, (GOOD, 1.0)), config()).score("keys", CANDIDATES)
        for _ in range(2)
    ]
    assert all(r.ok for r in results)
    assert results[0].usage == results[1].usage  # same seed, same jitter
    # 0.1 + 0.1 + 1.0 of attempts; backoffs 0.5 * j0 and 1.0 * j1 with j in [0.5, 1.5)
    pauses = results[0].usage.latency_s - 1.2
    assert 0.25 + 0.5 <= pauses < 0.75 + 1.5


def test_malformed_then_good_answer_succeeds_and_tokens_add_up():
    vlm = ChatVLM(ScriptedBackend(('{"scores": [{"id"', 1.0), (GOOD, 1.0)), config())
    result = vlm.score("keys", CANDIDATES)
    assert result.ok and result.usage.input_tokens == 20


def test_non_retryable_error_fails_at_once():
    backend = ScriptedBackend(BackendError("http_401", "x", False), (GOOD, 1.0))
    result = ChatVLM(backend, config()).score("keys", CANDIDATES)
    assert not result.ok and result.scores == {} and "http_401" in result.error
    assert len(backend.steps) == 1


def test_deadline_bounds_the_call_and_attempt_timeouts():
    timeouts = [BackendError("timeout", "x", True, 4.0) for _ in range(4)]
    backend = ScriptedBackend(*timeouts)
    result = ChatVLM(backend, config(deadline_s=9.0, max_attempts=4)).score("keys", CANDIDATES)
    assert not result.ok and "timeout" in result.error
    assert result.usage.latency_s <= 9.0
    assert backend.timeouts[0] == 4.0 and all(t <= 4.0 for t in backend.timeouts)
    assert sum(backend.timeouts) <= 9.0


def test_an_answer_later_than_the_attempt_timeout_counts_as_timeout():
    result = ChatVLM(ScriptedBackend((GOOD, 5.0)), config(max_attempts=1)).score("keys", CANDIDATES)
    assert not result.ok and result.usage.latency_s == pytest.approx(4.0)


def test_trivial_and_bad_inputs():
    vlm = ChatVLM(ScriptedBackend(), config())
    assert vlm.score("keys", [Candidate("only", "kitchen")]).scores == {"only": 1.0}
    with pytest.raises(InputError):
        vlm.score("keys", [Candidate("a", "x"), Candidate("a", "y")])
    with pytest.raises(InputError):
        vlm.score("  ", CANDIDATES)
