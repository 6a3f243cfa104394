"""`heven explore` and `heven eval perception`: memory construction on a scene, and how well
the agent's maps match the scene's ground truth."""

from __future__ import annotations

import os
from pathlib import Path

from heven.bench.eval_perception import evaluate_perception
from heven.bench.explore_run import explore_scene, load_exploration, save_exploration
from heven.core.io import write_json_atomic
from heven.world.navigation import NavGrid
from heven.world.render import render_scene
from heven.world.scene import load_scene


def explore_command(scene_file: str | os.PathLike, out: str | os.PathLike, seed: int) -> dict:
    """Explore the scene's memory-construction view from a seeded start; write the exploration
    folder `out` (maps, object map, `summary.json`, `exploration.png`) and return coverage
    (fraction of the ground-truth free space observed), steps, objects, rooms and seconds."""
    out = Path(out)
    scene = load_scene(scene_file)
    result, object_map = explore_scene(scene, seed)
    save_exploration(out, scene.id, seed, result, object_map)
    view = scene.memory_construction_view()
    truth = NavGrid.from_scene(view)
    render_scene(view, out / "exploration.png", result.trajectory[:, 1:], title=scene.id)
    summary = {
        "scene": scene.id,
        "coverage": result.map.explored_fraction(truth.free, truth.origin, truth.resolution),
        "steps": result.steps,
        "objects": len(object_map.objects()),
        "rooms": len(result.rooms.rooms),
        "seconds": result.wall_seconds,
        "virtual_seconds": result.virtual_seconds,
        "stop_reason": result.stop_reason,
        "out": str(out),
    }
    write_json_atomic(out / "summary.json", summary)
    return summary


def eval_perception_command(explore_dir: str | os.PathLike, scene_file: str | os.PathLike) -> dict:
    """Compare an exploration folder's maps with the ground truth of the scene it explored."""
    loaded = load_exploration(explore_dir)
    view = load_scene(scene_file).memory_construction_view()
    return evaluate_perception(view, loaded.object_map, loaded.occupancy, loaded.rooms)
