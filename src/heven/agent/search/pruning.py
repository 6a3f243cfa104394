"""Logical breadth-first pruning (paper Sec. 3.3.1).

Level by level from the top of the SST: for each kept node, the VLM scores its children
(captions for rooms and areas, the (key entity, members) text for pillars, the object text at
L0) and the top-k are kept and expanded. The result is a pruned sub-tree that keeps the
spatial grouping: `kept[parent]` lists the kept children of each kept node, best first.

The pruning is a generator of runtime `Ask` effects, so that the planner can run it on either
clock. As soon as the children of the previous level's best node are scored (they are scored
first at their level, kept nodes coming best first), it calls `on_level(level, best_child)`
and yields the effect that returns, if any: speculative execution sends the refined target
there (room, then area, then pillar) while the rest of the level is still being scored. A
failed VLM call falls back to the last scores known for those candidates, else to uniform
scores: the search goes on, never crashes.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import Any

from heven.agent.runtime.effects import Ask, Effect
from heven.agent.sst.model import SST
from heven.core import VLM, Candidate

log = logging.getLogger(__name__)


@dataclass
class Pruned:
    """A pruned sub-tree of `sst`.

    scores: node id -> its VLM score among its siblings (in [0, 1], summing to 1 over all the
    children of a parent that were offered). kept: kept node id -> its kept children, best
    first (SST.ROOT -> the kept top level). joint: leaf id -> product of the scores from the top
    level down to it. fallbacks: levels whose call failed, with the fallback used.
    """

    sst: SST
    scores: dict[str, float] = field(default_factory=dict)
    kept: dict[str, list[str]] = field(default_factory=dict)
    joint: dict[str, float] = field(default_factory=dict)
    fallbacks: list[str] = field(default_factory=list)

    def kept_leaves(self, node_id: str = SST.ROOT) -> list[str]:
        """Kept leaves below a kept node, depth-first in kept order."""
        children = self.kept.get(node_id)
        if children is None:
            return [node_id] if self.sst.node(node_id).kind in ("pillar", "object") else []
        return [leaf for child in children for leaf in self.kept_leaves(child)]


def prune(
    sst: SST,
    query: str,
    vlm: VLM,
    k: int,
    previous: dict[str, float] | None = None,
    on_level: Callable[[int, str], Effect | None] | None = None,
) -> Generator[Effect, Any, Pruned]:
    """Prune `sst` for `query`, keeping `k` children per node; see the module docstring.
    `previous`: scores from an earlier pruning, the fallback for a failed call."""
    pruned = Pruned(sst)
    previous = previous or {}
    frontier = [SST.ROOT]
    level, best = 0, SST.ROOT
    while frontier:
        next_frontier: list[str] = []
        for parent in frontier:
            children = sst.children(parent)
            if not children:
                continue
            candidates = [Candidate(child.id, sst.describe(child.id)) for child in children]
            answer = yield Ask(lambda c=candidates: vlm.score(query, c), "score", parent)
            scores = _scores_or_fallback(answer, candidates, previous, pruned, parent)
            order = sorted(children, key=lambda c: (-scores[c.id], c.id))
            chosen = [child.id for child in order[:k]]
            pruned.kept[parent] = chosen
            for child in children:
                pruned.scores[child.id] = scores[child.id]
            parent_joint = pruned.joint.get(parent, 1.0)
            for child_id in chosen:
                pruned.joint[child_id] = parent_joint * scores[child_id]
                if sst.children(child_id):
                    next_frontier.append(child_id)
            if parent == best:  # scored first at its level: the kept nodes come best first
                best = chosen[0]
                effect = on_level(level, best) if on_level is not None else None
                if effect is not None:
                    yield effect
        frontier, level = next_frontier, level + 1
    pruned.joint = {leaf: pruned.joint[leaf] for leaf in pruned.kept_leaves()}
    return pruned


def _scores_or_fallback(
    answer: Any, candidates: list[Candidate], previous: dict[str, float], pruned: Pruned, parent
) -> dict[str, float]:
    ids = [c.id for c in candidates]
    if answer.ok and set(answer.scores) >= set(ids):
        return {i: float(answer.scores[i]) for i in ids}
    if all(i in previous for i in ids):
        total = sum(previous[i] for i in ids)
        if total > 0:
            pruned.fallbacks.append(f"{parent}: last scores ({answer.error})")
            return {i: previous[i] / total for i in ids}
    pruned.fallbacks.append(f"{parent}: uniform ({answer.error})")
    log.warning("scoring the children of %s failed (%s): uniform scores", parent, answer.error)
    return dict.fromkeys(ids, 1.0 / len(ids))
