"""The openai backend against a real model server (run by scripts/integration-vlm.sh).

Gemma 3 270M is a small base model, weak at reasoning: the tests check that every call comes
back within its deadline as a valid result or a clean failure, never an exception, and that
the server's token usage is read.
"""

import os
import time

import pytest

from heven.core import Candidate, ObjectView
from heven.vlm import ChatVLM, ClientConfig, OpenAIConfig
from heven.vlm.openai_backend import OpenAIBackend

URL = os.environ.get("HEVEN_VLM_INTEGRATION_URL")
pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(URL is None, reason="needs a model server: make test-integration"),
]
DEADLINE_S = 60.0
CANDIDATES = [
    Candidate("kitchen", "kitchen: counter, fridge, sink"),
    Candidate("bedroom", "bedroom: bed, nightstand with a lamp"),
    Candidate("garage", "garage: shelf, toolbox"),
]


@pytest.fixture(scope="module")
def vlm():
    model = os.environ.get("HEVEN_VLM_INTEGRATION_MODEL", "gemma3-270m")
    backend = OpenAIBackend(OpenAIConfig(base_url=URL, model=model))
    return ChatVLM(backend, ClientConfig(deadline_s=DEADLINE_S, attempt_timeout_s=30.0))


def test_score_answers_in_time_with_server_usage(vlm):
    started = time.monotonic()
    result = vlm.score("where are my keys?", CANDIDATES)
    assert time.monotonic() - started <= DEADLINE_S + 1.0
    print(f"score: ok={result.ok} {dict(result.scores)} {result.usage} error={result.error}")
    if result.ok:
        assert set(result.scores) == {c.id for c in CANDIDATES}
        assert sum(result.scores.values()) == pytest.approx(1.0)
    assert result.usage.input_tokens > 0


def test_verify_caption_and_parse_never_raise(vlm):
    for name, result in (
        ("verify", vlm.verify("my brown wallet", ObjectView("wallet", {"color": "brown"}))),
        ("caption", vlm.caption(["table: mug, plate", "chair"])),
        ("parse_query", vlm.parse_query("find my brown leather wallet")),
    ):
        print(f"{name}: {result}")
        assert result.usage.latency_s <= DEADLINE_S
        assert result.ok or result.error
