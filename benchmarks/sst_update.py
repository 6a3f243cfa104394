"""Update cost: a local SST update vs a full rebuild, on the same single moved object.

For each home (scene i of the multi-room suite from `--seed`): explore its memory-construction
view with `heven.bench.explore_run.explore_scene` (seed seed * 1000 + i), the object map
timing its own perception (`ObjectMap.integrate` of every exploration frame: boxes from
depth, description features, association; the text embedding model loaded before, its
per-text cache empty), and build the SST (offline VLM). Then one
small object that the SST holds is moved (seeded) onto the top of another piece of furniture
that is a pillar's key entity, and the simulated robot, placed 1.0-1.6 m from that furniture
facing it, makes `--frames` observations of the changed scene. The same observations feed:

- the local update: `SSTUpdater.sightings` (the frames' detections localised:
  `local_perception_seconds`) then `SSTUpdater.apply` per frame (match, decay, re-attach,
  captions brought up to date through the caption cache: only areas and rooms whose caption
  input changed ask the VLM, and captions name furniture, not the small objects;
  `local_seconds`);
- reference 1, the full SST rebuild: the object map integrates the frames (timed apart as
  `new_frames_perception_seconds`), then `build_sst` from scratch with a new builder (every
  area and room captioned; `full_seconds`), what the SST costs without local updates;
- reference 2, the memory-level rebuild of a 3D-Mem-like system, which keeps frames, not a
  memory it can edit: perception over all the exploration frames and the new ones (the
  measured `ObjectMap.integrate` time of the exploration plus the new frames'), then the same
  full SST build and its captions (`memory_rebuild_seconds` = those compute seconds).

The simulated detector's own time is in none of them (its detections come with the frames). VLM
captions are counted as calls and as the offline backend's modelled latency (its latency model:
0.753 s a call + 1.88 ms a token; a real backend would be asked as many times). Per home and
pooled (ratios of the summed seconds): compute-only ratios, ratios with the captions'
modelled seconds, caption calls, and whether the update put the moved object on the pillar of
its new furniture; the pooled figures are given over all homes and over the homes where it did.
Target (issue 5): the local update >= 20x faster than a full rebuild on a single moved object
(paper, Table 2: 0.58 min for HEVEN's update vs 24.28 min for 3D-Mem's rebuild).

`--change furniture` measures the other kind of change instead: a piece of furniture that is
a pillar's key entity is pushed `FURNITURE_SHIFT` m (seeded direction, onto free floor of its
room), the small objects on or in it going with it, and the robot looks at it where it now
stands. Its room may then be rebuilt locally (re-clustered, the areas that came out different
re-captioned); "found" means one pillar of the updated SST has it as key entity and none is
left at its old place.

Usage: .venv/bin/python benchmarks/sst_update.py [--homes 10] [--seed 0] [--frames 2]
       [--change object|furniture] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon

from heven.agent.mapping.explore import ExploreConfig
from heven.agent.perception.embedding import DescriptionEmbedder
from heven.agent.perception.objects import ObjectMap
from heven.agent.sst.build import SSTBuilder, SSTConfig, entities_of
from heven.agent.sst.update import SSTUpdater
from heven.bench.explore_run import explore_scene
from heven.bench.sst_eval import match_entities
from heven.core import InputError, Pose2D, Usage
from heven.core.io import write_json_atomic
from heven.vlm import make_vlm
from heven.vlm.offline.embedder import MiniLMEmbedder
from heven.world.detector import DetectorConfig, SimulatedDetector
from heven.world.generation import generate_scene
from heven.world.navigation import NavGrid
from heven.world.robot import SimRobot
from heven.world.scene import Scene


class TimedObjectMap(ObjectMap):
    """An object map that sums the wall seconds of its `integrate` calls."""

    def __init__(self, embedder: DescriptionEmbedder) -> None:
        super().__init__(embedder=embedder)
        self.perception_seconds = 0.0
        self.frames = 0

    def integrate(self, observation) -> None:
        started = time.perf_counter()
        super().integrate(observation)
        self.perception_seconds += time.perf_counter() - started
        self.frames += 1


def fresh_embedder() -> DescriptionEmbedder:
    """The offline description embedder with its model loaded (one text embedded), so that
    the first frame does not pay for the loading; no description is in its cache yet."""
    model = MiniLMEmbedder()
    model.embed(["warm-up"])
    return DescriptionEmbedder(model)


def _key_furniture(matched: dict, sst) -> dict[str, str]:
    """Pillar id -> the scene furniture its key entity matched (`match_entities`)."""
    return {
        p.id: matched[p.key.id].id
        for p in sst.of_kind("pillar")
        if p.key.id in matched and matched[p.key.id].furniture
    }


def _choose_move(scene: Scene, sst, rng: np.random.Generator):
    """(object id, new furniture id): a small object the SST holds, and another furniture
    with a top surface whose pillar is in the SST."""
    matched = match_entities(scene, sst.entities())
    held = sorted(e.id for e in matched.values() if not e.furniture and e.support is not None)
    keys = set(_key_furniture(matched, sst).values())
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


FURNITURE_SHIFT = 0.8
"""m a piece of furniture is pushed (`--change furniture`); above the 0.5 m restructuring
trigger."""


def _choose_furniture_move(scene: Scene, sst, rng: np.random.Generator):
    """(furniture id, (2,) shift): a pillar's key entity and a shift of FURNITURE_SHIFT m in
    one of 8 directions (seeded order) that leaves its footprint on free floor of its room."""
    keys = sorted(set(_key_furniture(match_entities(scene, sst.entities()), sst).values()))
    furniture, rooms = scene.furniture_by_id(), scene.room_by_id()
    for k in rng.permutation(len(keys)):
        piece = furniture[keys[k]]
        if piece.room not in rooms:
            continue
        others = [f for f in scene.furniture if f.id != piece.id]
        free = NavGrid.from_scene(scene.model_copy(update={"furniture": others}))
        room = Polygon(rooms[piece.room].polygon)
        box = piece.box.to_box()
        samples = np.vstack([box.footprint(), (box.footprint() + box.center[:2]) / 2.0])
        for angle in rng.permutation(8) * (math.pi / 4.0):
            shift = FURNITURE_SHIFT * np.array([math.cos(angle), math.sin(angle)])
            if room.contains(Polygon(box.footprint() + shift)) and all(
                free.is_free(point) for point in samples + shift
            ):
                return piece.id, shift
    raise InputError(f"{scene.id}: no piece of furniture can be moved")


def _shifted(spec, shift: np.ndarray):
    centre = (spec.center[0] + shift[0], spec.center[1] + shift[1], spec.center[2])
    return spec.model_copy(update={"center": centre})


def _furniture_moved_scene(scene: Scene, furniture_id: str, shift: np.ndarray) -> Scene:
    """The scene with the furniture, and what it supports, moved by `shift` (2,)."""
    furniture = [
        f.model_copy(update={"box": _shifted(f.box, shift)}) if f.id == furniture_id else f
        for f in scene.furniture
    ]
    objects = [
        o.model_copy(update={"box": _shifted(o.box, shift)})
        if o.support is not None and o.support.furniture == furniture_id
        else o
        for o in scene.objects
    ]
    return scene.model_copy(update={"furniture": furniture, "objects": objects})


def _change(scene: Scene, sst, rng: np.random.Generator, kind: str):
    """(changed scene, the furniture to look at, what changed) for `--change kind`."""
    if kind == "object":
        object_id, furniture_id = _choose_move(scene, sst, rng)
        changed = _moved_scene(scene, object_id, furniture_id)
        return changed, furniture_id, {"moved_object": object_id, "to_furniture": furniture_id}
    furniture_id, shift = _choose_furniture_move(scene, sst, rng)
    changed = _furniture_moved_scene(scene, furniture_id, shift)
    return (
        changed,
        furniture_id,
        {"moved_furniture": furniture_id, "shift": shift.round(3).tolist()},
    )


def _found(scene: Scene, changed: Scene, sst, what: dict) -> bool:
    """Whether the updated SST shows the change (module docstring)."""
    matched = match_entities(changed, sst.entities())
    pillars, keyed = sst.of_kind("pillar"), _key_furniture(matched, sst)
    if "moved_object" in what:
        moved_to = [
            keyed.get(p.id)
            for p in pillars
            if any(m.id in matched and matched[m.id].id == what["moved_object"] for m in p.members)
        ]
        return moved_to == [what["to_furniture"]]
    furniture_id = what["moved_furniture"]
    old = scene.furniture_by_id()[furniture_id]
    held = [p for p in pillars if keyed.get(p.id) == furniture_id]
    left = [
        p
        for p in pillars
        if p not in held
        and p.key.label == old.category
        and np.linalg.norm(np.subtract(p.key.box.center[:2], old.box.center[:2])) < 0.3
    ]
    return len(held) == 1 and not left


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


NO_USAGE = Usage()


def _usage_delta(after: Usage, before: Usage = NO_USAGE) -> tuple[float, int]:
    """(latency s, tokens) spent between two usage totals."""
    return after.latency_s - before.latency_s, (
        after.input_tokens + after.output_tokens - before.input_tokens - before.output_tokens
    )


def measure_home(index: int, seed: int, frames: int, vlm, change: str = "object") -> dict:
    scene = generate_scene("multi-room", seed, index=index).memory_construction_view()
    home_seed = seed * 1000 + index
    explore_config = ExploreConfig()
    embedder = fresh_embedder()
    object_map = TimedObjectMap(embedder)
    result, _ = explore_scene(scene, home_seed, explore_config, object_map)
    exploration_perception_s, exploration_frames = object_map.perception_seconds, object_map.frames
    grid = result.map.to_floor_grid(explore_config.planning_radius)
    builder = SSTBuilder(grid, result.rooms, vlm, SSTConfig())
    sst = builder.build(entities_of(object_map))
    changed, furniture_id, what = _change(scene, sst, np.random.default_rng(home_seed), change)
    detector = SimulatedDetector(changed, DetectorConfig(seed=home_seed + 1))
    robot = SimRobot(changed, detector=detector)
    _place_facing(robot, changed, furniture_id)
    with robot:
        observations = [robot.observe() for _ in range(frames)]

    # the local update
    updater = SSTUpdater(sst, builder, embedder=embedder)
    started = time.perf_counter()
    sightings = [updater.sightings(o) for o in observations]
    local_perception_s = time.perf_counter() - started
    usage_before = sst.usage
    calls_before, hits_before = builder.caption_calls, builder.caption_hits
    started = time.perf_counter()
    reports = [updater.apply(s, o.frame) for s, o in zip(sightings, observations, strict=True)]
    local_s = time.perf_counter() - started
    local_latency, local_tokens = _usage_delta(updater.sst.usage, usage_before)
    local_calls = builder.caption_calls - calls_before
    local_hits = builder.caption_hits - hits_before

    # reference 1: the full SST rebuild from the object map (which integrates the new frames)
    before = object_map.perception_seconds
    for observation in observations:
        object_map.integrate(observation)
    new_frames_perception_s = object_map.perception_seconds - before
    full_builder = SSTBuilder(grid, result.rooms, vlm, SSTConfig())
    started = time.perf_counter()
    rebuilt = full_builder.build(entities_of(object_map))
    full_s = time.perf_counter() - started
    full_latency, full_tokens = _usage_delta(rebuilt.usage)

    # reference 2: the memory-level rebuild: perception of every frame, then the same build
    memory_s = exploration_perception_s + new_frames_perception_s + full_s

    stats = rebuilt.stats()
    return {
        "scene": scene.id,
        **what,
        "update_found_the_change": _found(scene, changed, updater.sst, what),
        "reports": [{k: v for k, v in vars(r).items() if k != "seen" and v} for r in reports],
        "local_seconds": round(local_s, 4),
        "local_perception_seconds": round(local_perception_s, 4),
        "local_caption_calls": local_calls,
        "local_caption_hits": local_hits,
        "local_vlm_latency_s": round(local_latency, 2),
        "local_vlm_tokens": local_tokens,
        "full_seconds": round(full_s, 4),
        "full_caption_calls": full_builder.caption_calls,
        "full_vlm_latency_s": round(full_latency, 2),
        "full_vlm_tokens": full_tokens,
        "new_frames_perception_seconds": round(new_frames_perception_s, 4),
        "exploration_frames": exploration_frames,
        "exploration_perception_seconds": round(exploration_perception_s, 3),
        "memory_rebuild_seconds": round(memory_s, 3),
        "ratio_compute": round(full_s / local_s, 1),
        **{key: stats[key] for key in ("pillars", "areas", "rooms")},
    }


def pooled(rows: list[dict]) -> dict:
    """Sums over the homes and the ratios of the sums (module docstring)."""
    if not rows:
        return {"homes": 0}

    def total(key: str) -> float:
        return sum(r[key] for r in rows)

    local, local_perc = total("local_seconds"), total("local_perception_seconds")
    local_vlm, full_vlm = total("local_vlm_latency_s"), total("full_vlm_latency_s")
    full, memory = total("full_seconds"), total("memory_rebuild_seconds")
    new_perc = total("new_frames_perception_seconds")
    n = len(rows)
    ratios = {
        # reference 1: the SST rebuild from the object map
        "sst_rebuild_vs_update_compute": full / local,
        "sst_rebuild_vs_update_with_captions": (full + full_vlm) / (local + local_vlm),
        # the same with the new frames' perception on both sides
        "sst_rebuild_vs_update_compute_with_new_frames": (full + new_perc) / (local + local_perc),
        # reference 2: the memory-level rebuild from all frames
        "memory_rebuild_vs_update_compute": memory / (local + local_perc),
        "memory_rebuild_vs_update_with_captions": (memory + full_vlm)
        / (local + local_perc + local_vlm),
    }
    return {
        "homes": n,
        "change_found": sum(r["update_found_the_change"] for r in rows),
        "local_seconds_mean": round(local / n, 4),
        "local_perception_seconds_mean": round(local_perc / n, 4),
        "local_caption_calls_mean": total("local_caption_calls") / n,
        "local_caption_hits_mean": total("local_caption_hits") / n,
        "local_vlm_latency_s_mean": round(local_vlm / n, 2),
        "full_seconds_mean": round(full / n, 4),
        "full_caption_calls_mean": total("full_caption_calls") / n,
        "full_vlm_latency_s_mean": round(full_vlm / n, 2),
        "new_frames_perception_seconds_mean": round(new_perc / n, 4),
        "exploration_frames_mean": total("exploration_frames") / n,
        "exploration_perception_seconds_mean": round(
            total("exploration_perception_seconds") / n, 3
        ),
        "memory_rebuild_seconds_mean": round(memory / n, 3),
        "ratio_compute_per_home_median": round(
            statistics.median(r["ratio_compute"] for r in rows), 1
        ),
        "ratios": {k: round(v, 1) for k, v in ratios.items()},
        "meets_20x": {k: v >= 20.0 for k, v in ratios.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--homes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=2)
    parser.add_argument("--change", choices=("object", "furniture"), default="object")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    vlm = make_vlm("offline")
    rows = []
    for index in range(args.homes):
        row = measure_home(index, args.seed, args.frames, vlm, args.change)
        rows.append(row)
        print(json.dumps(row), flush=True)
    summary = {
        "all_homes": pooled(rows),
        "homes_where_the_change_was_found": pooled(
            [r for r in rows if r["update_found_the_change"]]
        ),
    }
    if args.out is not None:
        write_json_atomic(args.out, {"homes": rows, "summary": summary})
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
