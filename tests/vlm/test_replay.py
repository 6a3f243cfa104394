import json

import pytest

from heven.core import Candidate
from heven.vlm import ReplayConfig, VLMConfig, make_vlm
from heven.vlm.backend import ChatAnswer, ChatRequest
from heven.vlm.replay import ReplayBackend, append_record, read_cassette, request_key

CANDIDATES = [Candidate("a", "kitchen"), Candidate("b", "bedroom: bed, nightstand")]


class CountingBackend:
    model = "counting"
    realtime = False

    def __init__(self):
        self.calls = 0

    def complete(self, request, timeout_s):
        self.calls += 1
        scores = [{"id": c["id"], "score": 1.0 + self.calls} for c in request.payload["candidates"]]
        return ChatAnswer(json.dumps({"scores": scores}), 7, 3, 0.123456789)


def request(text):
    return ChatRequest("score", [{"role": "user", "content": text}], {}, {"candidates": []})


def test_key_depends_on_model_messages_and_parameters():
    base = request("hi")
    assert request_key("m", base) == request_key("m", request("hi"))
    assert request_key("m", base) != request_key("n", base)
    assert request_key("m", base) != request_key("m", request("hi!"))


def test_record_then_replay_is_bit_identical(tmp_path):
    cassette = tmp_path / "run.jsonl"
    inner = CountingBackend()
    recorder = ReplayBackend(ReplayConfig(str(cassette), "record"), "counting", lambda: inner)
    answer = recorder.complete(request("hi"), 1.0)
    replayer = ReplayBackend(ReplayConfig(str(cassette), "replay"), "counting", lambda: 1 / 0)
    assert replayer.complete(request("hi"), 1.0) == answer
    assert cassette.read_bytes().count(b"\n") == 1


def test_replay_or_record_records_only_misses(tmp_path):
    cassette = tmp_path / "run.jsonl"
    inner = CountingBackend()
    backend = ReplayBackend(
        ReplayConfig(str(cassette), "replay_or_record"), "counting", lambda: inner
    )
    first = backend.complete(request("a"), 1.0)
    assert backend.complete(request("a"), 1.0) == first
    backend.complete(request("b"), 1.0)
    assert inner.calls == 2 and len(read_cassette(cassette)) == 2


def test_torn_last_line_is_skipped(tmp_path):
    cassette = tmp_path / "run.jsonl"
    append_record(cassette, "k1", "m", ChatAnswer("{}", 1, 1, 0.5))
    with cassette.open("a") as handle:
        handle.write('{"version": 1, "key": "k2", "te')
    assert list(read_cassette(cassette)) == ["k1"]


def test_replay_run_of_the_offline_vlm_repeats_exactly_and_misses_fail_cleanly(tmp_path):
    cassette = str(tmp_path / "offline.jsonl")
    recorded = make_vlm("replay", VLMConfig(replay=ReplayConfig(cassette, "record"))).score(
        "keys", CANDIDATES
    )
    replay = make_vlm("replay", VLMConfig(replay=ReplayConfig(cassette, "replay")))
    assert replay.score("keys", CANDIDATES) == recorded
    missed = replay.score("my wallet", CANDIDATES)
    assert not missed.ok and "replay_miss" in missed.error
    assert missed.usage.latency_s == pytest.approx(0.0, abs=0.05)
