"""`heven demo`: two generated homes, a scripted robot driving a shortest path, its metrics."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from heven.bench.episodes import generate_episodes, save_episodes, target_and_distractors
from heven.bench.metrics import SearchTime, score_episode
from heven.bench.oracle import drive_to_region, plan_route
from heven.core import InputError
from heven.core.io import write_json_atomic
from heven.world.generation import generate_scenes
from heven.world.navigation import NavGrid
from heven.world.render import render_scene
from heven.world.robot import SimRobot
from heven.world.scene import save_scene

DEMO_HOMES = 2


def run_demo(out: Path, seed: int = 0) -> dict:
    """Generate two multi-room homes into `out`/scenes, draw one search episode in the first,
    drive the oracle (shortest path, then STOP) and score it. Returns a JSON-ready summary and
    writes `episode.png`, `episodes.jsonl` and `result.json` into `out`."""
    started = time.perf_counter()
    scenes = list(generate_scenes("multi-room", DEMO_HOMES, seed))
    for scene in scenes:
        save_scene(scene, out / "scenes" / f"{scene.id}.json")
    episodes = list(generate_episodes(scenes[:1], per_scene=1, seed=seed))
    if not episodes:
        raise InputError(f"seed {seed}: the first demo home has no usable target")
    episode, scene = episodes[0], scenes[0]
    save_episodes(episodes, out / "episodes.jsonl")

    grid = NavGrid.from_scene(scene)
    target, distractors = target_and_distractors(scene, episode)
    with SimRobot(scene, start=episode.start_pose) as robot:
        target_xy = np.array(target.box.center[:2])
        plan, goal = plan_route(scene, robot.config.body.radius, episode.start_pose.xy, target_xy)
        drive = drive_to_region(robot, plan, goal)
    result = score_episode(
        grid,
        target,
        distractors,
        drive.trajectory,
        drive.end_reason,
        episode_id=episode.id,
        shortest_path=episode.shortest_path,
        search_time=SearchTime(total=drive.moving_seconds, moving=drive.moving_seconds),
    )
    picture = out / "episode.png"
    render_scene(scene, picture, drive.trajectory, title=episode.query, highlight=target.id)
    summary = {
        "homes": [s.id for s in scenes],
        "rooms": [len(s.rooms) for s in scenes],
        "episode": episode.id,
        "query": episode.query,
        "frames": drive.frames,
        "result": result.to_dict(),
        "png": str(picture),
        "wall_seconds": round(time.perf_counter() - started, 2),
    }
    write_json_atomic(out / "result.json", summary)
    return summary


def format_demo(summary: dict) -> str:
    """The demo's summary as a few readable lines."""
    r = summary["result"]
    homes = zip(summary["homes"], summary["rooms"], strict=True)
    rooms = ", ".join(f"{home} ({n} rooms)" for home, n in homes)
    return "\n".join(
        [
            f"homes:    {rooms}",
            f"episode:  {summary['episode']}: {summary['query']!r} ({r['size_class']} target)",
            f"result:   {'success' if r['success'] else 'failure'} ({r['end_reason']}), "
            f"SPL {r['spl']:.2f}, D2G {r['d2g']:.2f} m, {r['steps']:.0f} steps, "
            f"CE {int(r['category_error'])}",
            f"path:     {r['path_length']:.2f} m travelled, shortest {r['shortest_path']:.2f} m, "
            f"{r['search_time']['total']:.1f} virtual s, {summary['frames']} depth frames",
            f"picture:  {summary['png']}",
            f"took {summary['wall_seconds']:.1f} s of wall time",
        ]
    )
