"""Import the AI2-THOR scenes whose object metadata the `procthor` package ships.

`procthor/databases/ai2thor-object-metadata.json` maps a kind ("bathrooms", "bedrooms",
"kitchens", "living_rooms", "robothor") to a list of scenes, each a list of AI2-THOR object
metadata dicts (`objectId`, `objectType`, `assetId`, `axisAlignedBoundingBox` and
`objectOrientedBoundingBox` with `cornerPoints`, `position`, `rotation`, `parentReceptacles`,
...). Each scene becomes one room: its outline is the `Floor` object's box, or the extent of
all objects where there is no floor (RoboTHOR), and four walls are put around it. Boxes come
from the metadata's own corner points (oriented where given, else axis-aligned), so assets
missing from the asset database still have their true size; support comes from
`parentReceptacles`.
"""

from __future__ import annotations

import importlib.resources
import json
from collections.abc import Iterator, Sequence

import numpy as np
import shapely

from heven.core import InputError, SceneFormatError
from heven.world.assets import AssetCatalogue, catalogue
from heven.world.importers.assembly import (
    ImportConfig,
    SceneParts,
    ThorItem,
    assemble_scene,
    room_polygon,
)
from heven.world.importers.report import ImportReport
from heven.world.importers.thor_frame import box_from_corners, tilt_deg
from heven.world.scene import Room, Scene, Wall

METADATA_FILE = "ai2thor-object-metadata.json"

KIND_ROOM_TYPES: dict[str, str] = {
    "kitchens": "kitchen",
    "living_rooms": "living_room",
    "bedrooms": "bedroom",
    "bathrooms": "bathroom",
    "robothor": "apartment",
}
"""Room type given to the one room of each kind's scenes (RoboTHOR's are whole apartments)."""

AI2THOR_KINDS: tuple[str, ...] = tuple(KIND_ROOM_TYPES)


def import_ai2thor_metadata(
    limit: int | None = None,
    kinds: Sequence[str] = AI2THOR_KINDS,
    config: ImportConfig | None = None,
) -> Iterator[tuple[Scene, ImportReport]]:
    """Import the shipped AI2-THOR scenes of `kinds`, one (Scene, ImportReport) each, in the
    order of `kinds`; `limit` caps the number of scenes per kind."""
    unknown = [kind for kind in kinds if kind not in KIND_ROOM_TYPES]
    if unknown:
        raise InputError(f"unknown AI2-THOR scene kind(s) {unknown} (known: {AI2THOR_KINDS})")
    if limit is not None and limit < 0:
        raise InputError(f"limit must be >= 0, got {limit}")
    config = config or ImportConfig()
    assets = catalogue()
    metadata = _load_metadata()
    for kind in kinds:
        scenes = metadata.get(kind, [])
        for index, objects in enumerate(scenes[:limit]):
            yield metadata_scene_to_scene(objects, kind, index, assets, config)


def metadata_scene_to_scene(
    objects: list,
    kind: str,
    index: int,
    assets: AssetCatalogue,
    config: ImportConfig,
) -> tuple[Scene, ImportReport]:
    """One AI2-THOR scene (its list of object metadata) as a one-room scene."""
    scene_id = f"ai2thor-{kind.replace('_', '-')}-{index:02d}"
    source = f"{METADATA_FILE} {kind}[{index}]"
    report = ImportReport(scene_id=scene_id, source=source, source_elements=len(objects))
    items, floors = [], []
    for i, obj in enumerate(objects):
        item = _item(obj, source, i, assets)
        if item.asset and assets.asset_size(item.asset) is None:
            reason = (
                f"asset {item.asset!r} is not in the asset database: box from the scene's "
                "metadata, category from its objectType"
            )
            report.add("approximated", item.id, reason, unknown_asset=True)
        if item.category == "floor":
            floors.append(item)
        else:
            items.append(item)
    room = _room(floors, items, kind, report)
    walls = _walls_around(room, config)
    meta = {
        "source": "procthor",
        "dataset": "ai2thor-object-metadata",
        "kind": kind,
        "index": index,
    }
    scene = assemble_scene(
        scene_id,
        meta,
        SceneParts([room], walls, []),
        items,
        assets,
        report,
        config,
        floor_ids=frozenset(f.id for f in floors),
    )
    return scene, report


def _load_metadata() -> dict:
    path = importlib.resources.files("procthor").joinpath("databases", METADATA_FILE)
    with path.open("r", encoding="utf-8") as handle:
        return json.load(handle)


def _item(obj: dict, source: str, i: int, assets: AssetCatalogue) -> ThorItem:
    where = f"objects.{i}"
    try:
        object_id, thor_type = str(obj["objectId"]), str(obj["objectType"])
        box = obj.get("objectOrientedBoundingBox") or obj["axisAlignedBoundingBox"]
        corners = np.asarray(box["cornerPoints"], dtype=float)
        rotation = obj["rotation"]
        parents = tuple(obj.get("parentReceptacles") or ())
    except (KeyError, TypeError, ValueError) as err:
        raise SceneFormatError(source, where, f"malformed object metadata: {err}") from None
    if corners.shape != (8, 3) or not np.all(np.isfinite(corners)):
        raise SceneFormatError(source, f"{where}.cornerPoints", "expected 8 finite [x, y, z]")
    return ThorItem(
        id=object_id,
        category=assets.category_of(thor_type),
        box=box_from_corners(corners),
        asset=obj.get("assetId") or None,
        parents=parents,
        tilt_deg=tilt_deg(rotation),
    )


def _room(floors: list[ThorItem], items: list[ThorItem], kind: str, report: ImportReport) -> Room:
    if floors:
        outline = shapely.unary_union([shapely.Polygon(f.box.footprint()) for f in floors])
        how = "the Floor object's box"
    else:
        outline = shapely.unary_union([shapely.Polygon(i.box.footprint()) for i in items])
        how = "the extent of its objects (no Floor object; its inner walls are not known)"
    rectangle = shapely.minimum_rotated_rectangle(outline)
    report.add("approximated", "room|0", f"room outline: the rectangle around {how}")
    polygon = room_polygon(list(rectangle.exterior.coords)[:-1])
    return Room(id="room|0", type=KIND_ROOM_TYPES[kind], polygon=polygon)


def _walls_around(room: Room, config: ImportConfig) -> list[Wall]:
    corners = room.polygon
    return [
        Wall(id=f"wall_{k}", a=a, b=b, thickness=config.wall_thickness)
        for k, (a, b) in enumerate(zip(corners, corners[1:] + corners[:1], strict=True))
    ]
