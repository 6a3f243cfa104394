"""Update cost: a local SST update vs a full rebuild, on the same single moved object.

For each home (scene i of the multi-room suite from `--seed`): explore its memory-construction
view and build the SST (`heven.bench.sst_eval.build_scene_sst` pieces: object map, agent grid
and rooms, offline VLM). Then one small object that the SST holds is moved (seeded) onto the
top of another piece of furniture that is a pillar's key entity, and the simulated robot,
placed 1.0-1.6 m from that furniture facing it, makes `--frames` observations of the changed
scene. The same observations feed
- the local update: `SSTUpdater.apply` per frame (match, decay, re-attach, re-caption the
  touched areas and rooms) on the frames' sightings (`SSTUpdater.sightings`: boxes from depth
  and features, timed apart as `local_perception_seconds`, the embedding model loaded before),
- the full rebuild: `ObjectMap.integrate` of the frames (the map the rebuild starts from: its
  perception, not timed), then `build_sst` from scratch.
Reported per home and pooled: wall seconds of each, their ratio, the VLM caption calls and
the VLM's modelled latency (seconds the captions would take; the offline backend's latency
model), and whether the update put the moved object on the pillar of its new furniture.
Target (issue 5): the local update >= 20x faster than the full rebuild.

Usage: .venv/bin/python benchmarks/sst_update.py [--homes 3] [--seed 0] [--frames 2]
       [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np

from heven.agent.mapping.explore import ExploreConfig
from heven.agent.perception.embedding import DescriptionEmbedder
from heven.agent.sst.build import SSTBuilder, SSTConfig, build_sst, entities_of
from heven.agent.sst.update import SSTUpdater
from heven.bench.explore_run import explore_scene
from heven.bench.sst_eval import match_entities
from heven.core import InputError, Pose2D
from heven.core.io import write_json_atomic
from heven.vlm import make_vlm
from heven.world.detector import DetectorConfig, SimulatedDetector
from heven.world.generation import generate_scene
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot
from heven.world.scene import Scene


def _choose_move(scene: Scene, sst, rng: np.random.Generator):
    """(object id, new furniture id): a small object the SST holds, and another furniture
    with a top surface whose pillar is in the SST."""
    matched = match_entities(scene, sst.entities())
    held = sorted(e.id for e in matched.values() if not e.furniture and e.support is not None)
    keys = {
        matched[p.key.id].id
        for p in sst.of_kind("pillar")
        if p.key.id in matched and matched[p.key.id].furniture
    }
    furniture = scene.furniture_by_id()
    tops = sorted(
        f
        for f in keys
        if any(s.name == "top" and s.relation == "on" for s in furniture[f].surfaces)
    )
    obj = scene.object_by_id(held[int(rng.integers(len(held)))])
    targets = [f for f in tops if f != obj.support.furniture]
    return obj.id, targets[int(rng.integers(len(targets)))]


def _moved_scene(scene: Scene, object_id: str, furniture_id: str) -> Scene:
    """The scene with the object resting at the centre of the furniture's top."""
    target = scene.furniture_by_id()[furniture_id]
    top = target.surface("top").z
    objects = []
    for obj in scene.objects:
        if obj.id == object_id:
            size = obj.box.size
            centre = (target.box.center[0], target.box.center[1], top + size[2] / 2.0)
            box = obj.box.model_copy(update={"center": centre})
            support = obj.support.model_copy(update={"furniture": furniture_id, "surface": "top"})
            obj = obj.model_copy(update={"box": box, "support": support, "room": target.room})
        objects.append(obj)
    return scene.model_copy(update={"objects": objects})


def _place_facing(robot: SimRobot, scene: Scene, furniture_id: str) -> None:
    """Teleport the robot to a collision-free pose 1.0-1.6 m from the furniture's centre,
    facing it."""
    nav = NavGrid.from_scene(scene)
    centre = np.array(scene.furniture_by_id()[furniture_id].box.center[:2])
    for radius in (1.0, 1.3, 1.6):
        for angle in np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False):
            xy = centre + radius * np.array([math.cos(angle), math.sin(angle)])
            if not nav.is_free(xy):
                continue
            try:
                robot.teleport(Pose2D(xy[0], xy[1], math.atan2(*(centre - xy)[::-1])))
            except InputError:
                continue
            return
    raise InputError(f"no free viewpoint near {furniture_id}")


def measure_home(index: int, seed: int, frames: int, vlm) -> dict:
    scene = generate_scene("multi-room", seed, index=index).memory_construction_view()
    home_seed = seed * 1000 + index
    explore_config = ExploreConfig()
    result, object_map = explore_scene(scene, home_seed, explore_config)
    grid = result.map.to_floor_grid(explore_config.planning_radius)
    builder = SSTBuilder(grid, result.rooms, vlm, SSTConfig())
    sst = builder.build(entities_of(object_map))
    object_id, furniture_id = _choose_move(scene, sst, np.random.default_rng(home_seed))
    changed = _moved_scene(scene, object_id, furniture_id)
    detector = SimulatedDetector(changed, DetectorConfig(seed=home_seed + 1))
    robot = SimRobot(changed, detector=detector)
    _place_facing(robot, changed, furniture_id)
    with robot:
        observations = [robot.observe() for _ in range(frames)]

    updater = SSTUpdater(sst, builder, embedder=DescriptionEmbedder())
    started = time.perf_counter()
    sightings = [updater.sightings(o) for o in observations]
    perception_s = time.perf_counter() - started
    before = sst.usage
    started = time.perf_counter()
    reports = [updater.apply(s, o.frame) for s, o in zip(sightings, observations, strict=True)]
    local_s = time.perf_counter() - started
    local_usage = updater.sst.usage
    for observation in observations:
        object_map.integrate(observation)
    started = time.perf_counter()
    rebuilt = build_sst(object_map, grid, result.rooms, vlm, SSTConfig())
    full_s = time.perf_counter() - started

    matched = match_entities(changed, updater.sst.entities())
    moved_to = [
        matched.get(p.key.id).id if p.key.id in matched else None
        for p in updater.sst.of_kind("pillar")
        if any(matched.get(m.id) is not None and matched[m.id].id == object_id for m in p.members)
    ]
    return {
        "scene": scene.id,
        "moved_object": object_id,
        "to_furniture": furniture_id,
        "update_found_it_on_new_furniture": moved_to == [furniture_id],
        "reports": [{k: v for k, v in vars(r).items() if k != "seen" and v} for r in reports],
        "local_seconds": round(local_s, 4),
        "local_perception_seconds": round(perception_s, 4),
        "full_seconds": round(full_s, 4),
        "ratio": round(full_s / local_s, 1),
        "local_vlm_latency_s": round(local_usage.latency_s - before.latency_s, 2),
        "full_vlm_latency_s": round(rebuilt.usage.latency_s, 2),
        "local_vlm_tokens": local_usage.input_tokens
        - before.input_tokens
        + local_usage.output_tokens
        - before.output_tokens,
        "full_vlm_tokens": rebuilt.usage.input_tokens + rebuilt.usage.output_tokens,
        "pillars": rebuilt.stats()["pillars"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--homes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=2)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    vlm = make_vlm("offline")
    rows = []
    for index in range(args.homes):
        row = measure_home(index, args.seed, args.frames, vlm)
        rows.append(row)
        print(json.dumps(row), flush=True)
    local = sum(r["local_seconds"] for r in rows)
    full = sum(r["full_seconds"] for r in rows)
    local_vlm = sum(r["local_vlm_latency_s"] for r in rows)
    full_vlm = sum(r["full_vlm_latency_s"] for r in rows)
    summary = {
        "homes": len(rows),
        "local_seconds_mean": round(local / len(rows), 4),
        "full_seconds_mean": round(full / len(rows), 4),
        "ratio_of_means": round(full / local, 1),
        "ratio_min": min(r["ratio"] for r in rows),
        "ratio_median": statistics.median(r["ratio"] for r in rows),
        "local_vlm_latency_s_mean": round(local_vlm / len(rows), 2),
        "full_vlm_latency_s_mean": round(full_vlm / len(rows), 2),
        "ratio_with_vlm_latency": round((full + full_vlm) / (local + local_vlm), 1),
        "moved_object_found_on_new_furniture": sum(
            r["update_found_it_on_new_furniture"] for r in rows
        ),
    }
    if args.out is not None:
        write_json_atomic(args.out, {"homes": rows, "summary": summary})
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
