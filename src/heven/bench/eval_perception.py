"""How well the agent's perception and mapping recovered a scene: objects, rooms, free space.

Objects. Each ground-truth element (furniture, small object) is matched to at most one map
object, greedily by decreasing 3D box IoU: a pair qualifies when the map object's label is the
element's category and either their IoU reaches `min_iou` or the map object's box centre lies
in the element's box grown by `center_margin` (a partial view gives a partial box whose IoU
with the whole can be small; its centre still lies on the object). Recall = matched elements /
elements, precision = matched map objects / map objects, for furniture and small objects
separately: a map object counts as furniture when its label is a furniture category of the
asset catalogue. Small objects are also broken down by size class: target categories by
`core.size_class`, others by box volume (below `small_volume` m^3 small, below
`medium_volume` medium, else large; the thresholds separate the target classes' volumes).
Mean IoU is over matches.

Rooms, on the ground-truth grid (`NavGrid.free` cells, each in the scene room whose polygon
holds its centre; the agent's room label is read at the same centre). Purity: the share of
room-labelled cells that lie in their predicted room's majority true room. Coverage: the share
of true room cells that lie in the predicted room covering most of their true room.

Free space: `coverage` is the share of true free cells the agent's map knows (seen free or
occupied), `agreement` the share it holds as free.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from heven.agent.mapping.occupancy import OccupancyMap
from heven.agent.mapping.rooms import RoomMap
from heven.agent.perception.boxes import box_iou
from heven.agent.perception.objects import MapObject, ObjectMap
from heven.core import SIZE_CLASS_OF, SIZE_CLASSES, Box3D
from heven.world.assets import catalogue
from heven.world.navigation import NavGrid
from heven.world.scene import Scene


@dataclass(frozen=True, slots=True)
class PerceptionEvalConfig:
    """Matching thresholds (m, m^3)."""

    min_iou: float = 0.1
    center_margin: float = 0.1
    small_volume: float = 2.0e-4
    medium_volume: float = 1.2e-2


@dataclass(frozen=True, slots=True)
class _Truth:
    category: str
    box: Box3D
    furniture: bool
    size_class: str | None


def size_class_of(category: str, box: Box3D, config: PerceptionEvalConfig) -> str:
    """A target category's size class, else one by the box volume (module docstring)."""
    if category in SIZE_CLASS_OF:
        return SIZE_CLASS_OF[category]
    volume = box.size[0] * box.size[1] * box.size[2]
    if volume < config.small_volume:
        return "small"
    return "medium" if volume < config.medium_volume else "large"


def _truths(scene: Scene, config: PerceptionEvalConfig) -> list[_Truth]:
    truths = [_Truth(f.category, f.box.to_box(), True, None) for f in scene.furniture]
    for obj in scene.objects:
        box = obj.box.to_box()
        truths.append(_Truth(obj.category, box, False, size_class_of(obj.category, box, config)))
    return truths


def match_objects(
    truths: list[_Truth], found: list[MapObject], config: PerceptionEvalConfig
) -> list[tuple[int, int, float]]:
    """One-to-one matches (truth index, map object index, IoU), greedy by decreasing IoU."""
    pairs = []
    for i, truth in enumerate(truths):
        for j, obj in enumerate(found):
            if obj.label != truth.category:
                continue
            iou = box_iou(truth.box, obj.box)
            inside = bool(truth.box.contains(np.array(obj.box.center), -config.center_margin)[0])
            if iou >= config.min_iou or inside:
                pairs.append((iou, i, j))
    used_truth, used_found, matches = set(), set(), []
    for iou, i, j in sorted(pairs, key=lambda p: (-p[0], p[1], p[2])):
        if i not in used_truth and j not in used_found:
            used_truth.add(i)
            used_found.add(j)
            matches.append((i, j, iou))
    return matches


def _ratio(numerator: int, denominator: int) -> float | None:
    return numerator / denominator if denominator else None


def evaluate_objects(
    scene: Scene, found: Sequence[MapObject], config: PerceptionEvalConfig | None = None
) -> dict:
    """Recall, precision and mean IoU of map objects for furniture and small objects, and
    recall per size class (module docstring)."""
    config = config or PerceptionEvalConfig()
    truths, found = _truths(scene, config), list(found)
    matches = match_objects(truths, found, config)
    furniture_labels = set(catalogue().categories("furniture")) | {
        f.category for f in scene.furniture
    }
    result = {}
    for group, is_furniture in (("furniture", True), ("objects", False)):
        truth_ids = {i for i, t in enumerate(truths) if t.furniture == is_furniture}
        found_ids = {
            j for j, o in enumerate(found) if (o.label in furniture_labels) == is_furniture
        }
        hits = [(i, j, iou) for i, j, iou in matches if i in truth_ids]
        true_positives = sum(j in found_ids for _, j, _ in hits)
        result[group] = {
            "truth": len(truth_ids),
            "found": len(found_ids),
            "matched": len(hits),
            "recall": _ratio(len(hits), len(truth_ids)),
            "precision": _ratio(true_positives, len(found_ids)),
            "mean_iou": float(np.mean([iou for _, _, iou in hits])) if hits else None,
        }
    matched = {i for i, _, _ in matches}
    by_class = {}
    for size in SIZE_CLASSES:
        ids = [i for i, t in enumerate(truths) if t.size_class == size]
        hits = sum(i in matched for i in ids)
        by_class[size] = {"truth": len(ids), "matched": hits, "recall": _ratio(hits, len(ids))}
    result["objects"]["by_size_class"] = by_class
    return result


def _true_room_cells(scene: Scene, truth: NavGrid) -> tuple[np.ndarray, np.ndarray]:
    """Centres (N, 2) of the true free cells and their true room index (N,), -1 if none."""
    room_of = np.full(truth.shape, -1, dtype=int)
    for index, room in enumerate(scene.rooms):
        room_of[truth.polygon_mask(np.asarray(room.polygon, dtype=float)) & (room_of < 0)] = index
    rows, cols = np.nonzero(truth.free)
    return truth.to_world(np.column_stack([rows, cols])), room_of[rows, cols]


def _sample(
    values: np.ndarray, origin: np.ndarray, resolution: float, xy: np.ndarray
) -> np.ndarray:
    """values[row, col] of the grid cells holding the (N, 2) points; 0 outside the grid."""
    col_row = np.floor((xy - np.asarray(origin, float)) / resolution).astype(int)
    h, w = values.shape
    inside = (col_row[:, 0] >= 0) & (col_row[:, 0] < w) & (col_row[:, 1] >= 0) & (col_row[:, 1] < h)
    out = np.zeros(len(xy), dtype=values.dtype)
    out[inside] = values[col_row[inside, 1], col_row[inside, 0]]
    return out


def evaluate_rooms(scene: Scene, rooms: RoomMap, truth: NavGrid | None = None) -> dict:
    """Room purity and coverage of the agent's room map (module docstring)."""
    truth = truth or NavGrid.from_scene(scene)
    centres, true_room = _true_room_cells(scene, truth)
    predicted = _sample(rooms.labels, rooms.origin, rooms.resolution, centres)
    in_room = true_room >= 0
    joint = Counter(zip(predicted[in_room].tolist(), true_room[in_room].tolist(), strict=True))
    best_true: dict[int, int] = {}  # predicted room -> cells in its majority true room
    best_predicted: dict[int, int] = {}  # true room -> cells of it in its best predicted room
    for (pred, true), cells in joint.items():
        if pred > 0:
            best_true[pred] = max(best_true.get(pred, 0), cells)
            best_predicted[true] = max(best_predicted.get(true, 0), cells)
    labelled = int(np.sum(predicted[in_room] > 0))
    return {
        "truth": len(scene.rooms),
        "found": len(rooms.rooms),
        "purity": _ratio(sum(best_true.values()), labelled),
        "coverage": _ratio(sum(best_predicted.values()), int(in_room.sum())),
    }


def evaluate_free_space(
    scene: Scene,
    known: np.ndarray,
    free: np.ndarray,
    origin: np.ndarray,
    resolution: float,
    truth: NavGrid | None = None,
) -> dict:
    """Coverage and agreement (module docstring) of an agent's grid: `known` and `free` (H, W)
    bool, its lower-left corner at world `origin` (2,), cells `resolution` m wide."""
    truth = truth or NavGrid.from_scene(scene)
    rows, cols = np.nonzero(truth.free)
    centres = truth.to_world(np.column_stack([rows, cols]))
    seen = _sample(np.asarray(known, bool), origin, resolution, centres)
    held_free = _sample(np.asarray(free, bool), origin, resolution, centres)
    return {
        "coverage": _ratio(int(seen.sum()), len(centres)),
        "agreement": _ratio(int(held_free.sum()), len(centres)),
    }


def evaluate_perception(
    scene: Scene,
    object_map: ObjectMap,
    occupancy: OccupancyMap | None = None,
    rooms: RoomMap | None = None,
    config: PerceptionEvalConfig | None = None,
) -> dict:
    """Everything above for one scene (the view the robot explored) as a JSON-ready dict:
    "furniture", "objects" (with "by_size_class"), "map" (objects, size in MB), and "rooms"
    and "free_space" when the agent's room map and occupancy map are given."""
    result = evaluate_objects(scene, object_map.objects(), config)
    result["map"] = {
        "objects": len(object_map.objects()),
        "size_mb": object_map.size_bytes() / 1e6,
        "stats": asdict(object_map.stats),
    }
    truth = NavGrid.from_scene(scene) if occupancy is not None or rooms is not None else None
    if rooms is not None:
        result["rooms"] = evaluate_rooms(scene, rooms, truth)
    if occupancy is not None:
        result["free_space"] = evaluate_free_space(
            scene, occupancy.known, occupancy.free, occupancy.origin, occupancy.resolution, truth
        )
    return result
