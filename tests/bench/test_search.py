"""heven search helpers: which instance a query names, and the memory of a given SST file."""

import numpy as np
import pytest

from heven.bench.search import format_search, memory_from_sst, named_target
from heven.core import InputError


def test_the_query_names_the_instance_sharing_most_attribute_words(two_rooms):
    brown = two_rooms.object_by_id("wallet-brown")
    black = two_rooms.object_by_id("wallet-black")
    colour = brown.attributes["color"]
    assert named_target(two_rooms, f"find my {colour} wallet").id == brown.id
    assert named_target(two_rooms, f"my {black.attributes['color']} wallet").id == black.id
    assert named_target(two_rooms, "find my umbrella") is None


def test_a_query_naming_several_alike_is_scored_on_the_one_the_search_ended_by(two_rooms):
    brown = two_rooms.object_by_id("wallet-brown")
    black = two_rooms.object_by_id("wallet-black")
    for wallet in (brown, black):
        near = np.array(wallet.box.center[:2]) + np.array([0.3, 0.0])
        assert named_target(two_rooms, "find my wallet", near).id == wallet.id
    colour = brown.attributes["color"]  # a query that singles one out keeps it, wherever
    assert named_target(two_rooms, f"my {colour} wallet", np.array(black.box.center[:2])) is brown


def test_an_sst_without_its_exploration_is_refused(tmp_path):
    lone = tmp_path / "sst-L3.json"
    lone.write_text("{}")
    with pytest.raises(InputError, match=r"no exploration\.json beside it"):
        memory_from_sst(lone, 3)


def test_the_account_lists_each_decision_and_says_when_there_is_no_metric():
    record = {
        "query": "find my keys",
        "scene": "s",
        "method": "heven",
        "end_reason": "gave_up",
        "reason": "no keys found",
        "vlm_calls": 3,
        "tokens": 900,
        "metrics": None,
        "png": "p.png",
        "time": {"total": 12.0, "moving": 9.0, "waiting_vlm": 2.0, "verifying": 1.0},
        "decisions": [{"time": 1.0, "kind": "parse", "text": "target: keys"}],
    }
    text = format_search(record)
    assert "    1.0 s  parse     target: keys" in text
    assert "metrics: the query names no object of this scene" in text
    assert "waiting for the VLM 2.0" in text
