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
import re
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from heven.agent.runtime.commands import Face, GoTo
from heven.agent.runtime.controller import approach_region
from heven.agent.runtime.effects import (
    Arrival,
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
from heven.agent.search.sightings import Sighting, group, merge, sightings
from heven.agent.search.traversal import Choice, Traversal
from heven.agent.search.viewpoint import CameraView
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
        self._checked: list[np.ndarray] = []  # candidates sent to the VLM on the move
        self._rejected: list[np.ndarray] = []  # candidates rejected at close range
        self._camera: CameraView | None = None  # from the latest frame

    # ------------------------------------------------------------------ the course of action

    def run(self) -> Generator[Effect, Any, PlanResult]:
        parsed = yield Ask(lambda: self.vlm.parse_query(self.query), "parse_query")
        self.category = self._category(parsed)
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

    def _category(self, parsed: Any) -> str:
        if parsed.ok and parsed.category:
            attributes = ", ".join(f"{k} {v}" for k, v in sorted(parsed.attributes.items()))
            self._note(
                "parse", f"target: {parsed.category}" + (f" ({attributes})" if attributes else "")
            )
            return parsed.category
        labels = {e.label for e in self.sst.entities()}
        words = [w for w in re.findall(r"[a-z_]+", self.query.lower())]
        category = next((w for w in words if w in labels), words[-1] if words else "object")
        self._note("fallback", f"query parsing failed ({parsed.error}); target taken as {category}")
        return category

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
            if (yield from self._check_sighting(outcome.tag)):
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
            yield Send(Face(here + _rotate(center - here, angle), what))
            yield from _arrival()
            observation = yield Look()
            self._camera = CameraView.of(observation.frame, self.pose())
            for sighting in sightings(observation, self.category, self.config.min_detection_score):
                if self._near(sighting.xy, self._rejected):
                    continue
                answer = yield Ask(
                    lambda s=sighting: self.vlm.verify(self.query, s.view()), "verify"
                )
                if self._positive(answer, self.config.confirm_confidence):
                    if (yield from self._close_check(sighting, what)):
                        return True
                    yield Mark("verifying")
                rejected += 1  # a view from afar rejects for this look only
        detail = f" ({rejected} candidates rejected)" if rejected else ""
        self._note("verify", f"{what}: no {self.category}{detail}")
        yield Mark("searching")
        return False

    def _close_check(self, sighting: Sighting, what: str) -> Generator[Effect, Any, bool]:
        """Close-range verification of a candidate: drive near enough to it (as near as the
        camera still sees it at its height; if it is not seen from there, to that distance on
        the line it was first seen along), look at it from a few headings, verify the merged
        views of each object seen there (two may lie side by side); confirmed: drive inside
        the stop radius and return True."""
        cfg = self.config
        yield Mark("verifying")
        look = max(cfg.stop_radius, self._view_distance(sighting.z, 0.0))
        radii = (look, *(r for r in cfg.approach_fallbacks if r > look))
        views, here = yield from self._close_views(sighting, [(sighting.xy, r) for r in radii])
        if not views:  # occluded from there: come closer along the line it was seen on
            away = sighting.seen_from - sighting.xy
            point = sighting.xy + look * away / max(float(np.linalg.norm(away)), 1e-9)
            standpoint = [(point, cfg.standpoint_radius)]
            views, here = yield from self._close_views(sighting, standpoint)
        if not views:
            self._rejected.append(sighting.xy)
            self._note(
                "verify",
                f"{what}: no {self.category} seen close up at {_xy(sighting.xy)} "
                f"(last from {float(np.linalg.norm(here - sighting.xy)):.1f} m)",
            )
            return False
        for one_object in group(views, cfg.instance_radius):
            merged = merge(one_object)
            answer = yield Ask(lambda m=merged: self.vlm.verify(self.query, m.view()), "verify")
            if self._positive(answer, cfg.close_confidence):
                break
            self._rejected.append(merged.xy)
            confidence = f"{answer.confidence:.2f}" if answer.ok else answer.error
            self._note(
                "verify",
                f"{what}: close up, {_described(merged)} is not the one asked for ({confidence})",
            )
        else:
            return False
        if np.linalg.norm(self.pose().xy - merged.xy) > cfg.stop_radius + cfg.stop_tolerance:
            yield Send(GoTo(merged.xy, cfg.stop_radius, "target", cfg.stop_tolerance))
            yield from _arrival()
        self._note(
            "stop",
            f"STOP at {_xy(self.pose().xy)}: {_described(merged)} confirmed at close range "
            f"({answer.confidence:.2f})",
        )
        return True

    def _close_views(
        self, sighting: Sighting, standpoints: list[tuple[np.ndarray, float]]
    ) -> Generator[Effect, Any, tuple[list[Sighting], np.ndarray]]:
        """Drive within radius of the first reachable of the (point, radius) standpoints, look
        at the candidate at each close angle; its views there, and where from."""
        cfg = self.config
        for point, radius in standpoints:
            yield Send(GoTo(point, radius, "candidate", cfg.stop_tolerance))
            if (yield from _arrival()).reached:
                break
        here, views = self.pose().xy, []
        for angle in cfg.close_angles:
            yield Send(Face(here + _rotate(sighting.xy - here, angle), "candidate"))
            yield from _arrival()
            observation = yield Look()
            views += [
                view
                for view in sightings(observation, self.category, cfg.min_detection_score)
                if np.linalg.norm(view.xy - sighting.xy) <= cfg.match_radius
            ]
        return views, here

    def _check_sighting(self, sighting: Sighting) -> Generator[Effect, Any, bool]:
        """A candidate confirmed on the move: check it at close range."""
        self._note("sighting", f"{sighting.label} at {_xy(sighting.xy)} plausible on the move")
        found = yield from self._close_check(sighting, "sighting")
        yield Mark("searching")
        return found

    # ------------------------------------------------------------------ on-the-move checks

    def watch(self, observation: Observation) -> Sequence[Ask]:
        self._camera = CameraView.of(observation.frame, self.pose())
        if self.category is None:
            return ()
        for sighting in sightings(observation, self.category, self.config.min_detection_score):
            if self._near(sighting.xy, self._checked) or self._near(sighting.xy, self._rejected):
                continue
            self._checked.append(sighting.xy)
            return [
                Ask(lambda s=sighting: self.vlm.verify(self.query, s.view()), "verify", sighting)
            ]
        return ()

    def interrupts(self, ask: Ask, answer: Any) -> bool:
        return self._positive(answer, self.config.confirm_confidence)

    # ------------------------------------------------------------------ helpers

    @staticmethod
    def _positive(answer: Any, confidence: float) -> bool:
        return bool(answer.ok and answer.is_target and answer.confidence >= confidence)

    def _near(self, xy: np.ndarray, places: list[np.ndarray]) -> bool:
        return any(np.linalg.norm(xy - p) <= self.config.revisit_radius for p in places)

    def _leaf_radius(self, leaf: SSTNode) -> float:
        """m from a leaf's centre to stand to look at it: near enough, and far enough for the
        camera to see the top of its key entity (and what stands on it) over its near edge."""
        cfg = self.config
        if leaf.key is None:
            return cfg.pillar_radius
        box = leaf.key.box
        near = min(cfg.pillar_radius + math.hypot(*box.size[:2]) / 2.0, cfg.pillar_radius_max)
        top = box.center[2] + box.size[2] / 2.0 + cfg.view_height
        return max(near, self._view_distance(top, min(box.size[:2]) / 2.0))

    def _view_distance(self, z: float, offset: float) -> float:
        """m: how far (at most `view_radius_max`) the robot stands from a point `offset` m
        beyond a point at height `z` for the camera to see the latter (0 before any frame)."""
        if self._camera is None:
            return 0.0
        distance = self._camera.min_distance(z, self.config.view_margin) + offset
        return min(distance, self.config.view_radius_max)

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


def _arrival() -> Generator[Effect, Any, Arrival]:
    """Wait for the controller to finish, ignoring on-the-move interrupts (used while a
    verification is already under way)."""
    outcome = yield Arrive()
    while isinstance(outcome, Interrupt):
        outcome = yield Arrive()
    return outcome


def _rotate(vector: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


def _described(sighting: Sighting) -> str:
    attributes = ", ".join(sighting.attributes.values()) or "no attributes read"
    return f"{sighting.label} ({attributes})"


def _xy(xy: np.ndarray) -> str:
    return f"({xy[0]:.2f}, {xy[1]:.2f})"
