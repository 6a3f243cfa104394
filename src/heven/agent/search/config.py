"""Parameters of the tree-of-thought engine (paper Sec. 3.3) and its strategy variants."""

from __future__ import annotations

from dataclasses import dataclass

from heven.core import InputError

#: The traversal strategies of the paper's Fig. 14: the full utility; distance only ("Dis":
#: every score taken as 1); score only ("Sc": lambda = 0); siblings first without
#: backtracking ("Sib": tau_u = 0, so a parent's children are exhausted before moving on).
STRATEGIES: tuple[str, ...] = ("utility", "distance", "score", "siblings")


@dataclass(frozen=True)
class SearchConfig:
    """k: children kept per node at each pruning level (paper: 2). lam: lambda, the weight of
    the geodesic distance in U(v) = s_v / (1 + lam * d) (paper: 0.1 per metre).

    tau_u: the utility threshold. A documented default, not tuned: with lam = 0.1 a sibling
    stays worth the detour while its score exceeds 0.1 * (1 + 0.1 d), e.g. a 0.15-score sibling
    within 5 m or a 0.2 one within 10 m; below that the engine backtracks a level.

    strategy: one of STRATEGIES. speculative: push the best room, area and pillar as each
    pruning level resolves (else wait for the full pruning before moving). max_rounds: logical
    prunings (the first plus re-prunings after an exhausted sub-tree). passes: searches of
    the whole tree (a second pass looks again where the random detections missed).

    Verification: pillar_radius, m, how close to a pillar's key entity the robot stands to
    look at it (added to half the entity's footprint diagonal, at most `pillar_radius_max`);
    confirm_confidence: the VLM confidence that makes a candidate seen from afar (at a pillar
    or on the move) worth a close-range check; close_confidence: the confidence the close-range
    check needs for STOP (0.8: every attribute of the query read and matching, or one unread;
    the offline VLM's factors are 0.85 per unread attribute, 0.7 for a differing detail).
    Close-range check: drive to `stop_radius` m of the candidate, or farther where the tilted
    camera would lose it at its height (an object on the floor or on a tall shelf), look at
    it at each of `close_angles` (rad), take the detections of the target category within
    `match_radius` m of it, group them by object (views within `instance_radius` m of a
    group's mean: two objects may lie side by side) and verify each group's merged view
    (majority attributes); confirmed, drive
    to `stop_radius` of it (arriving within `stop_tolerance` m, so inside the 1 m success
    radius) and STOP. When the agent's map has no way that near, it tries
    `approach_fallbacks` (m) in turn; when the candidate is not seen from there (occluded),
    it looks once more from within `standpoint_radius` m of the point at that distance on the
    line it was first seen along.
    Views: the robot stands far enough from a pillar for its camera to see `view_height` m
    above the key entity's top, and from a candidate to see it, `view_margin` rad inside the
    image's edges; never farther than `view_radius_max` m. min_detection_score:
    detections below it are not candidates; look_angles: rad, headings relative to a pillar
    looked at; revisit_radius, m: a candidate within this distance of one already checked is
    not sent to the VLM again.
    """

    k: int = 2
    lam: float = 0.1
    tau_u: float = 0.1
    strategy: str = "utility"
    speculative: bool = True
    max_rounds: int = 12
    passes: int = 2
    pillar_radius: float = 0.5
    pillar_radius_max: float = 1.6
    stop_radius: float = 0.7
    stop_tolerance: float = 0.05
    standpoint_radius: float = 0.3
    approach_fallbacks: tuple[float, ...] = (1.2, 1.7)
    confirm_confidence: float = 0.5
    close_confidence: float = 0.8
    min_detection_score: float = 0.2
    look_angles: tuple[float, ...] = (0.0, 0.6, -0.6)
    close_angles: tuple[float, ...] = (0.0, 0.3, -0.3)
    match_radius: float = 0.4
    instance_radius: float = 0.15
    revisit_radius: float = 0.25
    view_height: float = 0.1
    view_margin: float = 0.05
    view_radius_max: float = 2.5

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise InputError(f"unknown strategy {self.strategy!r} (known: {', '.join(STRATEGIES)})")
        if self.k < 1 or self.lam < 0 or self.tau_u < 0 or min(self.max_rounds, self.passes) < 1:
            raise InputError(
                f"search needs k >= 1, lam >= 0, tau_u >= 0, max_rounds and passes >= 1: {self}"
            )

    @property
    def effective_lam(self) -> float:
        return 0.0 if self.strategy == "score" else self.lam

    @property
    def effective_tau(self) -> float:
        return 0.0 if self.strategy == "siblings" else self.tau_u
