"""What the `heven sst ...` commands do, as pure functions returning JSON-ready dicts (the CLI
parses, calls one of them, prints).

- `build_command(out, explore_dir=... | scene=...)`: the SST of an exploration folder (as
  `heven explore` writes it, `explore_commands.explore_command`), or of a scene file explored
  first; written to `out`, optionally with its PNG overlay.
- `show_command(path)`: the text rendering; with an exploration folder also the PNG overlay.
- `stats_command(path)`: rooms, areas, pillars, members, size_mb, depth and more.
"""

from __future__ import annotations

import os
from pathlib import Path

from heven.agent.mapping.explore import ExploreConfig
from heven.agent.sst.build import SSTConfig, build_sst
from heven.agent.sst.model import SST
from heven.agent.sst.render import render_png, render_text
from heven.bench.explore_run import load_exploration
from heven.bench.sst_eval import build_scene_sst
from heven.core import InputError
from heven.core.grid import FloorGrid
from heven.vlm import make_vlm
from heven.world.scene import load_scene


def build_command(
    out: str | os.PathLike,
    explore_dir: str | os.PathLike | None = None,
    scene: str | os.PathLike | None = None,
    seed: int = 0,
    depth: int = 3,
    vlm: str = "offline",
    png: str | os.PathLike | None = None,
) -> dict:
    """Build an SST from exactly one of `explore_dir` and `scene`; write it to `out` (and its
    overlay to `png`). Returns its stats, the source and the caption usage."""
    if (explore_dir is None) == (scene is None):
        raise InputError("sst build needs exactly one of EXPLORE_DIR and --scene SCENE")
    config, model = SSTConfig(depth=depth), make_vlm(vlm)
    grid: FloorGrid
    if explore_dir is not None:
        loaded = load_exploration(explore_dir)
        grid = loaded.grid
        sst = build_sst(loaded.object_map, grid, loaded.rooms, model, config)
        source = str(explore_dir)
    else:
        explore_config = ExploreConfig()
        sst, result = build_scene_sst(load_scene(scene), seed, model, config, explore_config)  # type: ignore[arg-type]
        grid = result.map.to_floor_grid(explore_config.planning_radius)
        source = str(scene)
    sst.save(out)
    if png is not None:
        render_png(sst, grid, png)
    return {"out": str(out), "source": source, **sst.stats(), "usage": sst.usage.to_dict()}


def show_command(
    path: str | os.PathLike,
    explore_dir: str | os.PathLike | None = None,
    png: str | os.PathLike | None = None,
    width: int = 100,
) -> dict:
    """The text rendering of an SST file; the PNG overlay too when `png` and the exploration
    folder it was built from (for the agent's grid) are given."""
    sst = SST.load(path)
    result = {"path": str(path), "text": render_text(sst, width)}
    if png is not None:
        if explore_dir is None:
            raise InputError("sst show --png needs the exploration folder the SST was built from")
        render_png(sst, load_exploration(explore_dir).grid, png)
        result["png"] = str(Path(png))
    return result


def stats_command(path: str | os.PathLike) -> dict:
    """The stats of an SST file (`SST.stats`) and its size on disk."""
    sst = SST.load(path)
    return {"path": str(path), **sst.stats(), "file_mb": Path(path).stat().st_size / 1e6}
