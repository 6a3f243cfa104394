"""One benchmark episode: wire the simulated robot and detector, the agent and the VLM, run,
and score against ground truth.

Ground truth enters only through `score_episode` (and the oracle, which is defined by knowing
the target). The agent sees the start pose, its own memory (SST and floor grid from memory
construction; none for the no-memory baseline), the query, and the observations of the
simulated robot.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np

from heven.agent.baselines import NoMemoryPlanner
from heven.agent.runtime import RuntimeConfig, run_virtual
from heven.agent.search import SearchPlanner
from heven.bench.episodes import Episode, target_and_distractors
from heven.bench.memory import SceneMemory
from heven.bench.methods import Method
from heven.bench.metrics import MetricsConfig, SearchTime, score_episode
from heven.bench.oracle import OracleConfig, drive_to_region, plan_route
from heven.core import VLM
from heven.world.detector import DetectorConfig, SimulatedDetector
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot
from heven.world.scene import Scene, SmallObject


@dataclass(frozen=True)
class EpisodeConfig:
    """runtime: the agent's runtime (step limit, camera interval, controller). metrics: the
    success radius and step limit of scoring. oracle: the oracle's drive."""

    runtime: RuntimeConfig = field(default_factory=RuntimeConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    oracle: OracleConfig = field(default_factory=OracleConfig)


@dataclass
class EpisodeRun:
    """A finished episode: its results row (JSON-ready), its trajectory (T, 3) and, for the
    search methods, the planner's decisions."""

    row: dict
    trajectory: np.ndarray
    decisions: list = field(default_factory=list)


def detector_seed(seed: int, episode_id: str) -> int:
    """The simulated detector's seed for one episode: from the bench seed and the episode id."""
    return (seed * 1_000_003 + zlib.crc32(episode_id.encode("utf-8"))) % 2**32


@dataclass
class AgentRun:
    """What a search method did, before scoring: trajectory (T, 3), how and why it ended, the
    time split, the VLM cost, and the planner's decisions (JSON-ready)."""

    trajectory: np.ndarray
    end_reason: str
    reason: str
    times: SearchTime
    tokens: int = 0
    vlm_seconds: float = 0.0
    vlm_calls: int = 0
    idle_fraction: float = 0.0
    decisions: list = field(default_factory=list)


def run_search(
    robot: SimRobot,
    query: str,
    method: Method,
    memory: SceneMemory | None,
    vlm: VLM,
    config: EpisodeConfig | None = None,
) -> AgentRun:
    """Run a search method for `query` from the robot's pose, on the virtual clock (the
    no-memory method ignores `memory`)."""
    cfg = config or EpisodeConfig()
    planner: SearchPlanner | NoMemoryPlanner
    if method.kind == "no-memory":
        planner = NoMemoryPlanner(
            vlm, query, lambda: robot.pose, robot.clock, method.search, method.no_memory
        )
        grid = planner.grid
    else:
        if memory is None:
            raise ValueError(f"method {method.name} needs the scene's memory")
        sst = memory.ssts[method.sst_depth]
        planner = SearchPlanner(
            sst, vlm, query, memory.grid, lambda: robot.pose, robot.clock, method.search
        )
        grid = memory.grid
    record = run_virtual(robot, planner, grid, cfg.runtime)
    t = record.times
    return AgentRun(
        record.poses(),
        record.end_reason,
        record.reason,
        SearchTime(record.total_time, t["moving"], t["waiting_vlm"], t["verifying"]),
        record.tokens,
        record.vlm_seconds,
        len(record.calls),
        record.idle_fraction,
        [d.to_dict() for d in planner.decisions],
    )


def failed_episode(
    scene: Scene, episode: Episode, method: Method, reason: str, config: EpisodeConfig | None = None
) -> EpisodeRun:
    """The row of an episode that could not run (e.g. its start collides in the simulator):
    scored as an "error" that never left the start."""
    truth = target_and_distractors(scene, episode)
    run = AgentRun(np.array([episode.start]), "error", reason, SearchTime())
    return _scored(scene, episode, method, run, config or EpisodeConfig(), truth)


def run_episode(
    scene: Scene,
    episode: Episode,
    method: Method,
    memory: SceneMemory | None,
    vlm: VLM | None,
    seed: int = 0,
    config: EpisodeConfig | None = None,
) -> EpisodeRun:
    """Run `method` on `episode` in `scene` and score it. `memory` and `vlm` are needed by
    the search methods (the no-memory one needs only `vlm`), not by the oracle."""
    cfg = config or EpisodeConfig()
    truth = target_and_distractors(scene, episode)
    detector = SimulatedDetector(scene, DetectorConfig(seed=detector_seed(seed, episode.id)))
    with SimRobot(scene, start=episode.start_pose, detector=detector) as robot:
        if method.kind == "oracle":
            grid, goal = plan_route(
                scene,
                robot.config.body.radius,
                robot.pose.xy,
                np.array(truth[0].box.center[:2]),
                cfg.oracle,
                cfg.metrics.success_radius,
            )
            drive = drive_to_region(robot, grid, goal, cfg.oracle)
            times = SearchTime(drive.moving_seconds, drive.moving_seconds)
            run = AgentRun(drive.trajectory, drive.end_reason, "", times)
        else:
            if vlm is None:
                raise ValueError(f"method {method.name} needs a VLM")
            run = run_search(robot, episode.query, method, memory, vlm, cfg)
    return _scored(scene, episode, method, run, cfg, truth)


def _scored(
    scene: Scene,
    episode: Episode,
    method: Method,
    run: AgentRun,
    cfg: EpisodeConfig,
    truth: tuple[SmallObject, list[SmallObject]],
) -> EpisodeRun:
    """A run scored against the episode's ground truth (target, distractors): its results
    row, rounded."""
    target, distractors = truth
    result = score_episode(
        NavGrid.from_scene(scene),
        target,
        distractors,
        run.trajectory,
        run.end_reason,
        episode_id=episode.id,
        shortest_path=episode.shortest_path,
        search_time=run.times,
        vlm_tokens=run.tokens,
        vlm_seconds=run.vlm_seconds,
        config=cfg.metrics,
    )
    row = {
        "episode": episode.id,
        "scene": scene.id,
        "method": method.name,
        **result.to_dict(),
        "reason": run.reason,
        "vlm_calls": run.vlm_calls,
        "idle_fraction": run.idle_fraction,
    }
    return EpisodeRun(rounded(row), run.trajectory, run.decisions)


def rounded(value):
    """Floats rounded to 6 decimals, recursively: stable, compact result lines."""
    if isinstance(value, float):
        return round(value, 6)
    if isinstance(value, dict):
        return {k: rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [rounded(v) for v in value]
    return value
