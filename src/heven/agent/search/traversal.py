"""Physical depth-first traversal of a pruned sub-tree (paper Sec. 3.3.2).

The first destination is the kept leaf with the highest joint score. After a failed
verification the leaf's score drops to zero and the next destination is chosen level by level,
from the leaf upwards: among the unvisited kept siblings of the current node, the one of
highest utility U(v) = s_v / (1 + lambda * d(v)) if U > tau_u, where d is the geodesic
distance from the robot (pillars: `leaf_distance`, estimated on the agent's map) or the
reachability edge from the current node (rooms and areas; the robot's geodesic distance to
the node's centre where there is no edge). If no sibling qualifies the engine backtracks one
level up. At the top level the best remaining node is taken whatever its utility; inside the
chosen area or room the next leaf is its highest-scoring unvisited one. When no kept leaf is
left the sub-tree is exhausted (`None`): the planner re-prunes.

Strategies (`SearchConfig.strategy`): "distance" takes every score as 1 (the first leaf is
then the nearest), "score" sets lambda to 0, "siblings" sets tau_u to 0 (a parent's children
are all visited before backtracking).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from heven.agent.search.config import SearchConfig
from heven.agent.search.pruning import Pruned
from heven.agent.sst.model import SST


@dataclass(frozen=True)
class Choice:
    """A traversal decision: the leaf to visit, the level it was chosen at ("leaf", "area",
    "room", "top"), the node chosen there and its utility."""

    leaf: str
    level: str
    node: str
    utility: float


class Traversal:
    """The traversal state over one pruned sub-tree.

    leaf_distance(leaf_id): m, geodesic from the robot's current position to a leaf.
    node_distance(node_id): m, the same to a room or area centre (used without an edge).
    """

    def __init__(
        self,
        pruned: Pruned,
        config: SearchConfig,
        leaf_distance: Callable[[str], float],
        node_distance: Callable[[str], float],
    ) -> None:
        self.pruned, self.config = pruned, config
        self.sst: SST = pruned.sst
        self.leaf_distance, self.node_distance = leaf_distance, node_distance
        self.visited: set[str] = set()
        self.scores = dict(pruned.scores)

    def score(self, node_id: str) -> float:
        return 1.0 if self.config.strategy == "distance" else self.scores.get(node_id, 0.0)

    def remaining(self, node_id: str) -> list[str]:
        return [leaf for leaf in self.pruned.kept_leaves(node_id) if leaf not in self.visited]

    def utility(self, node_id: str, distance: float) -> float:
        if not math.isfinite(distance):
            return 0.0
        return self.score(node_id) / (1.0 + self.config.effective_lam * distance)

    def first(self) -> Choice | None:
        """The first destination: the kept leaf of highest joint score (nearest for
        "distance")."""
        leaves = self.remaining(SST.ROOT)
        if not leaves:
            return None
        if self.config.strategy == "distance":
            best = max(
                leaves, key=lambda leaf: (self.utility(leaf, self.leaf_distance(leaf)), leaf)
            )
        else:
            best = max(leaves, key=lambda leaf: (self.pruned.joint.get(leaf, 0.0), leaf))
        return Choice(best, "top", best, self.pruned.joint.get(best, 0.0))

    def visit(self, leaf_id: str) -> None:
        """A verification at `leaf_id` failed: its score becomes zero."""
        self.visited.add(leaf_id)
        self.scores[leaf_id] = 0.0

    def next(self, leaf_id: str) -> Choice | None:
        """The destination after a failed verification at `leaf_id` (already `visit`ed), or
        None when the sub-tree is exhausted."""
        node = leaf_id
        while True:
            parent = self.sst.node(node).parent
            if parent is None:
                return None
            top = parent == SST.ROOT
            siblings = [
                c
                for c in self.pruned.kept.get(parent, [])
                if self.remaining(c) and (top or c != node)
            ]
            options = [(self.utility(c, self._distance(node, c)), c) for c in siblings]
            if options:
                utility, best = max(options, key=lambda item: (item[0], item[1]))
                if top or utility > self.config.effective_tau:
                    level = "top" if top else self.sst.node(best).kind
                    return Choice(self._best_leaf(best), level, best, utility)
            node = parent

    def _distance(self, current: str, candidate: str) -> float:
        kind = self.sst.node(candidate).kind
        if kind in ("pillar", "object"):
            return self.leaf_distance(candidate)
        if candidate == current:
            return 0.0
        edge = self.sst.reach_distance(current, candidate)
        return edge if math.isfinite(edge) else self.node_distance(candidate)

    def _best_leaf(self, node_id: str) -> str:
        """The unvisited kept leaf of highest joint score below `node_id` (itself if a leaf;
        "distance": the nearest one)."""
        leaves = self.remaining(node_id)
        if self.config.strategy == "distance":
            return min(leaves, key=lambda leaf: (self.leaf_distance(leaf), leaf))
        return max(leaves, key=lambda leaf: (self.pruned.joint.get(leaf, 0.0), leaf))
