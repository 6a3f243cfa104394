"""Search episodes: a start pose in a scene, a target instance and the user's query for it.

`generate_episodes` draws episodes deterministically from a seed; `save_episodes` and
`load_episodes` keep them in a versioned JSONL file: a header line
`{"format": "heven-episodes", "version": 1}`, then one episode per line.

A query names the target's category and a subset of its attributes that no other instance of
that category in the scene shares ("find my brown leather wallet with a zip"), in one of
several phrasings; both the subset and the phrasing are drawn by the seeded generator.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import os
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from heven.core import (
    TARGET_CATEGORIES,
    HevenError,
    InputError,
    Pose2D,
    SceneFormatError,
    size_class,
)
from heven.core.io import write_bytes_atomic
from heven.world.mjcf import RobotBodyConfig
from heven.world.navigation import NavGrid, NavGridConfig
from heven.world.robot import SimRobot, SimRobotConfig
from heven.world.scene import Scene, SmallObject

log = logging.getLogger(__name__)

EPISODES_FORMAT = "heven-episodes"
EPISODES_VERSION = 1

QUERY_TEMPLATES: tuple[str, ...] = (
    "find my {target}",
    "help me find my {target}",
    "please look for my {target}",
    "I lost my {target}. Can you help?",
    "search the home for my {target}",
    "take me to my {target}",
    "locate the {target}",
    "go to the {target}",
)

# Attributes said before the category, in this order; "detail" follows it ("with a zip");
# any other attribute is said before these, in alphabetical order of its name.
_ADJECTIVE_ORDER = ("size", "color", "material")


@dataclass(frozen=True)
class EpisodeConfig:
    """success_radius: m, as in bench.metrics. robot_radius: m, the robot whose free space
    holds the start. min_shortest_path: m, the least geodesic distance from the start to the
    success region. templates: query phrasings, each with one "{target}" slot."""

    success_radius: float = 1.0
    robot_radius: float = 0.25
    min_shortest_path: float = 1.0
    templates: tuple[str, ...] = QUERY_TEMPLATES


class Episode(BaseModel):
    """One search episode. start: [x, y, yaw] (m, m, rad), on navigable floor, outside the
    target's success region. shortest_path: l, the geodesic from the start to that region, m."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(min_length=1)
    scene_id: str = Field(min_length=1)
    start: Annotated[list[float], Field(min_length=3, max_length=3)]
    target_id: str = Field(min_length=1)
    category: str
    size_class: str
    query: str = Field(min_length=1)
    shortest_path: float = Field(ge=0)

    @field_validator("category")
    @classmethod
    def _target_category(cls, category: str) -> str:
        if category not in TARGET_CATEGORIES:
            raise ValueError(f"{category!r} is not a target category")
        return category

    @property
    def start_pose(self) -> Pose2D:
        return Pose2D.from_list(self.start)


@dataclass(frozen=True)
class SkippedTarget:
    """A target instance that got no episode, and why."""

    scene_id: str
    object_id: str
    reason: str


@dataclass(frozen=True)
class EpisodeSet:
    """Generated episodes, in order, and the targets skipped on the way."""

    episodes: list[Episode]
    skipped: list[SkippedTarget] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.episodes)

    def __iter__(self) -> Iterator[Episode]:
        return iter(self.episodes)


def describe(obj: SmallObject, keys: Sequence[str]) -> str:
    """The object's category with the attributes named by `keys`, in English word order:
    e.g. "brown leather wallet with a zip"."""
    chosen = set(keys)
    others = sorted(k for k in chosen if k not in _ADJECTIVE_ORDER and k != "detail")
    adjectives = [obj.attributes[k] for k in [*others, *_ADJECTIVE_ORDER] if k in chosen]
    words = [*adjectives, obj.category]
    if "detail" in chosen:
        words.append(obj.attributes["detail"])
    return " ".join(words)


def distinguishing_keys(target: SmallObject, others: Sequence[SmallObject]) -> list[tuple]:
    """Every subset (sorted tuple) of the target's attribute names whose values no other
    instance matches on all of them; empty if no subset singles the target out."""
    names = sorted(target.attributes)
    subsets = itertools.chain.from_iterable(
        itertools.combinations(names, n) for n in range(len(names) + 1)
    )
    return [
        keys
        for keys in subsets
        if not any(all(o.attributes.get(k) == target.attributes[k] for k in keys) for o in others)
    ]


def _query(
    target: SmallObject, candidates: list[tuple], rng: np.random.Generator, cfg: EpisodeConfig
) -> str:
    """A query naming `target` with one of the distinguishing attribute subsets `candidates`;
    the number of attributes is drawn between the fewest that suffice and all of them."""
    fewest = min(len(keys) for keys in candidates)
    size = int(rng.integers(fewest, len(target.attributes) + 1))
    sized = [keys for keys in candidates if len(keys) == size]
    keys = sized[int(rng.integers(len(sized)))]
    template = cfg.templates[int(rng.integers(len(cfg.templates)))]
    return template.format(target=describe(target, keys))


def _scene_rng(seed: int, scene_id: str) -> np.random.Generator:
    """A generator for one scene: depends on the seed and the scene id, not on list order."""
    return np.random.default_rng([seed, zlib.crc32(scene_id.encode("utf-8"))])


@dataclass(frozen=True)
class _Usable:
    target: SmallObject
    region: np.ndarray  # (H, W) bool, the success region
    candidates: list[tuple]  # distinguishing attribute subsets


def _usable_targets(
    scene: Scene, grid: NavGrid, cfg: EpisodeConfig
) -> tuple[list[_Usable], list[SkippedTarget]]:
    """Targets that can get an episode, and the others with the reason. A target needs free
    floor within the success radius, free floor connected to it at least `min_shortest_path`
    beyond the radius (straight line, so also geodesically), and distinguishing attributes."""
    labels = grid.components()
    centres = grid.to_world(np.indices(grid.shape).transpose(1, 2, 0))
    targets = [o for o in scene.objects if o.is_target_category]
    usable, skipped = [], []
    for target in targets:
        xy = np.array(target.box.center[:2])
        region = grid.success_region(xy, cfg.success_radius)
        connected = np.isin(labels, np.unique(labels[region])) & grid.free
        reach = cfg.success_radius + cfg.min_shortest_path + grid.resolution
        far = np.hypot(*(centres - xy).transpose(2, 0, 1)) >= reach
        others = [o for o in targets if o.category == target.category and o.id != target.id]
        candidates = distinguishing_keys(target, others)
        if not region.any():
            reason = f"no free floor within {cfg.success_radius} m"
        elif not (connected & far).any():
            reason = f"no connected free floor {cfg.min_shortest_path} m beyond the success radius"
        elif not candidates:
            reason = "its attributes match another instance of its category"
        else:
            usable.append(_Usable(target, region, candidates))
            continue
        skipped.append(SkippedTarget(scene.id, target.id, reason))
    return usable, skipped


def _scene_episodes(
    scene: Scene, count: int, rng: np.random.Generator, cfg: EpisodeConfig
) -> tuple[list[Episode], list[SkippedTarget]]:
    grid = NavGrid.from_scene(scene, NavGridConfig(robot_radius=cfg.robot_radius))
    usable, skipped = _usable_targets(scene, grid, cfg)
    body = SimRobot(scene, SimRobotConfig(body=RobotBodyConfig(radius=cfg.robot_radius)))
    episodes: list[Episode] = []
    order = rng.permutation(len(usable))
    for k in range(count if usable else 0):
        chosen = usable[order[k % len(usable)]]
        field_ = grid.distance_field(chosen.region)
        starts = np.argwhere(np.isfinite(field_) & (field_ >= cfg.min_shortest_path))
        cell, start = _draw_start(body, grid, starts, rng)
        episodes.append(
            Episode(
                id=f"{scene.id}-e{k:03d}",
                scene_id=scene.id,
                start=start.to_list(),
                target_id=chosen.target.id,
                category=chosen.target.category,
                size_class=size_class(chosen.target.category),
                query=_query(chosen.target, chosen.candidates, rng, cfg),
                shortest_path=float(field_[cell[0], cell[1]]),
            )
        )
    return episodes, skipped


#: Draws of a start cell before a scene is refused (a draw fails only where a cell grazes).
START_ATTEMPTS = 100


def _draw_start(
    body: SimRobot, grid: NavGrid, starts: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, Pose2D]:
    """A start cell of `starts` (K, 2) and its pose (seeded yaw) where the simulated body
    touches nothing: a free cell's centre may graze furniture by the grid's half-cell slack."""
    for _ in range(START_ATTEMPTS):
        cell = starts[int(rng.integers(len(starts)))]
        x, y = grid.to_world(cell)
        yaw = round(float(rng.uniform(-math.pi, math.pi)), 4)
        pose = Pose2D(round(float(x), 4), round(float(y), 4), yaw)
        if body.is_free(pose):
            return cell, pose
    raise HevenError(f"scene {body.scene.id}: no collision-free start in {START_ATTEMPTS} draws")


def generate_episodes(
    scenes: Sequence[Scene], per_scene: int, seed: int, config: EpisodeConfig | None = None
) -> EpisodeSet:
    """`per_scene` episodes in each scene, deterministic from `seed`.

    Targets are taken in a seeded random order, cycling when a scene has fewer usable targets
    than `per_scene`; each episode draws a start uniformly over the free cells that reach the
    target's success region at least `min_shortest_path` away. Targets with no usable success
    region, no such start, or no distinguishing attributes are skipped and listed.
    """
    cfg = config or EpisodeConfig()
    if per_scene < 1:
        raise InputError(f"episodes per scene must be >= 1 (got {per_scene})")
    if seed < 0:
        raise InputError(f"seed must be >= 0 (got {seed})")
    episodes, skipped = [], []
    for scene in scenes:
        made, missed = _scene_episodes(scene, per_scene, _scene_rng(seed, scene.id), cfg)
        if not made:
            log.warning("scene %s: no usable target, no episode", scene.id)
        episodes.extend(made)
        skipped.extend(missed)
    if skipped:
        log.info("skipped %d target instances without a usable success region", len(skipped))
    return EpisodeSet(episodes, skipped)


def target_and_distractors(scene: Scene, episode: Episode) -> tuple[SmallObject, list]:
    """The episode's target instance in `scene` and the other instances of its category
    (what bench.metrics.score_episode needs). Raise InputError if the target is missing."""
    if episode.scene_id != scene.id:
        raise InputError(f"episode {episode.id} is for scene {episode.scene_id}, not {scene.id}")
    try:
        target = scene.object_by_id(episode.target_id)
    except KeyError:
        raise InputError(
            f"episode {episode.id}: scene {scene.id} has no object {episode.target_id!r}"
        ) from None
    others = [o for o in scene.objects if o.category == target.category and o.id != target.id]
    return target, others


def save_episodes(episodes: Sequence[Episode] | EpisodeSet, path: str | os.PathLike) -> None:
    """Write episodes to a JSONL file atomically (header line, then one episode a line)."""
    header = json.dumps({"format": EPISODES_FORMAT, "version": EPISODES_VERSION})
    lines = [header, *(episode.model_dump_json() for episode in episodes)]
    write_bytes_atomic(path, ("\n".join(lines) + "\n").encode("utf-8"))


def load_episodes(path: str | os.PathLike) -> list[Episode]:
    """Read an episode file; raise SceneFormatError naming the line and field of a problem."""
    source = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise SceneFormatError(source, "(file)", err.strerror or str(err)) from None
    if not lines:
        raise SceneFormatError(source, "line 1", "empty file, expected a heven-episodes header")
    header = _json_line(source, 1, lines[0])
    if header.get("format") != EPISODES_FORMAT:
        raise SceneFormatError(source, "line 1: format", f"expected {EPISODES_FORMAT!r}")
    version = header.get("version")
    if not isinstance(version, int) or not 1 <= version <= EPISODES_VERSION:
        reason = f"version {version!r} is not one this HEVEN reads (1-{EPISODES_VERSION})"
        raise SceneFormatError(source, "line 1: version", reason)
    episodes = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        try:
            episodes.append(Episode.model_validate(_json_line(source, number, line)))
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(part) for part in first["loc"]) or "(line)"
            raise SceneFormatError(source, f"line {number}: {where}", first["msg"]) from None
    return episodes


def _json_line(source: str, number: int, line: str) -> dict:
    try:
        data = json.loads(line)
    except json.JSONDecodeError as err:
        raise SceneFormatError(source, f"line {number}", f"not JSON ({err.msg})") from None
    if not isinstance(data, dict):
        raise SceneFormatError(source, f"line {number}", "expected a JSON object")
    return data
