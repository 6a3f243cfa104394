"""The openai backend against a real HTTP server on 127.0.0.1 (see conftest.ChatServer)."""

import logging
import time

import pytest

from heven.core import Candidate, ObjectView, VLMImage
from heven.vlm import ChatVLM, ClientConfig, FaultConfig, OpenAIConfig
from heven.vlm.faulty import FaultyBackend
from heven.vlm.openai_backend import OpenAIBackend

SECRET = "sk-test-not-a-real-key-42"
CANDIDATES = [Candidate("a", "kitchen"), Candidate("b", "bedroom"), Candidate("c", "garage")]


def vlm_for(server, structured="auto", **client):
    backend = OpenAIBackend(
        OpenAIConfig(
            base_url=server.url, model="fake-4o", api_key=SECRET, structured_output=structured
        )
    )
    values = {"deadline_s": 3.0, "attempt_timeout_s": 1.0, "backoff_base_s": 0.01, "seed": 1}
    return ChatVLM(backend, ClientConfig(**(values | client)))


def test_structured_scores_usage_and_auth(chat_server):
    result = vlm_for(chat_server).score("keys", CANDIDATES)
    assert result.ok
    assert result.scores == pytest.approx({"a": 6 / 11, "b": 3 / 11, "c": 2 / 11})
    assert (result.usage.input_tokens, result.usage.output_tokens) == (100, 20)
    sent = chat_server.requests[0]
    assert sent["model"] == "fake-4o" and sent["max_tokens"] > 0
    assert sent["response_format"]["type"] == "json_schema"
    assert sent["response_format"]["json_schema"]["schema"]["required"] == ["scores"]
    assert chat_server.headers[0]["authorization"] == f"Bearer {SECRET}"


def test_other_operations_over_the_wire(chat_server):
    vlm = vlm_for(chat_server)
    assert vlm.verify("my wallet", ObjectView("wallet", {"color": "brown"})).confidence == 0.9
    assert vlm.caption(["table: mug"]).text == "a table with a mug"
    assert vlm.parse_query("where are my keys").category == "keys"


def test_images_travel_as_data_urls(chat_server):
    crop = VLMImage.from_rgb(__import__("numpy").zeros((8, 8, 3), "uint8"))
    vlm_for(chat_server, image_detail="high").verify("keys", ObjectView("keys", {}, crop))
    part = chat_server.requests[0]["messages"][1]["content"][1]
    assert part["image_url"]["url"].startswith("data:image/png;base64,iVBORw0KGgo")
    assert part["image_url"]["detail"] == "high"


@pytest.mark.parametrize("refusal", ["400_schema", "500_schema"])
def test_json_object_fallback_when_schema_is_refused(chat_server, refusal):
    chat_server.script = [refusal]
    vlm = vlm_for(chat_server)
    assert vlm.score("keys", CANDIDATES).ok
    assert vlm.score("keys", CANDIDATES).ok
    kinds = [r["response_format"]["type"] for r in chat_server.requests]
    assert kinds == ["json_schema", "json_object", "json_object"]


def test_429_and_500_are_retried(chat_server):
    chat_server.script = ["429", "500"]
    result = vlm_for(chat_server).score("keys", CANDIDATES)
    assert result.ok and len(chat_server.requests) == 3
    assert all(r["response_format"]["type"] == "json_schema" for r in chat_server.requests)


@pytest.mark.parametrize("fault", ["cut", "half_body", "half_json"])
def test_a_body_cut_in_half_is_retried(chat_server, fault):
    chat_server.script = [fault]
    result = vlm_for(chat_server).score("keys", CANDIDATES)
    assert result.ok and len(chat_server.requests) == 2


def test_missing_usage_is_counted_locally(chat_server):
    chat_server.script = ["no_usage"]
    result = vlm_for(chat_server, deadline_s=20.0, attempt_timeout_s=10.0).score("keys", CANDIDATES)
    assert result.ok and result.usage.input_tokens > 100


def test_auth_error_is_not_retried_and_key_is_never_logged(chat_server, caplog):
    chat_server.script = ["401"]
    with caplog.at_level(logging.DEBUG):
        result = vlm_for(chat_server).score("keys", CANDIDATES)
    assert not result.ok and "http_401" in result.error
    assert len(chat_server.requests) == 1
    assert SECRET not in caplog.text and SECRET not in result.error


def test_slow_answers_end_at_the_deadline(chat_server):
    vlm = vlm_for(chat_server, deadline_s=1.2, attempt_timeout_s=0.5)
    assert vlm.score("keys", CANDIDATES).ok  # warm the SDK up (its first call imports a lot)
    chat_server.script = ["slow:2.0"] * 5
    started = time.monotonic()
    result = vlm.score("keys", CANDIDATES)
    elapsed = time.monotonic() - started
    assert not result.ok and "timeout" in result.error
    assert elapsed < 1.2 + 0.5  # the deadline, plus slack for thread wake-ups on a busy machine
    assert 1.0 < result.usage.latency_s <= elapsed


def test_thirty_percent_faults_every_call_answers_within_its_deadline(chat_server, caplog):
    """100 scoring calls through 30 % injected faults (5 % of each kind) on a real server."""
    deadline = 2.0
    vlm = vlm_for(chat_server, deadline_s=deadline, attempt_timeout_s=0.6)
    vlm.backend = FaultyBackend(vlm.backend, FaultConfig(seed=11, slow_extra_s=1.0))
    walls, results = [], []
    with caplog.at_level(logging.INFO, logger="heven.vlm.faulty"):
        for _ in range(100):
            started = time.monotonic()
            results.append(vlm.score("keys", CANDIDATES))
            walls.append(time.monotonic() - started)
    counts = vlm.backend.counts
    assert set(counts) == {
        "timeout",
        "http_429",
        "http_500",
        "malformed_json",
        "unknown_id",
        "slow",
    }
    for kind, count in counts.items():
        assert caplog.text.count(f"injected fault: {kind}\n") == count
    assert max(walls) < deadline
    assert max(r.usage.latency_s for r in results) <= deadline
    assert sum(r.ok for r in results) >= 95
    assert all(set(r.scores) == {"a", "b", "c"} for r in results if r.ok)
