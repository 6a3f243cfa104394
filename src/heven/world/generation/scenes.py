"""The two benchmark suites: multi-room homes and single rooms of controlled complexity.

Each scene is made from its own seed (`numpy.random.SeedSequence(seed, spawn_key=(index,))`),
split into independent streams for the floor plan, the furniture, the suite's parameters and
the objects, so the same seed and index always give the same, byte-identical scene, and in a
single-room scene the furniture does not depend on the object count or target entropy.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Callable, Iterator

import numpy as np
from scipy import ndimage

from heven.core import TARGET_CATEGORIES, ConfigError, InputError
from heven.world.assets import AssetCatalogue, catalogue
from heven.world.generation.config import MultiRoomConfig, PlacementConfig, SingleRoomConfig
from heven.world.generation.entropy import make_grid, measure, place_by_entropy
from heven.world.generation.furnish import PlacedPiece, furnish_room
from heven.world.generation.layout import (
    FloorPlan,
    LayoutError,
    Rect,
    connect,
    hallway_plan,
    split_plan,
)
from heven.world.generation.populate import (
    PlacedObject,
    PlacementError,
    ReachMap,
    make_slots,
    object_record,
    place_clutter,
    place_targets,
    target_drafts,
)
from heven.world.physics import settle
from heven.world.scene import Scene, parse_scene

GENERATOR_VERSION = "1.0"
SUITES = ("multi-room", "single-room")

_BASE_TYPES = ("living_room", "kitchen", "bedroom", "bathroom")
_EXTRA_TYPES = ("bedroom", "office", "dining_room", "bathroom")
_EXTRA_WEIGHTS = np.array([3.0, 2.0, 2.0, 1.0])
_MAX_OF = {"bedroom": 4, "office": 2, "dining_room": 1, "bathroom": 2}


class GenerationError(InputError):
    """No valid scene came out of `max_attempts` layouts (raise max_attempts or relax the
    configuration)."""


# ----------------------------------------------------------------------------- helpers


def _r(v: float) -> float:
    return round(float(v), 4)


def _streams(seed: int, index: int, n: int) -> list[np.random.Generator]:
    root = np.random.SeedSequence(seed, spawn_key=(index,))
    return [np.random.default_rng(s) for s in root.spawn(n)]


def _config_meta(cfg: PlacementConfig) -> dict:
    out = {}
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def _room_area_mid(cat: AssetCatalogue, room_type: str) -> float:
    low, high = cat.room_spec(room_type).get("area", [10.0, 20.0])
    return (float(low) + float(high)) / 2.0


def _room_types(rng: np.random.Generator, k: int) -> list[str]:
    """The `k` room types of a home: the base types first, then extras drawn by weight, at
    most `_MAX_OF[type]` of each."""
    types = list(_BASE_TYPES[:k])
    while len(types) < k:
        allowed = np.array([types.count(t) < _MAX_OF[t] for t in _EXTRA_TYPES], dtype=float)
        p = _EXTRA_WEIGHTS * allowed
        types.append(str(rng.choice(_EXTRA_TYPES, p=p / p.sum())))
    return types


def _room_ids(types: tuple[str, ...] | list[str]) -> list[str]:
    seen: Counter[str] = Counter()
    ids = []
    for t in types:
        ids.append(f"{t}_{seen[t]}")
        seen[t] += 1
    return ids


def _furniture_record(piece: PlacedPiece, fid: str, room_id: str, cat: AssetCatalogue) -> dict:
    info = cat.info(piece.category)
    sx, sy, sz = piece.size
    cx, cy = piece.body.center
    surfaces = []
    for s in info.surfaces:
        rec = {"name": s.name, "z": _r(s.z(0.0, sz)), "relation": s.relation}
        clearance = s.clearance_m(sz)
        if clearance is not None:
            rec["clearance"] = _r(clearance)
        surfaces.append(rec)
    return {
        "id": fid,
        "category": piece.category,
        "room": room_id,
        "box": {
            "center": [_r(cx), _r(cy), _r(sz / 2.0)],
            "size": [sx, sy, sz],
            "yaw": _r(piece.yaw),
        },
        "shape": info.shape or "solid",
        "container": info.container,
        "surfaces": surfaces,
        "asset": piece.asset,
    }


def _furniture_records(
    pieces: list[PlacedPiece], room_ids: list[str], cat: AssetCatalogue
) -> list[dict]:
    seen: Counter[str] = Counter()
    out = []
    for piece in pieces:
        out.append(
            _furniture_record(
                piece, f"{piece.category}_{seen[piece.category]}", room_ids[piece.room], cat
            )
        )
        seen[piece.category] += 1
    return out


def _structure(plan: FloorPlan, room_ids: list[str], cfg: PlacementConfig) -> dict:
    walls = [
        {
            "id": f"wall_{i}",
            "a": [_r(a[0]), _r(a[1])],
            "b": [_r(b[0]), _r(b[1])],
            "thickness": cfg.wall_thickness,
            "height": cfg.wall_height,
        }
        for i, (a, b) in enumerate(plan.wall_segments())
    ]
    doors = [
        {
            "id": f"door_{i}",
            "rooms": [room_ids[d.a], room_ids[d.b]],
            "center": [_r(d.center_xy[0]), _r(d.center_xy[1])],
            "width": _r(d.width),
            "yaw": _r(d.yaw),
        }
        for i, d in enumerate(plan.doors)
    ]
    rooms = [
        {"id": room_ids[i], "type": plan.types[i], "polygon": plan.rooms[i].polygon()}
        for i in range(len(plan.rooms))
    ]
    return {"rooms": rooms, "walls": walls, "doors": doors}


# ----------------------------------------------------------------------------- reachability


def _unreachable(
    scene: Scene, pieces: list[PlacedPiece], cfg: PlacementConfig
) -> tuple[list[int], list[int], ReachMap | None]:
    """Rooms (indices) that the main free-space component does not reach, pieces none of
    whose access points it reaches, and the distance to that component (uses
    heven.world.navigation's grid)."""
    from heven.world.navigation import NavGrid

    grid = NavGrid.from_scene(scene, robot_radius=cfg.robot_radius, resolution=cfg.nav_resolution)
    labels = grid.components()
    per_room = []
    for room in scene.rooms:
        mask = grid.polygon_mask(np.array(room.polygon))
        per_room.append(sorted(set(np.unique(labels[mask]).tolist()) - {0}))
    coverage = Counter(c for comps in per_room for c in comps)
    if not coverage:
        return list(range(len(scene.rooms))), list(range(len(pieces))), None
    main = min(coverage, key=lambda c: (-coverage[c], c))
    bad_rooms = [i for i, comps in enumerate(per_room) if main not in comps]

    def label_at(xy: tuple[float, float]) -> int:
        point = np.asarray(xy, dtype=float)
        if not grid.is_free(point):
            snapped = grid.nearest_free(point)
            if np.linalg.norm(snapped - point) > 0.3:
                return 0
            point = snapped
        row, col = grid.to_cell(point)
        return int(labels[row, col])

    bad_pieces = [
        i for i, p in enumerate(pieces) if all(label_at(xy) != main for xy in p.access_points)
    ]
    distance = ndimage.distance_transform_edt(labels != main) * grid.resolution
    reach = ReachMap(tuple(float(v) for v in grid.origin), float(grid.resolution), distance)
    return bad_rooms, bad_pieces, reach


def _repair(
    skeleton: dict,
    pieces: list[PlacedPiece],
    room_ids: list[str],
    cat: AssetCatalogue,
    cfg: PlacementConfig,
) -> tuple[list[PlacedPiece], ReachMap]:
    """Drop pieces until every room and every remaining piece is reachable; LayoutError if
    the rooms stay cut off even without furniture. Returns the pieces and the distance map
    to the robot's reachable free space."""
    pieces = list(pieces)
    for _ in range(12):
        scene = parse_scene(
            {"id": "draft", **skeleton, "furniture": _furniture_records(pieces, room_ids, cat)}
        )
        bad_rooms, bad_pieces, reach = _unreachable(scene, pieces, cfg)
        if not bad_rooms and not bad_pieces and reach is not None:
            return pieces, reach
        if bad_rooms and not pieces:
            break
        drop = set(bad_pieces)
        for room in bad_rooms:  # the room is cut off: drop its last piece too
            in_room = [i for i, p in enumerate(pieces) if p.room == room]
            if in_room:
                drop.add(in_room[-1])
        if not drop:
            break
        pieces = [p for i, p in enumerate(pieces) if i not in drop]
    raise LayoutError("could not make every room reachable")


# ----------------------------------------------------------------------------- multi-room


def _multi_room_plan(
    rng: np.random.Generator, cfg: MultiRoomConfig, cat: AssetCatalogue
) -> FloorPlan:
    n = int(rng.integers(cfg.min_rooms, cfg.max_rooms + 1))
    use_hallway = n >= cfg.hallway_min_rooms and rng.random() < cfg.hallway_p
    if use_hallway:
        types = _room_types(rng, n - 1)
        depths = (float(rng.uniform(*cfg.side_depth)), float(rng.uniform(*cfg.side_depth)))
        mean_depth = sum(depths) / 2.0
        widths = []
        for t in types:
            low, high = cat.room_spec(t).get("area", [10.0, 20.0])
            w = float(rng.uniform(float(low), float(high))) / mean_depth
            widths.append(min(max(w, cfg.min_room_side), 6.0))
        plan = hallway_plan(
            rng,
            types,
            widths,
            float(rng.uniform(*cfg.hallway_width)),
            depths,
            cfg.door_width,
            cfg.door_corner_margin,
            cfg.extra_door_p,
        )
    else:
        types = _room_types(rng, n)
        area = sum(float(rng.uniform(*cfg.split_room_area)) for _ in range(n))
        area = min(area, cfg.max_extent**2)
        aspect = float(rng.uniform(0.7, 1.45))
        width = min(math.sqrt(area * aspect), cfg.max_extent)
        depth = min(area / width, cfg.max_extent)
        rects = split_plan(rng, n, round(width, 3), round(depth, 3), cfg.min_room_side)
        # the largest rooms get the types that want the most floor
        by_area = sorted(range(n), key=lambda i: (-rects[i].area, i))
        by_need = sorted(range(n), key=lambda i: (-_room_area_mid(cat, types[i]), i))
        assigned = [""] * n
        for r_index, t_index in zip(by_area, by_need, strict=True):
            assigned[r_index] = types[t_index]
        entry = assigned.index("living_room") if "living_room" in assigned else 0
        doors = connect(rng, rects, cfg.door_width, cfg.door_corner_margin, cfg.extra_door_p, entry)
        plan = FloorPlan(
            tuple(rects), tuple(assigned), doors, entry, Rect(0.0, 0.0, width, depth), "split"
        )
    if plan.outline.width > cfg.max_extent + 1e-6 or plan.outline.height > cfg.max_extent + 1e-6:
        raise LayoutError(
            f"home of {plan.outline.width:.1f} x {plan.outline.height:.1f} m is too large"
        )
    return plan


def _furniture_and_slots(
    skeleton: dict,
    pieces: list[PlacedPiece],
    room_ids: list[str],
    room_types: dict[str, str],
    cat: AssetCatalogue,
    cfg: PlacementConfig,
) -> tuple[list[dict], list]:
    """Furniture records of the pieces that keep every room reachable, and the surface slots
    that small objects may take (within the robot's reach)."""
    pieces, reach = _repair(skeleton, pieces, room_ids, cat, cfg)
    furniture = _furniture_records(pieces, room_ids, cat)
    return furniture, make_slots(furniture, room_types, cat, cfg, reach)


def _body(
    skeleton: dict,
    furniture: list[dict],
    targets: list[PlacedObject],
    clutter_rng: np.random.Generator,
    cat: AssetCatalogue,
    slots: list,
    cfg: PlacementConfig,
) -> dict:
    """The scene's elements: structure, furniture, the placed targets and (if configured)
    clutter on the remaining slots."""
    placed = targets + (place_clutter(clutter_rng, cat, slots, cfg) if cfg.clutter else [])
    return {**skeleton, "furniture": furniture, "objects": [object_record(p) for p in placed]}


def _first_success(
    attempt: Callable[[], tuple[dict, dict]], attempts: int, what: str
) -> tuple[dict, dict]:
    """The (body, meta) of the first `attempt()` that raises no LayoutError or PlacementError,
    out of at most `attempts`; meta records how many it took."""
    last_error: Exception | None = None
    for number in range(1, attempts + 1):
        try:
            body, meta = attempt()
        except (LayoutError, PlacementError) as err:
            last_error = err
            continue
        return body, {**meta, "attempts": number}
    raise GenerationError(f"no {what} scene after {attempts} attempts: {last_error}")


def _multi_room(
    seed: int, index: int, cfg: MultiRoomConfig, cat: AssetCatalogue
) -> tuple[dict, dict]:
    plan_rng, furniture_rng, object_rng, clutter_rng = _streams(seed, index, 4)

    def attempt() -> tuple[dict, dict]:
        plan = _multi_room_plan(plan_rng, cfg, cat)
        room_ids = _room_ids(plan.types)
        skeleton = _structure(plan, room_ids, cfg)
        pieces: list[PlacedPiece] = []
        for i, room in enumerate(plan.rooms):
            doors = [d for d in plan.doors if i in (d.a, d.b)]
            entries = cat.room_spec(plan.types[i])["furniture"]
            pieces += furnish_room(furniture_rng, cat, room, i, entries, doors, cfg)
        room_types = {room_ids[i]: plan.types[i] for i in range(len(room_ids))}
        furniture, slots = _furniture_and_slots(skeleton, pieces, room_ids, room_types, cat, cfg)
        counts = {c: cfg.instances_per_category for c in TARGET_CATEGORIES}
        drafts = target_drafts(object_rng, cat, counts)
        placed: list[PlacedObject] = place_targets(object_rng, cat, slots, drafts, cfg)
        meta = {
            "layout": plan.kind,
            "entry_room": room_ids[plan.entry],
            "extent": [_r(plan.outline.width), _r(plan.outline.height)],
        }
        return _body(skeleton, furniture, placed, clutter_rng, cat, slots, cfg), meta

    return _first_success(attempt, cfg.max_attempts, "multi-room")


# ----------------------------------------------------------------------------- single-room


def _target_counts(object_count: int) -> dict[str, int]:
    base, extra = divmod(object_count, len(TARGET_CATEGORIES))
    return {c: base + (1 if i < extra else 0) for i, c in enumerate(TARGET_CATEGORIES)}


def _single_room(
    seed: int, index: int, cfg: SingleRoomConfig, cat: AssetCatalogue
) -> tuple[dict, dict]:
    plan_rng, furniture_rng, param_rng, object_rng, clutter_rng = _streams(seed, index, 5)
    object_count = cfg.object_count
    if object_count is None:
        low, high = (int(v) // 10 for v in cfg.object_count_range)
        object_count = 10 * int(param_rng.integers(max(low, 1), high + 1))
    target = cfg.spatial_entropy
    if target is None:
        target = round(float(param_rng.uniform(*cfg.spatial_entropy_range)), 4)
    spec = cat.data["single_room"]
    room_type = spec.get("type", "living_room")

    def attempt() -> tuple[dict, dict]:
        width = round(float(plan_rng.uniform(*cfg.room_width)), 3)
        depth = round(float(plan_rng.uniform(*cfg.room_depth)), 3)
        room = Rect(0.0, 0.0, width, depth)
        plan = FloorPlan((room,), (room_type,), (), 0, room, "single-room")
        room_ids = _room_ids(plan.types)
        skeleton = _structure(plan, room_ids, cfg)
        pieces = furnish_room(furniture_rng, cat, room, 0, spec["furniture"], [], cfg)
        room_types = {room_ids[0]: room_type}
        furniture, slots = _furniture_and_slots(skeleton, pieces, room_ids, room_types, cat, cfg)
        drafts = target_drafts(object_rng, cat, _target_counts(object_count))
        grid = make_grid(0.0, 0.0, width, depth, cfg.entropy_cell)
        placed, m_cells = place_by_entropy(object_rng, slots, drafts, grid, target, cfg)
        meta = {
            "layout": plan.kind,
            "entry_room": room_ids[0],
            "extent": [width, depth],
            "object_count": object_count,
            "spatial_entropy": {
                "target": target,
                "grid": [0.0, 0.0, cfg.entropy_cell],
                "support_cells": m_cells,
            },
        }
        return _body(skeleton, furniture, placed, clutter_rng, cat, slots, cfg), meta

    return _first_success(attempt, cfg.max_attempts, "single-room")


def _entropy_record(scene: Scene, meta: dict, cfg: SingleRoomConfig) -> dict:
    """Measure the achieved spatial entropy of the (possibly settled) target objects."""
    record = dict(meta["spatial_entropy"])
    width, depth = meta["extent"]
    grid = make_grid(0.0, 0.0, width, depth, cfg.entropy_cell)
    points = [(o.box.center[0], o.box.center[1]) for o in scene.objects if o.is_target_category]
    measured = measure(points, grid, record.pop("support_cells"))
    record.pop("grid", None)
    return {"target": record["target"], **measured}


# ----------------------------------------------------------------------------- public API


def _settle(scene: Scene) -> tuple[Scene, list[str]]:
    """The scene with its objects dropped in MuJoCo (`heven.world.physics.settle`), poses
    rounded to 0.1 mm, and the objects that had to be put back."""
    result = settle(scene)
    objects = [
        o.model_copy(
            update={
                "box": o.box.model_copy(
                    update={"center": [_r(v) for v in o.box.center], "yaw": _r(o.box.yaw)}
                )
            }
        )
        for o in result.scene.objects
    ]
    issues = [f"{i.object_id}: {i.reason}" for i in result.issues]
    return result.scene.model_copy(update={"objects": objects}), issues


def _check_args(suite: str, seed: int, config: object | None) -> PlacementConfig:
    if suite not in SUITES:
        raise InputError(f"unknown suite {suite!r} (known: {', '.join(SUITES)})")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a non-negative integer (got {seed!r})")
    expected = MultiRoomConfig if suite == "multi-room" else SingleRoomConfig
    if config is None:
        return expected()
    if not isinstance(config, expected):
        raise ConfigError(
            f"suite {suite!r} takes a {expected.__name__}, not {type(config).__name__}"
        )
    return config


def generate_scene(
    suite: str, seed: int, config: PlacementConfig | None = None, index: int = 0
) -> Scene:
    """Scene number `index` of `suite` from `seed` (deterministic: same arguments, same
    scene, byte for byte). `config`: a MultiRoomConfig or SingleRoomConfig (defaults if
    None). The id is "<suite>-s<seed>-<index:04d>"; meta records how it was made.

    Raises InputError for an unknown suite or a negative seed, ConfigError for a config of
    the wrong kind, GenerationError if no valid scene came out of cfg.max_attempts tries."""
    cfg = _check_args(suite, seed, config)
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or index < 0:
        raise InputError(f"index must be a non-negative integer (got {index!r})")
    seed, index = int(seed), int(index)
    cat = catalogue()
    if suite == "multi-room":
        body, extra = _multi_room(seed, index, cfg, cat)  # type: ignore[arg-type]
    else:
        body, extra = _single_room(seed, index, cfg, cat)  # type: ignore[arg-type]
    meta = {
        "generator": "heven.world.generation",
        "generator_version": GENERATOR_VERSION,
        "suite": suite,
        "seed": seed,
        "index": index,
        "params": _config_meta(cfg),
        **extra,
    }
    scene = parse_scene({"id": f"{suite}-s{seed}-{index:04d}", "meta": meta, **body})
    issues: list[str] = []
    if cfg.settle:
        scene, issues = _settle(scene)
    meta = {**scene.meta, "settled": cfg.settle, "settle_issues": issues}
    if suite == "single-room":
        meta["spatial_entropy"] = _entropy_record(scene, meta, cfg)  # type: ignore[arg-type]
    return scene.model_copy(update={"meta": meta})


def generate_scenes(
    suite: str, count: int, seed: int, config: PlacementConfig | None = None
) -> Iterator[Scene]:
    """Scenes 0..count-1 of `suite` from `seed` (scene i from the i-th child of
    SeedSequence(seed)), made lazily as the iterator is consumed. Arguments are checked at
    once (InputError, ConfigError)."""
    _check_args(suite, seed, config)
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
        raise InputError(f"count must be a non-negative integer (got {count!r})")
    return (generate_scene(suite, seed, config, index=i) for i in range(int(count)))
