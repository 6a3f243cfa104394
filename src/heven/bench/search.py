"""`heven search SCENE --query ...`: one search in a scene, explained.

`search_scene` builds (or reuses) the scene's memory, places the robot at a seeded free pose,
runs a search method for the query and, when the query names a target instance of the scene,
scores the episode against it (ground truth for the metrics only). `format_search` gives a
readable account of each decision; `trajectory_png` draws the trajectory over the SST.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from heven.agent.sst import SST
from heven.agent.sst.render import map_figure, save_figure
from heven.bench.explore_run import load_exploration
from heven.bench.memory import SceneMemory, scene_memory, search_grid
from heven.bench.methods import resolve_methods
from heven.bench.metrics import score_episode
from heven.bench.runner import EpisodeConfig, run_search
from heven.core import InputError
from heven.core.grid import FloorGrid
from heven.vlm import VLMConfig, make_vlm
from heven.world.detector import DetectorConfig, SimulatedDetector
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot, sample_free_pose
from heven.world.scene import Scene, SmallObject, load_scene


def named_target(scene: Scene, query: str, end_xy: np.ndarray | None = None) -> SmallObject | None:
    """The scene's instance the query names: of a target category named in the query, the one
    whose attribute values share the most words with it (None if no category is named). When
    several share as many ("find my keys" in a home with five), the one nearest to `end_xy`
    (where the search ended) counts: the query named them all alike; else the first by id."""
    words = set(re.findall(r"[a-z]+", query.lower()))
    named = [o for o in scene.objects if o.is_target_category and o.category in words]

    def overlap(obj: SmallObject) -> int:
        values = " ".join(obj.attributes.values()).lower()
        return len(words & set(re.findall(r"[a-z]+", values)))

    best = max((overlap(o) for o in named), default=None)
    tied = sorted((o for o in named if overlap(o) == best), key=lambda o: o.id)
    if not tied:
        return None
    if end_xy is None:
        return tied[0]
    return min(tied, key=lambda o: float(np.linalg.norm(np.array(o.box.center[:2]) - end_xy)))


def search_scene(
    scene_path: str | os.PathLike,
    query: str,
    out: str | os.PathLike,
    *,
    sst: str | os.PathLike | None = None,
    method: str = "heven",
    vlm: str = "offline",
    vlm_config: VLMConfig | None = None,
    seed: int = 0,
) -> dict:
    """Search `query` in the scene file; writes `<out>/search.png`. The memory: `sst`, an
    SST file in a memory folder (`<cache>/<scene>/sst-L<depth>.json` beside its exploration,
    as `heven bench` writes them), or else built and cached in `<out>/cache`. Returns the
    episode record: query, method, start, end, metrics (None when the query names no
    instance of the scene), time split, VLM cost, decisions, png."""
    chosen = resolve_methods(method)[0]
    if chosen.kind == "oracle":
        raise InputError("heven search runs a search method, not the oracle")
    if not query.strip():
        raise InputError("the query must be a non-empty string")
    scene, out = load_scene(scene_path), Path(out)
    vlm_config = vlm_config or VLMConfig()
    if sst is not None:
        memory = memory_from_sst(sst, chosen.sst_depth)
    else:
        vlm_for_captions = make_vlm(vlm, vlm_config)
        memory = scene_memory(scene, out / "cache", seed, vlm_for_captions, (chosen.sst_depth,))
    detector = SimulatedDetector(scene, DetectorConfig(seed=seed))
    with SimRobot(scene, detector=detector) as robot:
        robot.teleport(sample_free_pose(robot, np.random.default_rng(seed)))
        start = robot.pose
        run = run_search(robot, query, chosen, memory, make_vlm(vlm, vlm_config))
    target = named_target(scene, query, run.trajectory[-1][:2])
    metrics = None
    if target is not None:
        others = [o for o in scene.objects if o.category == target.category and o.id != target.id]
        config = EpisodeConfig()
        metrics = score_episode(
            NavGrid.from_scene(scene),
            target,
            others,
            run.trajectory,
            run.end_reason,
            episode_id=f"{scene.id}-search",
            search_time=run.times,
            vlm_tokens=run.tokens,
            vlm_seconds=run.vlm_seconds,
            config=config.metrics,
        ).to_dict()
    png = out / "search.png"
    sst = memory.ssts[chosen.sst_depth]
    target_xy = np.array(target.box.center[:2]) if target is not None else None
    trajectory_png(sst, memory.grid, run.trajectory, png, query, target_xy)
    return {
        "scene": scene.id,
        "query": query,
        "method": chosen.name,
        "start": start.to_list(),
        "end": run.trajectory[-1].tolist(),
        "end_reason": run.end_reason,
        "reason": run.reason,
        "target": target.id if target is not None else None,
        "metrics": metrics,
        "time": vars(run.times),
        "vlm_calls": run.vlm_calls,
        "tokens": run.tokens,
        "vlm_seconds": run.vlm_seconds,
        "idle_fraction": run.idle_fraction,
        "decisions": run.decisions,
        "png": str(png),
    }


def memory_from_sst(path: str | os.PathLike, depth: int) -> SceneMemory:
    """The memory of an SST file that sits in a memory folder beside its exploration (the
    agent's floor grid); InputError if the exploration is missing or the depth differs."""
    path = Path(path)
    if not (path.parent / "exploration.json").exists():
        raise InputError(f"{path}: no exploration.json beside it (the agent's map is needed)")
    tree = SST.load(path)
    if tree.depth != depth:
        raise InputError(f"{path}: an L{tree.depth} SST, the method needs L{depth}")
    grid = search_grid(load_exploration(path.parent).occupancy)
    return SceneMemory(grid, {depth: tree})


def format_search(record: dict) -> str:
    """The search record as readable lines: each decision with its time, then the outcome."""
    lines = [f"query: {record['query']!r} in {record['scene']} ({record['method']})"]
    lines += [f"{d['time']:7.1f} s  {d['kind']:9} {d['text']}" for d in record["decisions"]]
    t = record["time"]
    lines.append(
        f"ended: {record['end_reason']} ({record['reason']}); {t['total']:.1f} s: moving "
        f"{t['moving']:.1f}, waiting for the VLM {t['waiting_vlm']:.1f}, verifying "
        f"{t['verifying']:.1f}; {record['vlm_calls']} VLM calls, {record['tokens']} tokens"
    )
    m = record["metrics"]
    if m is None:
        lines.append("metrics: the query names no object of this scene")
    else:
        lines.append(
            f"metrics: {'success' if m['success'] else 'failure'} (target {record['target']}), "
            f"SPL {m['spl']:.2f}, D2G {m['d2g']:.2f} m, {m['steps']:.0f} steps, "
            f"CE {int(m['category_error'])}"
        )
    lines.append(f"picture: {record['png']}")
    return "\n".join(lines)


def trajectory_png(
    sst: SST,
    grid: FloorGrid,
    trajectory: np.ndarray,
    path: str | os.PathLike,
    title: str = "",
    target_xy: np.ndarray | None = None,
    dpi: int = 110,
) -> None:
    """The agent's free space, the SST's pillars (key footprints, labelled), the trajectory
    (T, 2 or 3) from its start (circle) to its end (square), and the target (star), as a PNG
    written atomically."""
    from matplotlib.patches import Polygon

    figure, axes = map_figure(grid)
    for leaf in sst.leaves():
        if leaf.key is not None:
            axes.add_patch(
                Polygon(leaf.key.box.footprint(), closed=True, fc="tab:orange", alpha=0.5)
            )
            axes.text(*leaf.center, leaf.key.label.replace("_", " "), fontsize=5, ha="center")
    for node in sst.nodes.values():
        if node.kind == "room":
            axes.text(
                *node.center,
                node.caption[:24],
                fontsize=7,
                weight="bold",
                ha="center",
                color="tab:blue",
            )
    xy = np.asarray(trajectory, dtype=float)[:, :2]
    axes.plot(xy[:, 0], xy[:, 1], "-", lw=1.2, color="tab:red")
    axes.plot(*xy[0], "o", color="tab:red")
    axes.plot(*xy[-1], "s", color="tab:red")
    if target_xy is not None:
        axes.plot(*target_xy, "*", ms=12, color="gold", mec="black")
    axes.set_title(title[:80])
    save_figure(figure, path, dpi)
