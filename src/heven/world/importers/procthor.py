"""Import ProcTHOR houses (the ProcTHOR-10k schema) as HEVEN scenes.

A house is one JSON object with
- `rooms`: `id`, `roomType` (Kitchen, LivingRoom, Bedroom, Bathroom; others are kept in
  snake_case) and `floorPolygon`, a list of {x, y, z} points;
- `walls`: `id` and `polygon`, the four corners of a vertical rectangle whose first two points
  are its bottom edge; every wall between two rooms is listed once per room (and once more as
  "exterior" on the outside), optionally `empty` for an open connection;
- `doors`: `id`, `room0`/`room1`, `wall0`/`wall1` and `holePolygon`, the opening's two corners
  measured along `wall0` from its first point (x) and up from the floor (y);
- `objects`: `id`, `assetId`, `position` (the centre of the asset's box), `rotation` {x, y, z}
  in degrees and `children`, the objects resting on or in it.

Coordinates are mapped from AI2-THOR's y-up, left-handed frame as `thor_frame` says; boxes come
from the asset catalogue (`heven.world.assets`). Walls are deduplicated and cut at every door;
windows are not built. Each house gives a Scene and an ImportReport of everything that was
skipped, approximated or snapped (see `assembly`). The AI2-THOR scenes that the `procthor`
package ships are imported by `import_ai2thor_metadata`, re-exported here.
"""

from __future__ import annotations

import gzip
import json
import math
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from heven.core import SceneFormatError
from heven.world.assets import AssetCatalogue, catalogue, snake_case
from heven.world.importers.ai2thor_metadata import import_ai2thor_metadata
from heven.world.importers.assembly import (
    ImportConfig,
    SceneParts,
    ThorItem,
    assemble_scene,
    room_polygon,
)
from heven.world.importers.report import ImportReport
from heven.world.importers.thor_frame import (
    box_corners,
    box_from_corners,
    box_from_pose,
    thor_xy,
    tilt_deg,
)
from heven.world.scene import Door, Room, Scene, Wall

__all__ = ["ROOM_TYPES", "house_to_scene", "import_ai2thor_metadata", "import_procthor"]

ROOM_TYPES: dict[str, str] = {
    "Kitchen": "kitchen",
    "LivingRoom": "living_room",
    "Bedroom": "bedroom",
    "Bathroom": "bathroom",
}
"""ProcTHOR room types and ours; any other type is kept in snake_case."""

OUTSIDE = "outside"


def import_procthor(
    source: str | os.PathLike | dict | list,
    limit: int | None = None,
    config: ImportConfig | None = None,
) -> Iterator[tuple[Scene, ImportReport]]:
    """Import ProcTHOR houses, one (Scene, ImportReport) per house, lazily.

    source: a path to a house JSON file, a JSON file holding a list of houses, or a JSONL file
    of houses (one per line; `.gz`-compressed files are read as such, as ProcTHOR-10k ships
    them), or an already-loaded house dict or list of houses. limit: stop after this many.
    Raises SceneFormatError naming the house and field for malformed input.
    """
    config = config or ImportConfig()
    assets = catalogue()
    for index, name, house in _houses(source, limit):
        yield house_to_scene(house, index, name, assets, config)


def house_to_scene(
    house: Any,
    index: int,
    source: str,
    assets: AssetCatalogue,
    config: ImportConfig,
) -> tuple[Scene, ImportReport]:
    """One ProcTHOR house as a scene (see the module docstring)."""
    where = f"{source} house {index}"
    if not isinstance(house, dict):
        raise SceneFormatError(where, "(house)", "a house is a JSON object")
    reader = _Reader(where)
    stem = Path(source).name.split(".")[0] if source != "<data>" else "procthor"
    scene_id = f"{stem}-{index:05d}"
    report = ImportReport(scene_id=scene_id, source=where)
    rooms = _rooms(reader, house)
    walls, doors = _walls_and_doors(reader, house, {r.id for r in rooms}, report, config)
    for i, window in enumerate(house.get("windows") or []):
        name = window.get("id", f"windows.{i}") if isinstance(window, dict) else f"windows.{i}"
        report.add("skipped", str(name), "window: walls are built without window openings")
    items = list(_items(reader, house, assets, report, config))
    meta = {"source": "procthor", "file": source, "house_index": index}
    scene = assemble_scene(
        scene_id, meta, SceneParts(rooms, walls, doors), items, assets, report, config
    )
    return scene, report


# -- reading ------------------------------------------------------------------------------


def _houses(source: str | os.PathLike | dict | list, limit: int | None) -> Iterator:
    """(index, source name, house) for each house, up to `limit`."""
    if limit is not None and limit < 0:
        raise SceneFormatError(str(source), "(limit)", f"limit must be >= 0, got {limit}")
    if isinstance(source, dict):
        houses: Iterable = [source]
        name = "<data>"
    elif isinstance(source, list):
        houses, name = source, "<data>"
    else:
        path = Path(source)
        houses, name = _read_houses(path), str(path)
    for index, house in enumerate(houses):
        if limit is not None and index >= limit:
            return
        yield index, name, house


def _read_houses(path: Path) -> Iterator[Any]:
    try:
        with path.open("rb") as raw:
            compressed = raw.read(2) == b"\x1f\x8b"
        opener = gzip.open if compressed else open
        with opener(path, "rt", encoding="utf-8") as handle:
            if ".jsonl" in path.name:
                for line_no, line in enumerate(handle, start=1):
                    if line.strip():
                        yield _parse_json(line, path, f"(line {line_no})")
                return
            data = _parse_json(handle.read(), path, "(json)")
    except (OSError, EOFError) as err:
        raise SceneFormatError(str(path), "(file)", str(err)) from None
    if isinstance(data, list):
        yield from data
    else:
        yield data


def _parse_json(text: str, path: Path, where: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise SceneFormatError(str(path), where, f"invalid JSON: {err.msg}") from None


class _Reader:
    """Field access that turns a missing or mistyped field into a SceneFormatError."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, reason: str) -> SceneFormatError:
        return SceneFormatError(self.source, field, reason)

    def get(self, obj: Any, key: str, where: str, kind: type | tuple = object) -> Any:
        field = f"{where}.{key}" if where else key
        if not isinstance(obj, dict) or key not in obj:
            raise self.fail(field, "missing")
        value = obj[key]
        if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
            raise self.fail(field, f"expected {_kind_name(kind)}, got {type(value).__name__}")
        return value

    def vector(self, obj: Any, key: str, where: str) -> dict[str, float]:
        return self._xyz(self.get(obj, key, where, dict), f"{where}.{key}")

    def points(self, obj: Any, key: str, where: str, minimum: int) -> list[dict[str, float]]:
        value = self.get(obj, key, where, list)
        if len(value) < minimum:
            raise self.fail(f"{where}.{key}", f"needs at least {minimum} points")
        return [self._xyz(point, f"{where}.{key}.{i}") for i, point in enumerate(value)]

    def _xyz(self, value: Any, field: str) -> dict[str, float]:
        if not isinstance(value, dict):
            raise self.fail(field, "expected an {x, y, z} object")
        out = {}
        for axis in ("x", "y", "z"):
            component = value.get(axis)
            if isinstance(component, bool) or not isinstance(component, int | float):
                raise self.fail(f"{field}.{axis}", "expected a number")
            if not math.isfinite(component):
                raise self.fail(f"{field}.{axis}", "not a finite number")
            out[axis] = float(component)
        return out


def _kind_name(kind: type | tuple) -> str:
    names = {dict: "an object", list: "a list", str: "a string", bool: "true/false"}
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(names.get(k, k.__name__) for k in kinds)


# -- rooms, walls, doors ------------------------------------------------------------------


def _rooms(reader: _Reader, house: dict) -> list[Room]:
    rooms = []
    for i, room in enumerate(reader.get(house, "rooms", "", list)):
        where = f"rooms.{i}"
        room_id = reader.get(room, "id", where, str)
        room_type = reader.get(room, "roomType", where, str)
        points = reader.points(room, "floorPolygon", where, 3)
        try:
            polygon = room_polygon([thor_xy(p) for p in points])
        except ValueError as err:
            raise reader.fail(f"{where}.floorPolygon", str(err)) from None
        rooms.append(Room(id=room_id, type=_room_type(room_type), polygon=polygon))
    if not rooms:
        raise reader.fail("rooms", "a house needs at least one room")
    return rooms


def _room_type(procthor_type: str) -> str:
    return ROOM_TYPES.get(procthor_type) or snake_case(procthor_type).replace(" ", "_")


class _Segment:
    """A wall's bottom edge from `a` to `b` (HEVEN x, y), the rooms it bounds, its height."""

    def __init__(self, a: np.ndarray, b: np.ndarray, height: float) -> None:
        self.a, self.b, self.height = a, b, height
        self.rooms: set[str] = set()
        self.gaps: list[tuple[float, float]] = []  # intervals along a->b, metres
        self.empty = False

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))

    @property
    def direction(self) -> np.ndarray:
        return (self.b - self.a) / self.length

    def key(self) -> frozenset:
        return frozenset({tuple(np.round(self.a, 3)), tuple(np.round(self.b, 3))})

    def along(self, point: np.ndarray) -> float:
        return float(np.dot(point - self.a, self.direction))


def _wall_segment(reader: _Reader, wall: dict, where: str) -> _Segment:
    points = reader.points(wall, "polygon", where, 2)
    start = np.array(thor_xy(points[0]))
    others = [np.array(thor_xy(p)) for p in points[1:]]
    end = max(others, key=lambda p: float(np.linalg.norm(p - start)))
    if np.linalg.norm(end - start) < 1e-6:
        raise reader.fail(f"{where}.polygon", "a wall needs two distinct bottom corners")
    height = max(p["y"] for p in points) - min(p["y"] for p in points)
    return _Segment(start, end, height if height > 0 else 2.5)


def _walls_and_doors(
    reader: _Reader, house: dict, room_ids: set[str], report: ImportReport, config: ImportConfig
) -> tuple[list[Wall], list[Door]]:
    by_id: dict[str, _Segment] = {}
    unique: dict[frozenset, _Segment] = {}
    for i, wall in enumerate(house.get("walls") or []):
        where = f"walls.{i}"
        wall_id = reader.get(wall, "id", where, str)
        segment = _wall_segment(reader, wall, where)
        shared = unique.setdefault(segment.key(), segment)
        shared.height = max(shared.height, segment.height)
        room = wall.get("roomId")
        if isinstance(room, str) and room in room_ids:
            shared.rooms.add(room)
        shared.empty |= bool(wall.get("empty"))
        by_id[wall_id] = segment  # keeps its own direction: door holes are measured along it

    doors = [
        _door(reader, door, f"doors.{i}", by_id, unique, room_ids)
        for i, door in enumerate(house.get("doors") or [])
    ]
    walls = []
    for n, segment in enumerate(unique.values()):
        if segment.empty:
            doors.append(_open_wall(segment, n, report))
            continue
        for k, (t0, t1) in enumerate(_solid_intervals(segment, config.min_wall_length)):
            a, b = segment.a + t0 * segment.direction, segment.a + t1 * segment.direction
            walls.append(
                Wall(
                    id=f"wall_{n}_{k}",
                    a=[round(float(v), 4) for v in a],
                    b=[round(float(v), 4) for v in b],
                    thickness=config.wall_thickness,
                    height=segment.height,
                )
            )
    return walls, doors


def _door(
    reader: _Reader,
    door: dict,
    where: str,
    by_id: dict[str, _Segment],
    unique: dict[frozenset, _Segment],
    room_ids: set[str],
) -> Door:
    door_id = reader.get(door, "id", where, str)
    wall_id = reader.get(door, "wall0", where, str)
    if wall_id not in by_id:
        raise reader.fail(f"{where}.wall0", f"no wall {wall_id!r} in the house")
    wall = by_id[wall_id]
    corners = reader.points(door, "holePolygon", where, 2)
    t0, t1 = sorted((corners[0]["x"], corners[-1]["x"]))
    if t1 - t0 <= 0:
        raise reader.fail(f"{where}.holePolygon", "the opening has no width")
    start, end = wall.a + t0 * wall.direction, wall.a + t1 * wall.direction
    shared = unique[wall.key()]
    shared.gaps.append(tuple(sorted((shared.along(start), shared.along(end)))))

    room0 = reader.get(door, "room0", where, str)
    room1 = door.get("room1", room0)
    wall1 = door.get("wall1")
    for key, room in (("room0", room0), ("room1", room1)):
        if room not in room_ids:
            raise reader.fail(f"{where}.{key}", f"no room {room!r} in the house")
    exterior = room1 == room0 or (isinstance(wall1, str) and "exterior" in wall1)
    direction = wall.direction
    center = (start + end) / 2.0
    return Door(
        id=door_id,
        rooms=[room0, OUTSIDE if exterior else room1],
        center=[round(float(v), 4) for v in center],
        width=round(float(t1 - t0), 4),
        yaw=round(math.atan2(direction[1], direction[0]), 6),
    )


def _open_wall(segment: _Segment, n: int, report: ImportReport) -> Door:
    rooms = [*sorted(segment.rooms), OUTSIDE, OUTSIDE]
    door_id = f"open_wall_{n}"
    report.add("approximated", door_id, "open wall (no wall between the rooms): a full-width door")
    center = (segment.a + segment.b) / 2.0
    return Door(
        id=door_id,
        rooms=rooms[:2],
        center=[round(float(v), 4) for v in center],
        width=round(segment.length, 4),
        yaw=round(math.atan2(segment.direction[1], segment.direction[0]), 6),
    )


def _solid_intervals(segment: _Segment, min_length: float) -> list[tuple[float, float]]:
    """The parts of [0, length] not cut by door gaps, each at least `min_length` long."""
    pieces, cursor = [], 0.0
    for g0, g1 in sorted(segment.gaps):
        if g0 - cursor >= min_length:
            pieces.append((cursor, g0))
        cursor = max(cursor, g1)
    if segment.length - cursor >= min_length:
        pieces.append((cursor, segment.length))
    return pieces


# -- objects ------------------------------------------------------------------------------


def _items(
    reader: _Reader,
    house: dict,
    assets: AssetCatalogue,
    report: ImportReport,
    config: ImportConfig,
) -> Iterator[ThorItem]:
    """Every object and child, depth first, as a ThorItem; unusable ones are reported."""
    stack = [
        (obj, f"objects.{i}", ()) for i, obj in enumerate(reader.get(house, "objects", "", list))
    ]
    stack.reverse()
    while stack:
        obj, where, parents = stack.pop()
        report.source_elements += 1
        object_id = reader.get(obj, "id", where, str)
        children = obj.get("children") or []
        if not isinstance(children, list):
            raise reader.fail(f"{where}.children", "expected a list")
        stack.extend(
            (child, f"{where}.children.{j}", (object_id,))
            for j, child in reversed(list(enumerate(children)))
        )
        item = _item(reader, obj, where, object_id, parents, assets, report, config)
        if item is not None:
            yield item


def _item(
    reader: _Reader,
    obj: dict,
    where: str,
    object_id: str,
    parents: tuple[str, ...],
    assets: AssetCatalogue,
    report: ImportReport,
    config: ImportConfig,
) -> ThorItem | None:
    asset_id = reader.get(obj, "assetId", where, str)
    position = reader.vector(obj, "position", where)
    rotation = reader.vector(obj, "rotation", where)
    size = assets.asset_size(asset_id)
    category = assets.asset_category(asset_id)
    if size is None:
        guess = assets.category_of(object_id.split("|")[0])
        known = assets.has(guess) and assets.info(guess).size is not None
        if not known:
            reason = f"asset {asset_id!r} is not in the asset database and its type is unknown"
            report.add("skipped", object_id, reason, unknown_asset=True)
            return None
        category, size = guess, assets.median_size(guess)
        reason = f"asset {asset_id!r} is not in the asset database: median {guess} size used"
        report.add("approximated", object_id, reason, unknown_asset=True)
    tilt = tilt_deg(rotation)
    if tilt > config.tilt_tolerance_deg:
        box = box_from_corners(box_corners(position, rotation, size))
    else:
        box = box_from_pose(position, rotation, size)
    return ThorItem(
        id=object_id, category=category, box=box, asset=asset_id, parents=parents, tilt_deg=tilt
    )
