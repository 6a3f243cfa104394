"""Episode metrics: SR, SPL, D2G, steps, CE and search time (DESIGN.md, Benchmark definitions;
docs/metrics.md relates each to habitat-lab's).

Ground truth enters the benchmark here and nowhere else: `score_episode` takes the world's
navigation grid, the target instance, its same-category distractors and the trajectory the
robot drove, and returns an `EpisodeResult`; `aggregate` averages results overall and by the
target's size class.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from heven.core import SIZE_CLASSES, InputError, motion_steps, size_class, wrap_angle
from heven.core.grid import FloorGrid
from heven.world.scene import SmallObject

END_REASONS = ("stop", "step_limit", "gave_up", "error")
"""How an episode ends: the agent called STOP; it used up the step limit; it ended without
STOP (nothing left to search); or it failed. Only "stop" can succeed."""

_STEP_EPS = 1e-6  # steps: rounding slack when comparing with the step limit


@dataclass(frozen=True)
class MetricsConfig:
    """success_radius: m, horizontal distance from the target instance's centre within which a
    STOP succeeds (the paper's 1.0 m). step_limit: steps after which an episode ends (500)."""

    success_radius: float = 1.0
    step_limit: float = 500.0


@dataclass(frozen=True)
class SearchTime:
    """Virtual seconds of one episode: `total` from query to STOP, and how much of it the robot
    spent moving, waiting for the VLM (not moving), and verifying candidates."""

    total: float = 0.0
    moving: float = 0.0
    waiting_vlm: float = 0.0
    verifying: float = 0.0


@dataclass(frozen=True)
class EpisodeResult:
    """The score of one episode. Distances in metres, times in virtual seconds.

    success: STOP within the success radius of the target. category_error: STOP within it of
    a wrong instance of the target's category, and not a success. spl: success * l / max(p, l).
    d2g: geodesic distance from the end position to the target's success region (0 within the
    success radius, inf if unreachable). steps: motion steps (heven.core.motion_steps) up to the
    end. path_length: p, the length travelled. shortest_path: l, the geodesic from the start to
    the success region.
    """

    episode_id: str
    category: str
    size_class: str
    end_reason: str
    success: bool
    category_error: bool
    spl: float
    d2g: float
    steps: float
    path_length: float
    shortest_path: float
    search_time: SearchTime = field(default_factory=SearchTime)
    vlm_tokens: int = 0
    vlm_seconds: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def success_weighted_path_length(success: bool, shortest: float, travelled: float) -> float:
    """SPL of one episode: S * l / max(p, l).

    The case l = p = 0 (a start inside the success region and an immediate STOP) scores 1 on
    success: the robot did the optimal thing. habitat-lab computes 0 / 0 there; our episodes
    never start inside the region, so the guard only keeps the function total.
    """
    if not success or not math.isfinite(shortest):
        return 0.0
    longest = max(travelled, shortest)
    return 1.0 if longest == 0.0 else shortest / longest


def trajectory_steps(trajectory: np.ndarray) -> np.ndarray:
    """Cumulative motion steps at each pose of a (T, 3) [x, y, yaw] trajectory, (T,) (0 first).
    Each pose-to-pose motion costs heven.core.motion_steps(distance, heading change)."""
    poses = _as_trajectory(trajectory)
    distances = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    turns = [wrap_angle(float(dyaw)) for dyaw in np.diff(poses[:, 2])]
    per_motion = [motion_steps(d, t) for d, t in zip(distances.tolist(), turns, strict=True)]
    return np.concatenate([[0.0], np.cumsum(per_motion)])


def _as_trajectory(trajectory: np.ndarray) -> np.ndarray:
    poses = np.asarray(trajectory, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 3 or len(poses) == 0:
        raise InputError(f"a trajectory is a (T, 3) array of x, y, yaw (got {poses.shape})")
    return poses


def score_episode(
    grid: FloorGrid,
    target: SmallObject,
    distractors: Sequence[SmallObject],
    trajectory: np.ndarray,
    end_reason: str,
    *,
    episode_id: str = "",
    shortest_path: float | None = None,
    search_time: SearchTime | None = None,
    vlm_tokens: int = 0,
    vlm_seconds: float = 0.0,
    config: MetricsConfig | None = None,
) -> EpisodeResult:
    """Score one episode against ground truth.

    grid: the world's navigation grid. target: the instance searched for; distractors: the
    other instances of its category. trajectory: (T, 3) [x, y, yaw] poses from the start to
    the end. end_reason: one of END_REASONS. shortest_path: l if known (the episode stores
    it), else computed on `grid`. A trajectory that goes past the step limit is cut where the
    limit is reached and ends as "step_limit", whatever the agent reported.
    """
    cfg = config or MetricsConfig()
    if end_reason not in END_REASONS:
        raise InputError(f"unknown end reason {end_reason!r} (known: {', '.join(END_REASONS)})")
    poses = _as_trajectory(trajectory)
    steps = trajectory_steps(poses)
    if steps[-1] > cfg.step_limit + _STEP_EPS:
        last = int(np.searchsorted(steps, cfg.step_limit - _STEP_EPS))
        poses, steps, end_reason = poses[: last + 1], steps[: last + 1], "step_limit"

    target_xy = np.array(target.box.center[:2])
    region = grid.success_region(target_xy, cfg.success_radius)
    if shortest_path is None:
        shortest_path = grid.geodesic_distance(poses[0, :2], region)
    travelled = float(np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1).sum())
    end_xy = poses[-1, :2]

    stopped = end_reason == "stop"
    in_region = _within(end_xy, target, cfg.success_radius)
    success = stopped and in_region
    near_wrong = any(_within(end_xy, other, cfg.success_radius) for other in distractors)
    return EpisodeResult(
        episode_id=episode_id,
        category=target.category,
        size_class=size_class(target.category),
        end_reason=end_reason,
        success=success,
        category_error=stopped and not success and near_wrong,
        spl=success_weighted_path_length(success, shortest_path, travelled),
        d2g=0.0 if in_region else grid.geodesic_distance(end_xy, region),
        steps=float(steps[-1]),
        path_length=travelled,
        shortest_path=float(shortest_path),
        search_time=search_time or SearchTime(),
        vlm_tokens=vlm_tokens,
        vlm_seconds=vlm_seconds,
    )


def _within(xy: np.ndarray, obj: SmallObject, radius: float) -> bool:
    return math.hypot(xy[0] - obj.box.center[0], xy[1] - obj.box.center[1]) <= radius


def _means(results: list[EpisodeResult]) -> dict:
    """Means of one group of results (SR and CE in percent)."""
    n = len(results)
    if n == 0:
        return {"episodes": 0}
    finite_d2g = [r.d2g for r in results if math.isfinite(r.d2g)]

    def mean(values: Iterable[float]) -> float:
        return float(np.mean(list(values)))

    return {
        "episodes": n,
        "sr_pct": 100.0 * mean(r.success for r in results),
        "spl": mean(r.spl for r in results),
        "d2g": mean(finite_d2g) if finite_d2g else math.inf,
        "d2g_unreachable": n - len(finite_d2g),
        "steps": mean(r.steps for r in results),
        "ce_pct": 100.0 * mean(r.category_error for r in results),
        "path_length": mean(r.path_length for r in results),
        "search_time": mean(r.search_time.total for r in results),
        "time_moving": mean(r.search_time.moving for r in results),
        "time_waiting_vlm": mean(r.search_time.waiting_vlm for r in results),
        "time_verifying": mean(r.search_time.verifying for r in results),
        "vlm_tokens": mean(r.vlm_tokens for r in results),
        "vlm_seconds": mean(r.vlm_seconds for r in results),
    }


def aggregate(results: Iterable[EpisodeResult]) -> dict:
    """Means over all results and by size class: {"overall": {...}, "by_size": {"large":
    {...}, "medium": {...}, "small": {...}}}. SR and CE in percent; D2G over the episodes
    whose end is reachable (their count in "d2g_unreachable")."""
    results = list(results)
    return {
        "overall": _means(results),
        "by_size": {c: _means([r for r in results if r.size_class == c]) for c in SIZE_CLASSES},
    }
