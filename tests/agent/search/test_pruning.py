"""Logical pruning: top-k per level (hand-computed), joint scores, and the fallbacks."""

import pytest
from tests.agent.search.conftest import HOME_SCORES, run_sync
from tests.mocks.scripted_vlm import ScriptedVLM
from tests.mocks.trees import flat_tree, home_tree

from heven.agent.search.pruning import prune


def test_keeps_the_top_two_children_of_each_kept_node_level_by_level():
    vlm = ScriptedVLM(scores=HOME_SCORES)
    pruned = run_sync(prune(home_tree(), "find my wallet", vlm, k=2))
    assert pruned.kept == {
        "root": ["room:b", "room:l"],
        "room:b": ["area:b.1", "area:b.2"],
        "room:l": ["area:l.1"],
        "area:b.1": ["pillar:1", "pillar:2"],
        "area:b.2": ["pillar:4", "pillar:5"],
        "area:l.1": ["pillar:6", "pillar:7"],
    }
    # One call per kept parent: the rooms, the areas of two rooms, the pillars of three areas.
    assert [detail for op, detail in vlm.calls] == [
        ("room:b", "room:l", "room:k"),
        ("area:b.1", "area:b.2"),
        ("area:l.1",),
        ("pillar:1", "pillar:2", "pillar:3"),
        ("pillar:4", "pillar:5"),
        ("pillar:6", "pillar:7"),
    ]
    # Joint score: room x area x pillar, e.g. pillar:1 = 0.5 * 0.6 * 0.6.
    expected = {
        "pillar:1": 0.18,
        "pillar:2": 0.09,
        "pillar:4": 0.12,
        "pillar:5": 0.08,
        "pillar:6": 0.165,
        "pillar:7": 0.135,
    }
    assert pruned.joint == pytest.approx(expected)
    assert pruned.kept_leaves() == [
        "pillar:1",
        "pillar:2",
        "pillar:4",
        "pillar:5",
        "pillar:6",
        "pillar:7",
    ]


def test_reports_the_best_node_of_each_level_as_it_resolves():
    resolved = []
    run_sync(
        prune(
            home_tree(),
            "q",
            ScriptedVLM(scores=HOME_SCORES),
            2,
            None,
            lambda level, best: resolved.append((level, best)),
        )
    )
    assert resolved == [(0, "room:b"), (1, "area:b.1"), (2, "pillar:1")]


def test_a_failed_call_falls_back_to_the_last_scores_then_to_uniform():
    tree = home_tree()
    failing = ScriptedVLM(fail=("score",))
    uniform = run_sync(prune(tree, "q", failing, 2))
    assert uniform.scores["room:b"] == pytest.approx(1 / 3)
    assert uniform.kept["root"] == ["room:b", "room:k"]  # ties broken by id
    assert all("uniform" in f for f in uniform.fallbacks)
    previous = run_sync(prune(tree, "q", ScriptedVLM(scores=HOME_SCORES), 2)).scores
    recalled = run_sync(prune(tree, "q", failing, 2, previous))
    assert recalled.kept["root"] == ["room:b", "room:l"]
    assert recalled.scores["pillar:1"] == pytest.approx(0.6)
    assert all("last scores" in f for f in recalled.fallbacks)


def test_a_flat_object_list_is_one_level():
    tree = flat_tree()
    vlm = ScriptedVLM(scores={"pillow": 0.5, "lamp": 0.3})
    pruned = run_sync(prune(tree, "q", vlm, 2))
    assert len(vlm.calls) == 1 and len(vlm.calls[0][1]) == 16
    assert pruned.kept == {"root": ["object:20", "object:10"]}
