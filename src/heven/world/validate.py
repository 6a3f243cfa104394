"""Scene validation: the physical and structural promises every benchmark scene must keep.

`validate_scene` runs every check and returns the problems found (an empty list for a good
scene). Checks, in order:

- unique_ids: no two elements (rooms, walls, doors, furniture, objects) share an id.
- references: rooms, supporting furniture and its surfaces named by elements exist, and a
  support's relation matches its surface's.
- support: an object "on" a surface has its box bottom within `z_tolerance` of the surface
  and its footprint inside the furniture's footprint; an object "in" a level lies inside the
  furniture's box, bottom on the level, top under the level's clearance; an object without a
  support rests on the floor (z = 0).
- object_overlap: no two small objects interpenetrate (oriented boxes, `object_tolerance`).
- furniture_overlap: no two pieces of furniture overlap (`furniture_tolerance`).
- reachability: one connected component of the robot's free space (heven.world.navigation)
  reaches into every room.
- target_instances: a generated scene (meta "suite" multi-room or single-room) holds
  `instances_per_target` instances of each target category, with distinct attribute sets.
  Other scenes (imported houses) are exempt; that is reported as an "info" problem.

In an imported house (meta "source" "procthor") the physical checks (support, object_overlap,
furniture_overlap) report "warning"s: its geometry is the source's (a chair tucked under a
desk, a TV wider than its stand), usable as it is. The structural checks stay errors.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
import shapely

from heven.core import TARGET_CATEGORIES, Box3D
from heven.world.navigation import NavGrid, NavGridConfig
from heven.world.scene import Furniture, Scene, SmallObject

GENERATED_SUITES = ("multi-room", "single-room")
IMPORTED_SOURCES = ("procthor",)  # meta "source" of scenes made by heven.world.importers


@dataclass(frozen=True)
class ValidationConfig:
    """Tolerances of the checks, metres.

    z_tolerance: a supported object's box bottom may be this far from its surface.
    footprint_tolerance: a supported object's footprint may stick out of its support this far.
    object_tolerance, furniture_tolerance: two boxes may interpenetrate this deep (both
        horizontally and vertically) before it counts as an overlap.
    robot_radius: the robot that must reach every room.
    instances_per_target: instances of each target category in a generated scene.
    """

    z_tolerance: float = 0.02
    footprint_tolerance: float = 0.005
    object_tolerance: float = 0.002
    furniture_tolerance: float = 0.01
    robot_radius: float = 0.25
    instances_per_target: int = 5


@dataclass(frozen=True)
class Problem:
    """One failed check: the check's name, the offending element's id and what is wrong.
    severity "warning" and "info" mark problems that do not make the scene invalid."""

    check: str
    element: str
    message: str
    severity: Literal["error", "warning", "info"] = "error"

    @property
    def is_error(self) -> bool:
        return self.severity == "error"

    def to_dict(self) -> dict:
        return asdict(self)


def validate_scene(scene: Scene, config: ValidationConfig | None = None) -> list[Problem]:
    """Every problem of `scene`, in the order of the checks (see the module docstring)."""
    cfg = config or ValidationConfig()
    physical = [
        *_supports(scene, cfg),
        *_object_overlaps(scene, cfg),
        *_furniture_overlaps(scene, cfg),
    ]
    if scene.meta.get("source") in IMPORTED_SOURCES:
        # An imported house's own geometry (a chair tucked under a desk, a TV wider than its
        # stand) is reported, but it is the house's, not a broken promise of ours.
        physical = [dataclasses.replace(p, severity="warning") for p in physical]
    return [
        *_unique_ids(scene),
        *_references(scene),
        *physical,
        *_reachability(scene, cfg),
        *_target_instances(scene, cfg),
    ]


def _unique_ids(scene: Scene) -> list[Problem]:
    elements = [*scene.rooms, *scene.walls, *scene.doors, *scene.furniture, *scene.objects]
    counts = Counter(element.id for element in elements)
    return [
        Problem("unique_ids", element_id, f"id used by {n} elements")
        for element_id, n in counts.items()
        if n > 1
    ]


def _references(scene: Scene) -> list[Problem]:
    rooms, furniture = scene.room_by_id(), scene.furniture_by_id()
    problems = []

    def room_exists(element_id: str, room: str | None, allowed: tuple[str, ...] = ()) -> None:
        if room is not None and room not in rooms and room not in allowed:
            problems.append(Problem("references", element_id, f"unknown room {room!r}"))

    for door in scene.doors:
        for room in door.rooms:
            room_exists(door.id, room, allowed=("outside",))
    for piece in scene.furniture:
        room_exists(piece.id, piece.room)
    for obj in scene.objects:
        room_exists(obj.id, obj.room)
        if obj.support is None:
            continue
        holder = furniture.get(obj.support.furniture)
        if holder is None:
            problems.append(
                Problem("references", obj.id, f"unknown furniture {obj.support.furniture!r}")
            )
            continue
        try:
            surface = holder.surface(obj.support.surface)
        except KeyError:
            message = f"furniture {holder.id!r} has no surface {obj.support.surface!r}"
            problems.append(Problem("references", obj.id, message))
            continue
        if surface.relation != obj.support.relation:
            message = (
                f"supported {obj.support.relation!r} surface {surface.name!r} of {holder.id!r}, "
                f"which holds things {surface.relation!r}"
            )
            problems.append(Problem("references", obj.id, message))
    return problems


def _footprint(box: Box3D) -> shapely.Polygon:
    return shapely.Polygon(box.footprint())


def _supports(scene: Scene, cfg: ValidationConfig) -> list[Problem]:
    furniture = scene.furniture_by_id()
    problems = []
    for obj in scene.objects:
        box = obj.box.to_box()
        if obj.support is None:
            if abs(box.bottom_z) > cfg.z_tolerance:
                message = f"no support but its bottom is at z = {box.bottom_z:.3f} m, not the floor"
                problems.append(Problem("support", obj.id, message))
            continue
        holder = furniture.get(obj.support.furniture)
        if holder is None:
            continue  # reported by the references check
        try:
            surface = holder.surface(obj.support.surface)
        except KeyError:
            continue  # reported by the references check
        problems.extend(_support_problems(obj, box, holder, surface.z, surface.clearance, cfg))
    return problems


def _support_problems(
    obj: SmallObject,
    box: Box3D,
    holder: Furniture,
    surface_z: float,
    clearance: float | None,
    cfg: ValidationConfig,
) -> list[Problem]:
    holder_box = holder.box.to_box()
    problems = []
    gap = box.bottom_z - surface_z
    if abs(gap) > cfg.z_tolerance:
        message = (
            f"bottom z = {box.bottom_z:.3f} m is {gap:+.3f} m from surface "
            f"{obj.support.surface!r} of {holder.id!r} (z = {surface_z:.3f} m)"
        )
        problems.append(Problem("support", obj.id, message))
    outline = _footprint(holder_box).buffer(cfg.footprint_tolerance)
    if not outline.contains(_footprint(box)):
        problems.append(Problem("support", obj.id, f"footprint sticks out of {holder.id!r}"))
    if obj.support.relation == "in":
        ceiling = surface_z + clearance if clearance is not None else holder_box.top_z
        if box.top_z > ceiling + cfg.z_tolerance:
            message = (
                f"top z = {box.top_z:.3f} m is above the space of level "
                f"{obj.support.surface!r} of {holder.id!r} (up to z = {ceiling:.3f} m)"
            )
            problems.append(Problem("support", obj.id, message))
    return problems


def _overlapping_pairs(boxes: list[Box3D], tolerance: float) -> list[tuple[int, int]]:
    """Index pairs (i < j) of boxes that interpenetrate deeper than `tolerance` both
    horizontally (shrunk footprints intersect) and vertically."""
    shrunk = np.array([_footprint(b).buffer(-tolerance) for b in boxes], dtype=object)
    if len(shrunk) < 2:
        return []
    tree = shapely.STRtree(shrunk)
    left, right = tree.query(shrunk, predicate="intersects")
    pairs = []
    for i, j in zip(left.tolist(), right.tolist(), strict=True):
        if i >= j:
            continue
        z_overlap = min(boxes[i].top_z, boxes[j].top_z) - max(boxes[i].bottom_z, boxes[j].bottom_z)
        if z_overlap > tolerance:
            pairs.append((i, j))
    return pairs


def _object_overlaps(scene: Scene, cfg: ValidationConfig) -> list[Problem]:
    boxes = [obj.box.to_box() for obj in scene.objects]
    return [
        Problem("object_overlap", scene.objects[i].id, f"interpenetrates {scene.objects[j].id!r}")
        for i, j in _overlapping_pairs(boxes, cfg.object_tolerance)
    ]


def _furniture_overlaps(scene: Scene, cfg: ValidationConfig) -> list[Problem]:
    boxes = [piece.box.to_box() for piece in scene.furniture]
    return [
        Problem("furniture_overlap", scene.furniture[i].id, f"overlaps {scene.furniture[j].id!r}")
        for i, j in _overlapping_pairs(boxes, cfg.furniture_tolerance)
    ]


def _reachability(scene: Scene, cfg: ValidationConfig) -> list[Problem]:
    grid = NavGrid.from_scene(scene, NavGridConfig(robot_radius=cfg.robot_radius))
    labels = grid.components()
    components_of = {
        room.id: set(np.unique(labels[grid.polygon_mask(np.array(room.polygon))]).tolist()) - {0}
        for room in scene.rooms
    }
    problems = [
        Problem("reachability", room_id, "no floor where the robot fits")
        for room_id, components in components_of.items()
        if not components
    ]
    coverage = Counter(itertools.chain.from_iterable(components_of.values()))
    if not coverage:
        return problems
    main, _ = coverage.most_common(1)[0]
    connected = [room_id for room_id, comps in components_of.items() if main in comps]
    for room_id, components in components_of.items():
        if components and main not in components:
            message = f"cannot be reached from room {connected[0]!r}"
            problems.append(Problem("reachability", room_id, message))
    return problems


def _target_instances(scene: Scene, cfg: ValidationConfig) -> list[Problem]:
    suite = scene.meta.get("suite")
    if suite not in GENERATED_SUITES:
        message = "not a generated suite scene: target instance counts not checked"
        return [Problem("target_instances", scene.id, message, severity="info")]
    by_category: dict[str, list[SmallObject]] = defaultdict(list)
    for obj in scene.objects:
        by_category[obj.category].append(obj)
    problems = []
    for category in TARGET_CATEGORIES:
        instances = by_category[category]
        if len(instances) != cfg.instances_per_target:
            message = f"{len(instances)} instances, expected {cfg.instances_per_target}"
            problems.append(Problem("target_instances", category, message))
        attribute_sets = Counter(frozenset(obj.attributes.items()) for obj in instances)
        for attributes, n in attribute_sets.items():
            if n > 1:
                words = ", ".join(f"{k}={v}" for k, v in sorted(attributes)) or "no attributes"
                message = f"{n} instances share the attributes ({words})"
                problems.append(Problem("target_instances", category, message))
    return problems
