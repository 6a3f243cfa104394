"""Memory construction's exploration run: the one place that wires the simulated robot and
detector (heven.world) to the agent's object map and frontier exploration (heven.agent).

`explore_scene(scene, seed)` explores the scene's memory-construction view (targets removed)
from a seeded free pose, with the simulated detector seeded by `seed`, and returns the
exploration result and the object map. `save_exploration` / `load_exploration` keep both in a
folder (EXPLORE_DIR): `exploration.json` (scene id, seed, steps, stop reason, the planning
radius and room config used), `occupancy.npz`, `objects.json` and `objects.npz`.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from heven.agent.mapping.explore import ExplorationResult, ExploreConfig, explore
from heven.agent.mapping.occupancy import OccupancyMap
from heven.agent.mapping.rooms import RoomConfig, RoomMap, segment_rooms
from heven.agent.perception.objects import ObjectMap
from heven.core import InputError
from heven.core.grid import FloorGrid
from heven.core.io import write_json_atomic
from heven.world.detector import DetectorConfig, SimulatedDetector
from heven.world.robot import SimRobot, sample_free_pose
from heven.world.scene import Scene

EXPLORATION_FORMAT = "heven-exploration"
EXPLORATION_VERSION = 1


def explore_scene(
    scene: Scene,
    seed: int,
    config: ExploreConfig | None = None,
    object_map: ObjectMap | None = None,
) -> tuple[ExplorationResult, ObjectMap]:
    """Explore the scene's memory-construction view with perception on into `object_map`
    (default: a new one); deterministic in `seed` (start pose and detector noise)."""
    view = scene.memory_construction_view()
    detector = SimulatedDetector(view, DetectorConfig(seed=seed))
    robot = SimRobot(view, detector=detector)
    robot.teleport(sample_free_pose(robot, np.random.default_rng(seed)))
    object_map = ObjectMap() if object_map is None else object_map
    with robot:
        result = explore(robot, config or ExploreConfig(), observers=[object_map])
    return result, object_map


@dataclass
class LoadedExploration:
    """An exploration folder read back: the agent's maps and what produced them."""

    occupancy: OccupancyMap
    rooms: RoomMap
    object_map: ObjectMap
    grid: FloorGrid
    meta: dict


def save_exploration(
    folder: str | os.PathLike,
    scene_id: str,
    seed: int,
    result: ExplorationResult,
    object_map: ObjectMap,
    config: ExploreConfig | None = None,
) -> None:
    """Write an exploration folder (module docstring); each file atomically."""
    config = config or ExploreConfig()
    folder = Path(folder)
    result.map.save(folder / "occupancy.npz")
    object_map.save(folder / "objects.json")
    write_json_atomic(
        folder / "exploration.json",
        {
            "format": EXPLORATION_FORMAT,
            "version": EXPLORATION_VERSION,
            "scene": scene_id,
            "seed": seed,
            "steps": result.steps,
            "stop_reason": result.stop_reason,
            "planning_radius": config.planning_radius,
            "rooms": dataclasses.asdict(config.rooms),
        },
    )


def load_exploration(folder: str | os.PathLike) -> LoadedExploration:
    """Read an exploration folder; InputError naming what is missing or wrong."""
    folder = Path(folder)
    meta_path = folder / "exploration.json"
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise InputError(f"{meta_path}: not a readable exploration file ({err})") from None
    if not isinstance(meta, dict) or meta.get("format") != EXPLORATION_FORMAT:
        raise InputError(f"{meta_path}: format: not a {EXPLORATION_FORMAT} file")
    if meta.get("version", 0) > EXPLORATION_VERSION:
        raise InputError(f"{meta_path}: version: {meta['version']} is newer than this HEVEN reads")
    occupancy = OccupancyMap.load(folder / "occupancy.npz")
    object_map = ObjectMap.load(folder / "objects.json")
    try:
        room_config = RoomConfig(**meta["rooms"])
        radius = float(meta["planning_radius"])
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(f"{meta_path}: malformed: {err!r}") from None
    rooms = segment_rooms(occupancy.floor_plan, occupancy.origin, occupancy.resolution, room_config)
    return LoadedExploration(occupancy, rooms, object_map, occupancy.to_floor_grid(radius), meta)
