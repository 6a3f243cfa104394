"""The search planner: the tree-of-thought engine driving the runtime (paper Sec. 3.3-3.4).

1. Parse the query (target category and attributes); if the VLM fails, take the first word of
   the query that names a mapped object's label, else its last word.
2. Prune the SST (`pruning.prune`). Speculative mode sends the robot towards the best room,
   then the best area, then the best pillar as each level resolves; blocking mode sends it
   only when the pruning is complete.
3. Traverse the pruned sub-tree (`traversal.Traversal`): drive to each chosen leaf, look at it
   (several headings) and send each candidate of the target category to the VLM `verify`.
   A plausible candidate gets a close-range check: drive next to it, look again from a few
   headings, merge the views of each object seen there (majority label and attributes) and
   verify each; confirmed: STOP.
4. While the robot moves, every camera frame's candidates go to the VLM (`watch`); a positive
   answer interrupts the drive for a close-range check of that candidate.
5. An exhausted sub-tree: remove the visited leaves and prune again. With no leaf left, search
   the whole tree again (`passes`: detections are random, a second look often finds what the
   first missed); after that, or `max_rounds` prunings, the episode ends without STOP, the
   reason said.

Every decision is written to `decisions` with its clock time.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from heven.agent.runtime.commands import Face, GoTo
from heven.agent.runtime.controller import approach_region
from heven.agent.runtime.effects import (
    Arrive,
    Ask,
    Effect,
    Interrupt,
    Look,
    Mark,
    PlanResult,
    Send,
)
from heven.agent.search.config import SearchConfig
from heven.agent.search.pruning import Pruned, prune
from heven.agent.search.traversal import Choice, Traversal
from heven.agent.search.verify import Verifier, arrival, rotate, target_category
from heven.agent.sst.model import SST, SSTNode
from heven.core import VLM, Clock, Observation, Pose2D
from heven.core.grid import FloorGrid

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Decision:
    """One decision of the planner: clock time (s), what kind ("parse", "prune", "go",
    "verify", "sighting", "stop", "give_up", "fallback") and a readable account."""

    time: float
    kind: str
    text: str

    def to_dict(self) -> dict:
        return {"time": round(self.time, 3), "kind": self.kind, "text": self.text}


class SearchPlanner:
    """Implements `heven.agent.runtime.Planner` for one query over one SST.

    grid: the agent's floor grid (geodesic distances to leaves). pose: the robot's current
    pose. clock: the runtime's clock (decision times).
    """

    def __init__(
        self,
        sst: SST,
        vlm: VLM,
        query: str,
        grid: FloorGrid,
        pose: Callable[[], Pose2D],
        clock: Clock,
        config: SearchConfig | None = None,
    ) -> None:
        self.sst, self.vlm, self.query, self.grid = sst, vlm, query, grid
        self.pose, self.clock = pose, clock
        self.config = config or SearchConfig()
        self.category: str | None = None
        self.decisions: list[Decision] = []
        self.visited: list[str] = []
        self.verifier = Verifier(vlm, query, pose, self.config, self._note)

    # ------------------------------------------------------------------ the course of action

    def run(self) -> Generator[Effect, Any, PlanResult]:
        parsed = yield Ask(lambda: self.vlm.parse_query(self.query), "parse_query")
        category, kind, text = target_category(
            parsed, self.query, {e.label for e in self.sst.entities()}
        )
        self._note(kind, text)
        self.category = self.verifier.category = category
        cfg = self.config
        previous: dict[str, float] = {}
        rounds = 0
        for pass_ in range(1, cfg.passes + 1):
            if pass_ > 1:
                self._note("go", f"every place searched once: pass {pass_} over the whole tree")
            tree = self.sst
            while tree.leaves() and rounds < cfg.max_rounds:
                rounds += 1
                pruned = yield from prune(
                    tree, self.query, self.vlm, cfg.k, previous, self._on_level
                )
                previous.update(pruned.scores)
                self._note_pruning(rounds, pruned)
                traversal = Traversal(pruned, cfg, self._leaf_distance, self._node_distance)
                choice = traversal.first()
                while choice is not None:
                    self._note_choice(choice, pruned)
                    if (yield from self._visit(tree.node(choice.leaf))):
                        return PlanResult("stop", f"{self.category} confirmed at close range")
                    traversal.visit(choice.leaf)
                    self.visited.append(choice.leaf)
                    choice = traversal.next(choice.leaf)
                tree = tree.remove_leaves(traversal.visited)
        searched = len(set(self.visited))
        reason = f"no {self.category} found at any of the {searched} places searched"
        reason += f" ({rounds} prunings)" if rounds >= cfg.max_rounds else f" ({cfg.passes} passes)"
        self._note("give_up", reason)
        return PlanResult("gave_up", reason)

    def _on_level(self, level: int, best: str) -> Effect | None:
        """Speculative execution: head for the best node of each level as it resolves."""
        if not self.config.speculative:
            return None
        node = self.sst.node(best)
        if node.kind in ("pillar", "object"):
            radius = self._leaf_radius(node)
        else:
            radius = self._room_radius()
        self._note("go", f"heading for {best} while the pruning goes on")
        return Send(GoTo(node.center, radius, best))

    def _visit(self, leaf: SSTNode) -> Generator[Effect, Any, bool]:
        """Drive to a leaf and verify it; True when the target was confirmed (robot at it)."""
        target = GoTo(leaf.center, self._leaf_radius(leaf), leaf.id)
        yield Send(target)
        outcome = yield Arrive()
        while isinstance(outcome, Interrupt):
            if (yield from self.verifier.check_sighting(outcome.tag)):
                return True
            yield Send(target)
            outcome = yield Arrive()
        if not outcome.reached:
            self._note("go", f"{leaf.id} is unreachable on the agent's map: skipped")
            return False
        return (yield from self._look_at(leaf.center, leaf.id))

    def _look_at(self, center: np.ndarray, what: str) -> Generator[Effect, Any, bool]:
        """Verification at a pillar: face it at each look angle; each candidate the VLM finds
        plausible gets a close-range check. True when one was confirmed (robot at it)."""
        yield Mark("verifying")
        rejected = 0
        for angle in self.config.look_angles:
            here = self.pose().xy
            yield Send(Face(here + rotate(center - here, angle), what))
            yield from arrival()
            observation = yield Look()
            self.verifier.see(observation)
            for sighting in self.verifier.candidates(observation):
                if self.verifier.near(sighting.xy, self.verifier.rejected):
                    continue
                answer = yield self.verifier.ask(sighting)
                if self.verifier.positive(answer, self.config.confirm_confidence):
                    if (yield from self.verifier.close_check(sighting, what)):
                        return True
                    yield Mark("verifying")
                rejected += 1  # a view from afar rejects for this look only
        detail = f" ({rejected} candidates rejected)" if rejected else ""
        self._note("verify", f"{what}: no {self.category}{detail}")
        yield Mark("searching")
        return False

    # ------------------------------------------------------------------ on-the-move checks

    def watch(self, observation: Observation) -> Sequence[Ask]:
        return self.verifier.watch(observation)

    def interrupts(self, ask: Ask, answer: Any) -> bool:
        return self.verifier.interrupts(ask, answer)

    # ------------------------------------------------------------------ helpers

    def _leaf_radius(self, leaf: SSTNode) -> float:
        """m from a leaf's centre to stand to look at it: near enough, and far enough for the
        camera to see the top of its key entity (and what stands on it) over its near edge."""
        cfg = self.config
        if leaf.key is None:
            return cfg.pillar_radius
        box = leaf.key.box
        near = min(cfg.pillar_radius + math.hypot(*box.size[:2]) / 2.0, cfg.pillar_radius_max)
        top = box.center[2] + box.size[2] / 2.0 + cfg.view_height
        return max(near, self.verifier.view_distance(top, min(box.size[:2]) / 2.0))

    def _room_radius(self) -> float:
        return self.config.pillar_radius_max

    def _leaf_distance(self, leaf_id: str) -> float:
        leaf = self.sst.node(leaf_id)
        region = approach_region(self.grid, leaf.center, self._leaf_radius(leaf), self.pose().xy)
        return self._geodesic(region)

    def _node_distance(self, node_id: str) -> float:
        center = self.sst.node(node_id).center
        region = approach_region(self.grid, center, self._room_radius(), self.pose().xy)
        return self._geodesic(region)

    def _geodesic(self, region: np.ndarray) -> float:
        """m from the robot to a region of the grid; from off the free space (pressed against
        furniture) via the nearest free cell, as the controller drives."""
        here = self.pose().xy
        distance = self.grid.geodesic_distance(here, region)
        if math.isfinite(distance):
            return distance
        nearest = self.grid.nearest_free(here)
        return float(np.linalg.norm(nearest - here)) + self.grid.geodesic_distance(nearest, region)

    def _note(self, kind: str, text: str) -> None:
        self.decisions.append(Decision(self.clock.now(), kind, text))
        log.debug("%s: %s", kind, text)

    def _note_pruning(self, round_: int, pruned: Pruned) -> None:
        for parent, kept in pruned.kept.items():
            offered = pruned.sst.node(parent).children
            scored = ", ".join(f"{c} {pruned.scores.get(c, 0.0):.2f}" for c in kept)
            self._note("prune", f"round {round_}: below {parent}, kept {scored} of {len(offered)}")
        for fallback in pruned.fallbacks:
            self._note("fallback", f"scoring failed at {fallback}")

    def _note_choice(self, choice: Choice, pruned: Pruned) -> None:
        text = self.sst.describe(choice.leaf)
        self._note(
            "go",
            f"next: {choice.leaf} ({text[:80]}), chosen at the {choice.level} level "
            f"({choice.node}, utility {choice.utility:.3f})",
        )
