import math

import pytest

from heven.vlm.answers import (
    MalformedAnswer,
    parse_json_object,
    read_caption,
    read_parsed_query,
    read_verification,
    repair_scores,
)


def test_parse_json_object_tolerates_fences_and_prose():
    assert parse_json_object('Sure!\n```json\n{"a": 1}\n```') == {"a": 1}
    with pytest.raises(MalformedAnswer):
        parse_json_object('{"scores": [{"id": "a", "sco')
    with pytest.raises(MalformedAnswer):
        parse_json_object("no json here")


def test_clean_scores_are_normalized():
    scores, repairs = repair_scores(
        {"scores": [{"id": "a", "score": 3}, {"id": "b", "score": 1}]}, ["a", "b"]
    )
    assert scores == {"a": 0.75, "b": 0.25}
    assert repairs == ()


def test_unknown_ids_dropped_missing_filled_bad_values_zeroed():
    answer = {
        "scores": [
            {"id": "a", "score": 2.0},
            {"id": "zzz", "score": 100.0},
            {"id": "b", "score": float("nan")},
            {"id": "c", "score": -1},
        ]
    }
    scores, repairs = repair_scores(answer, ["a", "b", "c", "d"])
    assert scores == {"a": 1.0, "b": 0.0, "c": 0.0, "d": 0.0}
    assert len(repairs) == 4  # unknown id, NaN, negative, missing d


def test_mapping_form_duplicates_and_all_zero_become_uniform():
    scores, _ = repair_scores({"scores": {"a": 0, "b": "0"}}, ["a", "b"])
    assert scores == {"a": 0.5, "b": 0.5}
    scores, repairs = repair_scores(
        {"scores": [{"id": "a", "score": 1}, {"id": "a", "score": 3}, {"id": "b", "score": 1}]},
        ["a", "b"],
    )
    assert scores == {"a": 0.75, "b": 0.25}
    assert any("duplicate" in r for r in repairs)


def test_answer_without_an_offered_id_is_rejected():
    with pytest.raises(MalformedAnswer):
        repair_scores({"scores": [{"id": "x", "score": 1}]}, ["a", "b"])
    with pytest.raises(MalformedAnswer):
        repair_scores({"ranking": ["a"]}, ["a"])


def test_verification_caption_and_query_readers():
    assert read_verification({"is_target": "true", "confidence": 1.7}) == (True, 1.0)
    with pytest.raises(MalformedAnswer):
        read_verification({"is_target": True, "confidence": math.inf})
    assert read_caption({"caption": " a  table\nwith a mug "}) == "a table with a mug"
    with pytest.raises(MalformedAnswer):
        read_caption({"caption": ""})
    assert read_parsed_query({"category": "Wallet", "color": "brown", "material": ""}) == (
        "wallet",
        {"color": "brown"},
    )
