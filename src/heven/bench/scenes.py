"""Folders of scene files, as written by `heven scenes generate` or `import-procthor`."""

from __future__ import annotations

import os
from pathlib import Path

from heven.core import InputError
from heven.world.scene import Scene, load_scene


def scene_paths(folder: str | os.PathLike) -> list[Path]:
    """The scene files (*.json) of a folder, sorted by name; InputError if there are none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder of scene files")
    paths = sorted(folder.glob("*.json"))
    if not paths:
        raise InputError(f"{folder}: holds no scene files (*.json)")
    return paths


def load_scene_dir(folder: str | os.PathLike) -> list[Scene]:
    """Load and validate every scene file of a folder, in name order."""
    return [load_scene(path) for path in scene_paths(folder)]
