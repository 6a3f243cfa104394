"""Physical traversal: the visiting order under each strategy, from hand-computed utilities.

Kept sub-tree (test_pruning): bedroom 0.5 {bedside 0.6: pillar:1 0.6, pillar:2 0.3;
study 0.4: pillar:4 0.6, pillar:5 0.4}, living 0.3 {lounge 1.0: pillar:6 0.55, pillar:7 0.45}.
Distances from the robot (fixed here): pillar 1: 5, 2: 25, 4: 2, 5: 3, 6: 8, 7: 9 m; edges
bedside-study 4 m, bedroom-living 10 m. lambda = 0.1, tau_u = 0.1.

Full utility: pillar:1 (best joint 0.18); pillar:2 has U = 0.3 / 3.5 = 0.086 < tau: back to the
area level, study U = 0.4 / 1.4 = 0.29 -> its best pillar:4; pillar:5 U = 0.4 / 1.3 = 0.31;
then bedside U = 0.6 / 1.4 = 0.43 -> pillar:2; then the top level: living -> pillar:6, then
pillar:7 (U = 0.45 / 1.9 = 0.24). Score only (lambda = 0): pillar:2 has U = 0.3 > tau, so it
comes second. Siblings first (tau = 0): the same. Distance only (s = 1): the nearest pillar:4
first, pillar:5, bedside (U = 1 / 1.4) -> its nearest pillar:1, pillar:2, then living.
"""

import pytest
from tests.agent.search.conftest import HOME_SCORES, run_sync
from tests.mocks.scripted_vlm import ScriptedVLM
from tests.mocks.trees import home_tree

from heven.agent.search.config import SearchConfig
from heven.agent.search.pruning import prune
from heven.agent.search.traversal import Traversal

DISTANCE = {
    "pillar:1": 5,
    "pillar:2": 25,
    "pillar:4": 2,
    "pillar:5": 3,
    "pillar:6": 8,
    "pillar:7": 9,
}
REACH = {("area:b.1", "area:b.2"): 4.0, ("room:b", "room:l"): 10.0}


def traversal(strategy: str) -> Traversal:
    tree = home_tree(REACH)
    pruned = run_sync(prune(tree, "find my wallet", ScriptedVLM(scores=HOME_SCORES), 2))
    return Traversal(
        pruned, SearchConfig(strategy=strategy), DISTANCE.__getitem__, lambda node: 100.0
    )


def order(walk: Traversal) -> list[int]:
    visited, choice = [], walk.first()
    while choice is not None:
        visited.append(int(choice.leaf.split(":")[1]))
        walk.visit(choice.leaf)
        choice = walk.next(choice.leaf)
    return visited


@pytest.mark.parametrize(
    ("strategy", "expected"),
    [
        ("utility", [1, 4, 5, 2, 6, 7]),
        ("score", [1, 2, 4, 5, 6, 7]),
        ("siblings", [1, 2, 4, 5, 6, 7]),
        ("distance", [4, 5, 1, 2, 6, 7]),
    ],
)
def test_visiting_order_per_strategy(strategy, expected):
    assert order(traversal(strategy)) == expected


def test_backtracking_reports_the_level_and_utility_of_each_choice():
    walk = traversal("utility")
    first = walk.first()
    assert (first.leaf, first.level) == ("pillar:1", "top")
    walk.visit("pillar:1")
    choice = walk.next("pillar:1")
    assert (choice.leaf, choice.level, choice.node) == ("pillar:4", "area", "area:b.2")
    assert choice.utility == pytest.approx(0.4 / 1.4)
    walk.visit("pillar:4")
    choice = walk.next("pillar:4")
    assert (choice.leaf, choice.level) == ("pillar:5", "pillar")
    assert choice.utility == pytest.approx(0.4 / 1.3)
    assert walk.scores["pillar:1"] == 0.0


def test_without_an_edge_the_robot_distance_to_the_node_is_used():
    tree = home_tree()  # no reachability edges
    pruned = run_sync(prune(tree, "q", ScriptedVLM(scores=HOME_SCORES), 2))
    node_distance = {"area:b.2": 46.0, "room:l": 30.0}.__getitem__
    walk = Traversal(pruned, SearchConfig(), DISTANCE.__getitem__, node_distance)
    walk.visit("pillar:1")
    # study: U = 0.4 / (1 + 4.6) = 0.071 < tau; back to the top, where the bedroom (the current
    # room, distance 0) wins and hands over its best remaining pillar (pillar:4, joint 0.12).
    choice = walk.next("pillar:1")
    assert (choice.leaf, choice.level, choice.node) == ("pillar:4", "top", "room:b")
