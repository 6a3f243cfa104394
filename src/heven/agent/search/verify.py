"""Verification of candidates, shared by every planner that looks for a target: on the move
and at close range (paper Sec. 3.3.3).

- On the move (`watch`, `interrupts`): every camera frame's candidates of the target category
  that were not checked or rejected yet (within `revisit_radius`) go to the VLM `verify`, one
  a frame; an answer at `confirm_confidence` or more interrupts the drive.
- Close range (`close_check`): drive near enough to the candidate (as near as the camera still
  sees it at its height; if it is not seen from there, to that distance on the line it was
  first seen along), look at it from a few headings, and verify each object seen there (two
  may lie side by side) that one view labels the target's category, by the merge of all its
  views, whatever they label it (majority label and attributes); one at `close_confidence`
  or more: drive inside the stop radius, and the caller calls STOP.

The `Verifier` holds the candidates checked on the move and those rejected at close range,
and the camera of the latest frame it was shown (`see`), from which it knows how far to stand
to see a point at a given height.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Callable, Collection, Generator, Iterator, Sequence
from typing import Any

import numpy as np

from heven.agent.runtime.commands import Face, GoTo
from heven.agent.runtime.effects import Arrival, Arrive, Ask, Effect, Interrupt, Look, Mark, Send
from heven.agent.search.config import SearchConfig
from heven.agent.search.sightings import Sighting, group, merge, sightings
from heven.agent.search.viewpoint import CameraView
from heven.core import VLM, Observation, Pose2D

log = logging.getLogger(__name__)


class Verifier:
    """Verification for one query. pose: the robot's current pose. note(kind, text): where
    decisions are written ("sighting", "verify", "stop"). `category` is None until the
    caller has parsed the query (no candidate is checked before)."""

    def __init__(
        self,
        vlm: VLM,
        query: str,
        pose: Callable[[], Pose2D],
        config: SearchConfig,
        note: Callable[[str, str], None],
    ) -> None:
        self.vlm, self.query, self.pose, self.config, self.note = vlm, query, pose, config, note
        self.category: str | None = None
        self.checked: list[np.ndarray] = []  # candidates sent to the VLM on the move
        self.rejected: list[np.ndarray] = []  # candidates rejected at close range
        self.camera: CameraView | None = None  # from the latest frame seen

    # ------------------------------------------------------------------ frames

    def see(self, observation: Observation) -> None:
        """Take the camera of a frame (for `view_distance`)."""
        self.camera = CameraView.of(observation.frame, self.pose())

    def candidates(self, observation: Observation) -> list[Sighting]:
        """Candidates of the target category in an observation, best first (none before the
        category is known)."""
        if self.category is None:
            return []
        return sightings(observation, self.category, self.config.min_detection_score)

    def ask(self, sighting: Sighting, tag: Any = None) -> Ask:
        """The VLM `verify` call for a candidate's view."""
        return Ask(lambda: self.vlm.verify(self.query, sighting.view()), "verify", tag)

    # ------------------------------------------------------------------ on the move

    def unchecked(self, observation: Observation) -> Iterator[Sighting]:
        """The observation's candidates not checked or rejected yet, best first; each counts
        as checked once it is yielded."""
        for sighting in self.candidates(observation):
            if self.near(sighting.xy, self.checked) or self.near(sighting.xy, self.rejected):
                continue
            self.checked.append(sighting.xy)
            yield sighting

    def watch(self, observation: Observation) -> Sequence[Ask]:
        """The check of a frame taken while moving: its best candidate not checked or
        rejected yet (tagged with it), or none."""
        self.see(observation)
        sighting = next(self.unchecked(observation), None)
        return () if sighting is None else [self.ask(sighting, sighting)]

    def interrupts(self, ask: Ask, answer: Any) -> bool:
        return self.positive(answer, self.config.confirm_confidence)

    def check_sighting(self, sighting: Sighting) -> Generator[Effect, Any, bool]:
        """A candidate confirmed on the move: check it at close range."""
        self.note("sighting", f"{sighting.label} at {xy_text(sighting.xy)} plausible on the move")
        found = yield from self.close_check(sighting, "sighting")
        yield Mark("searching")
        return found

    # ------------------------------------------------------------------ close range

    def close_check(self, sighting: Sighting, what: str) -> Generator[Effect, Any, bool]:
        """Close-range verification of a candidate (module docstring); True when confirmed,
        the robot then inside the stop radius of it."""
        cfg = self.config
        yield Mark("verifying")
        look = max(cfg.stop_radius, self.view_distance(sighting.z, 0.0))
        radii = (look, *(r for r in cfg.approach_fallbacks if r > look))
        views, here = yield from self._close_views(sighting, [(sighting.xy, r) for r in radii])
        if not self._of_category(views):  # occluded: come closer along the line it was seen on
            away = sighting.seen_from - sighting.xy
            point = sighting.xy + look * away / max(float(np.linalg.norm(away)), 1e-9)
            standpoint = [(point, cfg.standpoint_radius)]
            views, here = yield from self._close_views(sighting, standpoint)
        if not self._of_category(views):
            self.rejected.append(sighting.xy)
            self.note(
                "verify",
                f"{what}: no {self.category} seen close up at {xy_text(sighting.xy)} "
                f"(last from {float(np.linalg.norm(here - sighting.xy)):.1f} m)",
            )
            return False
        for one_object in filter(self._of_category, group(views, cfg.instance_radius)):
            merged = merge(one_object)
            answer = yield self.ask(merged)
            if self.positive(answer, cfg.close_confidence):
                break
            self.rejected.append(merged.xy)
            confidence = f"{answer.confidence:.2f}" if answer.ok else answer.error
            self.note(
                "verify",
                f"{what}: close up, {described(merged)} is not the one asked for ({confidence})",
            )
        else:
            return False
        if np.linalg.norm(self.pose().xy - merged.xy) > cfg.stop_radius + cfg.stop_tolerance:
            yield Send(GoTo(merged.xy, cfg.stop_radius, "target", cfg.stop_tolerance))
            yield from arrival()
        self.note(
            "stop",
            f"STOP at {xy_text(self.pose().xy)}: {described(merged)} confirmed at close range "
            f"({answer.confidence:.2f})",
        )
        return True

    def _close_views(
        self, sighting: Sighting, standpoints: list[tuple[np.ndarray, float]]
    ) -> Generator[Effect, Any, tuple[list[Sighting], np.ndarray]]:
        """Drive within radius of the first reachable of the (point, radius) standpoints, look
        at the candidate at each close angle; the views there of whatever lies within
        `match_radius` of it (whatever its label: an object labelled the target's category in
        one view and something else in the others is that other thing), and where from."""
        cfg = self.config
        for point, radius in standpoints:
            yield Send(GoTo(point, radius, "candidate", cfg.stop_tolerance))
            if (yield from arrival()).reached:
                break
        here, views = self.pose().xy, []
        for angle in cfg.close_angles:
            yield Send(Face(here + rotate(sighting.xy - here, angle), "candidate"))
            yield from arrival()
            observation = yield Look()
            views += [
                view
                for view in sightings(observation, None, cfg.min_detection_score)
                if np.linalg.norm(view.xy - sighting.xy) <= cfg.match_radius
            ]
        return views, here

    def _of_category(self, views: list[Sighting]) -> bool:
        """Whether any of the views is labelled the target's category."""
        return any(view.label == self.category for view in views)

    # ------------------------------------------------------------------ helpers

    @staticmethod
    def positive(answer: Any, confidence: float) -> bool:
        return bool(answer.ok and answer.is_target and answer.confidence >= confidence)

    def near(self, xy: np.ndarray, places: list[np.ndarray]) -> bool:
        return any(np.linalg.norm(xy - p) <= self.config.revisit_radius for p in places)

    def view_distance(self, z: float, offset: float) -> float:
        """m: how far (at most `view_radius_max`) the robot stands from a point `offset` m
        beyond a point at height `z` for the camera to see the latter (0 before any frame)."""
        if self.camera is None:
            return 0.0
        distance = self.camera.min_distance(z, self.config.view_margin) + offset
        return min(distance, self.config.view_radius_max)


def arrival() -> Generator[Effect, Any, Arrival]:
    """Wait for the controller to finish, ignoring on-the-move interrupts (used while a
    verification is already under way)."""
    outcome = yield Arrive()
    while isinstance(outcome, Interrupt):
        outcome = yield Arrive()
    return outcome


def rotate(vector: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


def described(sighting: Sighting) -> str:
    attributes = ", ".join(sighting.attributes.values()) or "no attributes read"
    return f"{sighting.label} ({attributes})"


def xy_text(xy: np.ndarray) -> str:
    return f"({xy[0]:.2f}, {xy[1]:.2f})"


def target_category(parsed: Any, query: str, labels: Collection[str] = ()) -> tuple[str, str, str]:
    """(category, decision kind, decision text) of a parsed query. When parsing failed, the
    first word of the query that is one of `labels` (what the memory holds), else its last."""
    if parsed.ok and parsed.category:
        attributes = ", ".join(f"{k} {v}" for k, v in sorted(parsed.attributes.items()))
        text = f"target: {parsed.category}" + (f" ({attributes})" if attributes else "")
        return parsed.category, "parse", text
    words = re.findall(r"[a-z_]+", query.lower())
    category = next((w for w in words if w in labels), words[-1] if words else "object")
    return (
        category,
        "fallback",
        f"query parsing failed ({parsed.error}); target taken as {category}",
    )
