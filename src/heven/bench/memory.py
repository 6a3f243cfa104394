"""Each scene's memory, built once and cached: the exploration (the agent's occupancy map,
rooms and object map) and one SST per depth, in `<cache>/<scene id>/`.

Memory construction explores the scene with its targets and their same-category distractors
removed (`Scene.memory_construction_view`), deterministically from the seed; the SST captions
come from the VLM given. Files: the exploration folder of `bench.explore_run`, and
`sst-L<depth>.json` (`SST.save`).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path

from heven.agent.mapping.explore import ExploreConfig
from heven.agent.mapping.occupancy import OccupancyMap
from heven.agent.sst import SST, SSTConfig, build_sst
from heven.bench.explore_run import explore_scene, load_exploration, save_exploration
from heven.core import VLM, InputError
from heven.core.grid import FloorGrid
from heven.world.scene import Scene

log = logging.getLogger(__name__)


#: m, the clearance from mapped obstacles the search plans with: the body's 0.25 m radius
#: plus 2 cm. Memory construction explores with more (0.32 m, for unknown space); searching a
#: mapped home, the robot must reach floor within 1 m of objects on wide furniture, and a
#: graze is handled by the controller's re-planning.
SEARCH_CLEARANCE = 0.27


@dataclass
class SceneMemory:
    """What the agent remembers of a scene: its floor grid (planning, with SEARCH_CLEARANCE)
    and SSTs by depth."""

    grid: FloorGrid
    ssts: dict[int, SST]


def search_grid(occupancy: OccupancyMap) -> FloorGrid:
    """The floor grid the search plans on: the explored map with SEARCH_CLEARANCE."""
    return occupancy.to_floor_grid(SEARCH_CLEARANCE)


def scene_memory(
    scene: Scene,
    cache: str | os.PathLike,
    seed: int,
    vlm: VLM,
    depths: tuple[int, ...] = (3,),
    explore_config: ExploreConfig | None = None,
) -> SceneMemory:
    """The scene's memory from `cache`, built (and cached) where missing."""
    folder = Path(cache) / scene.id
    explore_config = explore_config or ExploreConfig()
    if not (folder / "exploration.json").exists():
        log.info("scene %s: exploring to build its memory", scene.id)
        result, object_map = explore_scene(scene, seed, explore_config)
        save_exploration(folder, scene.id, seed, result, object_map, explore_config)
    loaded = load_exploration(folder)
    ssts = {}
    for depth in sorted(set(depths)):
        path = folder / f"sst-L{depth}.json"
        if path.exists():
            try:
                ssts[depth] = SST.load(path)
                continue
            except InputError as err:  # an older version, or a file cut short
                log.warning("scene %s: cached SST not used (%s)", scene.id, err)
        log.info("scene %s: building its L%d SST", scene.id, depth)
        sst = build_sst(loaded.object_map, loaded.grid, loaded.rooms, vlm, SSTConfig(depth=depth))
        sst.save(path)
        ssts[depth] = sst
    return SceneMemory(search_grid(loaded.occupancy), ssts)
