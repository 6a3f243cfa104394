"""Small objects: the target instances (with their attributes) and clutter, put on furniture.

An object rests on a surface: the bottom of its box is at the surface's height, its (turned)
footprint lies inside the surface's footprint shrunk by `surface_margin` (an "in" level of a
shelf by a further `_INSIDE_MARGIN` for its side boards), it fits under an "in" level's
clearance, and its footprint keeps `object_gap` from every other object on that surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from heven.core import TARGET_CATEGORIES, HevenError
from heven.world.assets import AssetCatalogue
from heven.world.generation.config import PlacementConfig

_INSIDE_MARGIN = 0.03
_TRIES = 30
#: spacing of the candidate centres on a surface for objects that must be within reach
_LATTICE = 0.05


class PlacementError(HevenError):
    """Not every target instance could be placed (the generator retries with a new layout)."""


@dataclass(frozen=True)
class ReachMap:
    """Horizontal distance (m) from each grid cell to the nearest cell where the robot's
    centre can stand and from which it can drive everywhere (the main free component).
    Cells are (row, col) = (y, x) from `origin`, `resolution` m wide."""

    origin: tuple[float, float]
    resolution: float
    distance: np.ndarray

    def distances(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """`distance_at` for arrays of points (inf outside the grid)."""
        cols = np.floor((np.asarray(xs) - self.origin[0]) / self.resolution).astype(int)
        rows = np.floor((np.asarray(ys) - self.origin[1]) / self.resolution).astype(int)
        h, w = self.distance.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        out = np.full(rows.shape, np.inf)
        out[inside] = self.distance[rows[inside], cols[inside]]
        return out

    def distance_at(self, x: float, y: float) -> float:
        col = math.floor((x - self.origin[0]) / self.resolution)
        row = math.floor((y - self.origin[1]) / self.resolution)
        rows, cols = self.distance.shape
        if not (0 <= row < rows and 0 <= col < cols):
            return math.inf
        return float(self.distance[row, col])


@dataclass
class Slot:
    """A surface that objects can go on: furniture, surface name, relation, world height,
    free height above (None: unlimited), usable footprint, the furniture's yaw, room."""

    furniture: str
    category: str
    room: str
    room_type: str
    name: str
    relation: str
    z: float
    clearance: float | None
    polygon: shapely.Polygon
    yaw: float
    placed: list[shapely.Polygon] = field(default_factory=list)
    reach: ReachMap | None = None
    _dims: tuple[float, float] | None = field(default=None, repr=False)
    _near: dict[float, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def area(self) -> float:
        return float(self.polygon.area)

    @property
    def dims(self) -> tuple[float, float]:
        """(shorter, longer) side of the surface's bounding box."""
        if self._dims is None:
            minx, miny, maxx, maxy = self.polygon.bounds
            self._dims = tuple(sorted((maxx - minx, maxy - miny)))  # type: ignore[assignment]
        return self._dims  # type: ignore[return-value]

    def near_points(self, reach: float) -> np.ndarray:
        """Centres (K, 2) of the `_LATTICE` m lattice cells of the surface that lie within
        `reach` of the robot's reachable free space (all of them without a reach map)."""
        if reach not in self._near:
            minx, miny, maxx, maxy = self.polygon.bounds
            xs = np.arange(minx + _LATTICE / 2, maxx, _LATTICE)
            ys = np.arange(miny + _LATTICE / 2, maxy, _LATTICE)
            gx, gy = (a.ravel() for a in np.meshgrid(xs, ys))
            keep = shapely.contains_xy(self.polygon, gx, gy)
            if self.reach is not None and keep.any():
                keep &= self.reach.distances(gx, gy) <= reach
            self._near[reach] = np.stack([gx[keep], gy[keep]], axis=1)
        return self._near[reach]


@dataclass(frozen=True)
class ObjectDraft:
    """An object waiting to be placed: category, attributes, asset and size (HEVEN axes)."""

    id: str
    category: str
    attributes: dict
    asset: str | None
    size: tuple[float, float, float]


@dataclass(frozen=True)
class PlacedObject:
    draft: ObjectDraft
    slot: Slot
    center: tuple[float, float, float]
    yaw: float


def _corners(cx: float, cy: float, sx: float, sy: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = sx / 2.0, sy / 2.0
    local = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)])
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def rotated_rect(cx: float, cy: float, sx: float, sy: float, yaw: float) -> shapely.Polygon:
    """The footprint of a box of size (sx, sy) centred at (cx, cy) and turned by `yaw`."""
    return shapely.Polygon(_corners(cx, cy, sx, sy, yaw))


def _fits_height(slot: Slot, size: tuple) -> bool:
    return slot.clearance is None or size[2] <= slot.clearance - 0.02


def _fits_area(slot: Slot, size: tuple) -> bool:
    short, long_ = slot.dims
    a, b = sorted(size[:2])
    return a <= short and b <= long_


def try_place(
    rng: np.random.Generator,
    slot: Slot,
    draft: ObjectDraft,
    cfg: PlacementConfig,
    region: shapely.Polygon | None = None,
    reach: float | None = None,
) -> PlacedObject | None:
    """Find a pose for `draft` on `slot` (its centre inside `region` if given, and within
    `reach` metres of the robot's reachable free space if given and the slot has a reach
    map), or None."""
    size = draft.size
    if not _fits_height(slot, size) or not _fits_area(slot, size):
        return None
    candidates = None
    if reach is not None and slot.reach is not None:
        # centres only where the robot can reach them: lattice cells, jittered
        candidates = slot.near_points(reach)
        if region is not None and len(candidates):
            candidates = candidates[shapely.contains_xy(region, candidates[:, 0], candidates[:, 1])]
        if len(candidates) == 0:
            return None
    else:
        area = slot.polygon if region is None else slot.polygon.intersection(region)
        if area.is_empty:
            return None
        minx, miny, maxx, maxy = area.bounds
    for _ in range(_TRIES):
        yaw = slot.yaw + float(rng.integers(0, 4)) * math.pi / 2.0 + float(rng.uniform(-0.3, 0.3))
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        if candidates is not None:
            px, py = candidates[int(rng.integers(0, len(candidates)))]
            cx = float(px + rng.uniform(-_LATTICE / 2, _LATTICE / 2))
            cy = float(py + rng.uniform(-_LATTICE / 2, _LATTICE / 2))
        else:
            cx = float(rng.uniform(minx, maxx))
            cy = float(rng.uniform(miny, maxy))
        cx, cy, yaw = round(cx, 4), round(cy, 4), round(yaw, 4)
        if region is not None and not shapely.contains_xy(region, cx, cy):
            continue
        if reach is not None and slot.reach is not None and slot.reach.distance_at(cx, cy) > reach:
            continue
        corners = _corners(cx, cy, size[0], size[1], yaw)
        # slots are rectangles (convex): the footprint is inside when its corners are
        if not shapely.contains_xy(slot.polygon, corners[:, 0], corners[:, 1]).all():
            continue
        poly = shapely.Polygon(corners)
        if slot.placed and shapely.distance(poly, slot.placed).min() < cfg.object_gap:
            continue
        slot.placed.append(poly)
        cz = round(slot.z + size[2] / 2.0, 4)
        return PlacedObject(draft, slot, (cx, cy, cz), yaw)
    return None


def make_slots(
    furniture: list[dict],
    room_types: dict[str, str],
    cat: AssetCatalogue,
    cfg: PlacementConfig,
    reach: ReachMap | None = None,
) -> list[Slot]:
    """Slots for every surface of the scene's furniture (dicts as in the scene file)."""
    slots = []
    for f in furniture:
        box = f["box"]
        (cx, cy, _), (sx, sy, _), yaw = box["center"], box["size"], box["yaw"]
        for s in f["surfaces"]:
            margin = cfg.surface_margin + (_INSIDE_MARGIN if s["relation"] == "in" else 0.0)
            if sx <= 2 * margin or sy <= 2 * margin:
                continue
            poly = rotated_rect(cx, cy, sx - 2 * margin, sy - 2 * margin, yaw)
            shapely.prepare(poly)
            slots.append(
                Slot(
                    furniture=f["id"],
                    category=f["category"],
                    room=f["room"],
                    room_type=room_types[f["room"]],
                    name=s["name"],
                    relation=s["relation"],
                    z=s["z"],
                    clearance=s.get("clearance"),
                    polygon=poly,
                    yaw=yaw,
                    reach=reach,
                )
            )
    return slots


def target_drafts(
    rng: np.random.Generator, cat: AssetCatalogue, counts: dict[str, int]
) -> list[ObjectDraft]:
    """The target instances: `counts[category]` each, in TARGET_CATEGORIES order, with
    distinct colours (and so distinct attribute sets) within a category and, where the
    category has enough assets, distinct assets."""
    drafts = []
    for category in TARGET_CATEGORIES:
        n = counts.get(category, 0)
        if n <= 0:
            continue
        vocab = cat.attribute_vocabulary(category)
        colors = list(vocab["color"])
        materials, details = list(vocab["material"]), list(vocab["detail"])
        combos = _distinct_attributes(rng, colors, materials, details, n)
        info = cat.info(category)
        assets: list[str | None]
        if info.asset_ids:
            replace = len(info.asset_ids) < n
            assets = [str(a) for a in rng.choice(info.asset_ids, size=n, replace=replace)]
        else:
            assets = [None] * n
        for i in range(n):
            asset = assets[i]
            size = cat.asset_size(asset) if asset else None
            size = tuple(round(v, 4) for v in (size or cat.median_size(category)))
            color, material, detail = combos[i]
            drafts.append(
                ObjectDraft(
                    id=f"{category}_{i}",
                    category=category,
                    attributes={"color": color, "material": material, "detail": detail},
                    asset=asset,
                    size=size,  # type: ignore[arg-type]
                )
            )
    return drafts


def _distinct_attributes(
    rng: np.random.Generator, colors: list, materials: list, details: list, n: int
) -> list[tuple[str, str, str]]:
    """`n` distinct (colour, material, detail) sets; colours are all different while the
    vocabulary has enough of them, then they repeat with a different material or detail."""
    order = [str(c) for c in rng.permutation(colors)]
    out: list[tuple[str, str, str]] = []
    seen = set()
    i = 0
    while len(out) < n:
        color = order[i % len(order)]
        for _ in range(100):
            combo = (color, str(rng.choice(materials)), str(rng.choice(details)))
            if combo not in seen:
                break
        else:  # pragma: no cover - the vocabularies have 60+ sets each
            raise PlacementError(f"attribute vocabulary too small for {n} instances")
        seen.add(combo)
        out.append(combo)
        i += 1
    return out


def place_targets(
    rng: np.random.Generator,
    cat: AssetCatalogue,
    slots: list[Slot],
    drafts: list[ObjectDraft],
    cfg: PlacementConfig,
) -> list[PlacedObject]:
    """Each draft on a slot drawn with weight P(furniture category | object category) x room
    affinity x a share of the furniture's surfaces, halved for every instance of the same
    category already on that piece (distractors spread out); if no such surface takes it,
    any surface it fits on. Raises PlacementError if an instance fits nowhere."""
    furniture_slots: dict[str, int] = {}
    for s in slots:
        furniture_slots[s.furniture] = furniture_slots.get(s.furniture, 0) + 1
    on_furniture: dict[tuple[str, str], int] = {}
    placed = []
    for draft in drafts:
        prior = cat.placement_prior(draft.category)
        weights = np.array(
            [
                prior.get(s.category, 0.0)
                * cat.room_affinity(draft.category, s.room_type)
                / furniture_slots[s.furniture]
                * 0.5 ** on_furniture.get((s.furniture, draft.category), 0)
                if _fits_height(s, draft.size) and _fits_area(s, draft.size)
                else 0.0
                for s in slots
            ]
        )
        fits = np.array(
            [
                1.0 if _fits_height(s, draft.size) and _fits_area(s, draft.size) else 0.0
                for s in slots
            ]
        )
        result = None
        # the plausible surfaces first; if none takes it, the other surfaces it fits on
        for stage in (weights, np.where(weights > 0, 0.0, fits)):
            tried = stage.copy()
            while result is None and tried.sum() > 0:
                k = int(rng.choice(len(slots), p=tried / tried.sum()))
                result = try_place(rng, slots[k], draft, cfg, reach=cfg.target_reach)
                if result is None:
                    tried[k] = 0.0
            if result is not None:
                break
        if result is None:
            raise PlacementError(f"no room for {draft.id} on any surface")
        key = (result.slot.furniture, draft.category)
        on_furniture[key] = on_furniture.get(key, 0) + 1
        placed.append(result)
    return placed


def place_clutter(
    rng: np.random.Generator,
    cat: AssetCatalogue,
    slots: list[Slot],
    cfg: PlacementConfig,
) -> list[PlacedObject]:
    """Per slot, Poisson(density x area) items (at most the data file's max_per_surface),
    each of a category drawn from P(object | receptacle) x room affinity over the clutter list;
    an item that does not fit is left out."""
    spec = cat.data.get("clutter", {})
    names = [c for c in spec.get("categories", []) if cat.has(c) and c not in TARGET_CATEGORIES]
    density = cfg.clutter_density if cfg.clutter_density is not None else spec.get("density", 2.0)
    cap = int(spec.get("max_per_surface", 4))
    counter: dict[str, int] = {}
    placed = []
    for slot in slots:
        probs = cat.objects_given_receptacle(slot.category, names)
        if not probs:
            continue
        keys = sorted(probs)
        w = np.array([probs[k] * cat.room_affinity(k, slot.room_type) for k in keys])
        if w.sum() <= 0:
            continue
        n = min(int(rng.poisson(density * slot.area)), cap)
        for _ in range(n):
            category = keys[int(rng.choice(len(keys), p=w / w.sum()))]
            info = cat.info(category)
            asset = str(rng.choice(info.asset_ids)) if info.asset_ids else None
            size = cat.asset_size(asset) if asset else info.size
            if size is None:
                continue
            index = counter.get(category, 0)
            draft = ObjectDraft(
                id=f"{category}_{index}",
                category=category,
                attributes={},
                asset=asset,
                size=tuple(round(v, 4) for v in size),  # type: ignore[arg-type]
            )
            result = try_place(rng, slot, draft, cfg)
            if result is not None:
                counter[category] = index + 1
                placed.append(result)
    return placed


def object_record(p: PlacedObject) -> dict:
    """The scene-file dict of a placed object."""
    return {
        "id": p.draft.id,
        "category": p.draft.category,
        "attributes": dict(p.draft.attributes),
        "box": {"center": list(p.center), "size": list(p.draft.size), "yaw": p.yaw},
        "support": {
            "furniture": p.slot.furniture,
            "relation": p.slot.relation,
            "surface": p.slot.name,
        },
        "room": p.slot.room,
        "asset": p.draft.asset,
    }
