"""The asset catalogue: AI2-THOR object types and assets as HEVEN categories, sizes and priors.

Two sources (docs/assets.md says which fact comes from which):

* the `procthor` package's databases: `asset-database.json` (per AI2-THOR objectType its
  assets, each with a bounding box in AI2-THOR's y-up frame: x width, y height, z depth),
  `receptacles.json` (per receptacle type and object type, how often that object sits on that
  receptacle in AI2-THOR's artist-made scenes) and `placement-annotations.json` (per type a
  0/1/2 score for kitchens, living rooms, bedrooms and bathrooms);
* our own data file `heven/world/data/generator.toml`, which fills the gaps: names, which
  furniture we build and how, our target categories that AI2-THOR lacks (backpack, bag, hat,
  wallet, camera), room types and their furniture, attribute vocabularies.

Axes: every size here is HEVEN's (sx, sy, sz): x and y horizontal, z up. An AI2-THOR box
(x, y, z) becomes (x, z, y): width stays width, AI2-THOR's depth z becomes our y, its height
y becomes our z.

Loading is lazy: nothing is read until the first call, and `catalogue()` caches the result.

Typical use::

    from heven.world.assets import catalogue, asset_size
    cat = catalogue()
    cat.category_of("KeyChain")           # "keys"
    cat.info("shelving_unit").surfaces    # top "on" and three "in" levels
    asset_size("Laptop_1")                # (0.39, 0.29, 0.30) or so, HEVEN axes
    cat.placement_prior("laptop")         # {"desk": 0.29, "dining_table": 0.13, ...}
"""

from __future__ import annotations

import functools
import importlib.resources
import json
import re
import statistics
import tomllib
from dataclasses import dataclass, field
from typing import Any, Literal

from heven.core import TARGET_CATEGORIES, InputError

Size3 = tuple[float, float, float]
Role = Literal["furniture", "object", "structure"]

#: The AI2-THOR receptacle statistics are counts over artist-made scenes; a room score of 0 in
#: procthor's annotations ("never here") still gets this much weight, so that an object whose
#: only plausible furniture stands in an unusual room can still be placed.
ROOM_SCORE_WEIGHTS = {0: 0.05, 1: 1.0, 2: 2.0}

_ANNOTATION_COLUMNS = ("inKitchens", "inLivingRooms", "inBedrooms", "inBathrooms")


def snake_case(name: str) -> str:
    """CamelCase -> snake_case ("SideTable" -> "side_table", "TVStand" -> "tv_stand")."""
    name = re.sub(r"([A-Z]+)([A-Z][a-z])", r"\1_\2", name)
    return re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", name).lower()


@dataclass(frozen=True, slots=True)
class SurfaceSpec:
    """A surface a piece of furniture offers, relative to its size.

    `height` is the surface's height as a fraction of the furniture's height (1.0 = its top);
    `clearance` (for "in" levels) is the free height above it as a fraction of that height.
    """

    name: str
    relation: Literal["on", "in"]
    height: float
    clearance: float | None = None

    def z(self, base_z: float, furniture_height: float) -> float:
        """World height of the surface for a piece standing at `base_z`."""
        return base_z + self.height * furniture_height

    def clearance_m(self, furniture_height: float) -> float | None:
        return None if self.clearance is None else self.clearance * furniture_height


@dataclass(frozen=True, slots=True)
class CategoryInfo:
    """What HEVEN knows about one category.

    role: "furniture" (we build it), "object" (small and movable, put on furniture) or
    "structure" (part of the building, or something we do not build). shape, container and
    surfaces are set for furniture only. `size` is the median size of its assets (after the
    data file's overrides for furniture) or, without assets, the data file's size.
    `source` says where the category comes from: "procthor" or "heven" (data file only).
    """

    category: str
    role: Role
    ai2thor_types: tuple[str, ...] = ()
    shape: Literal["solid", "table", "shelf"] | None = None
    container: Literal["shelves", "drawers", "cabinet"] | None = None
    surfaces: tuple[SurfaceSpec, ...] = ()
    size: Size3 | None = None
    asset_ids: tuple[str, ...] = ()
    source: Literal["procthor", "heven"] = "procthor"
    size_overrides: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def is_target(self) -> bool:
        return self.category in TARGET_CATEGORIES


def _procthor_json(name: str) -> Any:
    path = importlib.resources.files("procthor").joinpath("databases", name)
    with path.open("r", encoding="utf-8") as handle:
        return json.load(handle)


def _generator_data() -> dict:
    path = importlib.resources.files("heven.world").joinpath("data", "generator.toml")
    with path.open("rb") as handle:
        return tomllib.load(handle)


def _thor_box_to_heven(box: dict) -> Size3:
    return (float(box["x"]), float(box["z"]), float(box["y"]))


def _round3(size: Size3) -> Size3:
    return (round(size[0], 4), round(size[1], 4), round(size[2], 4))


def _median3(sizes: list[Size3]) -> Size3:
    return tuple(float(statistics.median(s[i] for s in sizes)) for i in range(3))  # type: ignore[return-value]


class AssetCatalogue:
    """The merged catalogue. Build it with `catalogue()` (cached); all lookups are cheap."""

    def __init__(self, asset_db: dict, receptacles: dict, annotations: dict, data: dict) -> None:
        self.data = data
        names = data.get("category_names", {})
        structure = set(data.get("structure", {}).get("types", []))
        forced_objects = set(data.get("structure", {}).get("objects", []))
        furniture_specs: dict[str, dict] = data.get("furniture", {})
        thor_to_furniture = {
            spec["ai2thor"]: name for name, spec in furniture_specs.items() if "ai2thor" in spec
        }
        pickupable = annotations.get("isPickupable", {})
        on_floor = annotations.get("onFloor", {})

        self._category_of: dict[str, str] = {}
        self._asset_size: dict[str, Size3] = {}
        self._asset_category: dict[str, str] = {}
        assets_by_category: dict[str, list[str]] = {}
        types_by_category: dict[str, list[str]] = {}
        roles: dict[str, Role] = {}

        all_types = sorted(set(asset_db) | set(receptacles) | set(annotations.get("instances", {})))
        for thor_type in all_types:
            category = thor_to_furniture.get(thor_type) or names.get(thor_type)
            category = category or snake_case(thor_type)
            self._category_of[thor_type] = category
            types_by_category.setdefault(category, []).append(thor_type)
            if category in furniture_specs:
                roles[category] = "furniture"
            elif thor_type in structure:
                roles[category] = "structure"
            elif (
                thor_type in forced_objects
                or pickupable.get(thor_type)
                or on_floor.get(thor_type) is False
            ):
                roles[category] = "object"
            else:
                roles[category] = "structure"
            for asset in asset_db.get(thor_type, []):
                asset_id = asset["assetId"]
                self._asset_size[asset_id] = _thor_box_to_heven(asset["boundingBox"])
                self._asset_category[asset_id] = category
                assets_by_category.setdefault(category, []).append(asset_id)

        self._infos: dict[str, CategoryInfo] = {}
        for category in sorted(types_by_category):
            asset_ids = tuple(sorted(assets_by_category.get(category, [])))
            info = CategoryInfo(
                category=category,
                role=roles[category],
                ai2thor_types=tuple(types_by_category[category]),
                asset_ids=asset_ids,
                size=_round3(_median3([self._asset_size[a] for a in asset_ids]))
                if asset_ids
                else None,
            )
            self._infos[category] = info
        for name, spec in furniture_specs.items():
            base = self._infos.get(name)
            surfaces = tuple(
                SurfaceSpec(
                    s["name"], s.get("relation", "on"), float(s["height"]), s.get("clearance")
                )
                for s in spec.get("surfaces", [])
            )
            overrides = {k: spec[k] for k in ("height", "depth", "width") if k in spec}
            asset_ids = base.asset_ids if base else ()
            info = CategoryInfo(
                category=name,
                role="furniture",
                ai2thor_types=base.ai2thor_types if base else (),
                shape=spec.get("shape", "solid"),
                container=spec.get("container"),
                surfaces=surfaces,
                asset_ids=asset_ids,
                source="procthor" if asset_ids else "heven",
                size_overrides=overrides,
            )
            if asset_ids:
                size = _round3(
                    _median3([self._adjust(info, self._asset_size[a]) for a in asset_ids])
                )
            else:
                size = tuple(float(v) for v in spec["size"])
            self._infos[name] = _replace(info, size=size)
        for name, spec in data.get("objects", {}).items():
            self._infos[name] = CategoryInfo(
                category=name,
                role="object",
                size=tuple(float(v) for v in spec["size"]),  # type: ignore[arg-type]
                source="heven",
            )

        # Placement counts: (receptacle category, object category) -> count.
        counts: dict[str, dict[str, float]] = {}
        for rec_type, objs in receptacles.items():
            rec = self._category_of.get(rec_type, snake_case(rec_type))
            for obj_type, entry in objs.items():
                obj = self._category_of.get(obj_type, snake_case(obj_type))
                row = counts.setdefault(obj, {})
                row[rec] = row.get(rec, 0.0) + float(entry["count"])
        for name, spec in furniture_specs.items():
            # pieces of ours with no statistics borrow those of an AI2-THOR type
            donor_type = spec.get("prior_as")
            if donor_type:
                donor = self._category_of.get(donor_type, snake_case(donor_type))
                for row in counts.values():
                    if donor in row:
                        row[name] = row.get(name, 0.0) + row[donor]
        for obj, extra in data.get("prior_extra", {}).items():
            row = counts.setdefault(obj, {})
            for rec, count in extra.items():
                row[rec] = row.get(rec, 0.0) + float(count)
        for obj, spec in data.get("objects", {}).items():
            counts[obj] = {rec: float(c) for rec, c in spec.get("receptacles", {}).items()}
        self._counts = counts

        # Room affinity: object category -> room type -> weight.
        rooms = data.get("rooms", {})
        affinity: dict[str, dict[str, float]] = {}
        for thor_type, category in self._category_of.items():
            row = affinity.setdefault(category, {})
            for room_type, spec in rooms.items():
                column = annotations.get(spec.get("annotation", ""), {})
                score = column.get(thor_type)
                weight = ROOM_SCORE_WEIGHTS.get(int(score), 1.0) if score is not None else 1.0
                row[room_type] = max(row.get(room_type, 0.0), weight)
        for obj, spec in data.get("objects", {}).items():
            affinity[obj] = {
                room: ROOM_SCORE_WEIGHTS.get(int(spec.get("rooms", {}).get(room, 1)), 1.0)
                for room in rooms
            }
        self._affinity = affinity

    # -- categories -------------------------------------------------------------------

    def category_of(self, ai2thor_type: str) -> str:
        """HEVEN category of an AI2-THOR objectType (unknown types: their snake_case name)."""
        return self._category_of.get(ai2thor_type) or snake_case(ai2thor_type)

    def info(self, category: str) -> CategoryInfo:
        """What we know about `category`; InputError if it is unknown."""
        try:
            return self._infos[category]
        except KeyError:
            raise InputError(f"unknown asset category {category!r}") from None

    def has(self, category: str) -> bool:
        return category in self._infos

    def categories(self, role: Role | None = None) -> tuple[str, ...]:
        """All categories (sorted), or those of one role."""
        return tuple(c for c, i in sorted(self._infos.items()) if role is None or i.role == role)

    def role_of_type(self, ai2thor_type: str) -> Role:
        """Role of an AI2-THOR type; types nobody knows are "structure" (we do not build them)."""
        category = self._category_of.get(ai2thor_type)
        return self._infos[category].role if category in self._infos else "structure"

    # -- sizes ------------------------------------------------------------------------

    def asset_size(self, asset_id: str) -> Size3 | None:
        """Size (sx, sy, sz) of an AI2-THOR asset in HEVEN axes, metres; None if unknown."""
        return self._asset_size.get(asset_id)

    def asset_category(self, asset_id: str) -> str | None:
        return self._asset_category.get(asset_id)

    def median_size(self, category: str) -> Size3:
        """Median size of the category's assets (furniture: after our overrides)."""
        size = self.info(category).size
        if size is None:
            raise InputError(f"no size known for category {category!r}")
        return size

    def furniture_size(self, category: str, asset_id: str | None = None) -> Size3:
        """Size to build a piece of furniture with: the asset's (or the median) with the data
        file's width/depth/height rules applied (a number replaces, a [low, high] clamps)."""
        info = self.info(category)
        if asset_id is None or asset_id not in self._asset_size:
            return self.median_size(category)
        return self._adjust(info, self._asset_size[asset_id])

    @staticmethod
    def _adjust(info: CategoryInfo, size: Size3) -> Size3:
        sx, sy, sz = size
        # AI2-THOR boxes of wall-standing pieces are sometimes deeper than wide (a bed's
        # length is its depth); the front is always the +y side, so keep them as they are.
        over = info.size_overrides
        sx = _override(sx, over.get("width"))
        sy = _override(sy, over.get("depth"))
        sz = _override(sz, over.get("height"))
        return (round(sx, 4), round(sy, 4), round(sz, 4))

    # -- priors -----------------------------------------------------------------------

    def placement_counts(self, obj_category: str) -> dict[str, float]:
        """Raw counts of `obj_category` per receptacle category (procthor + data file)."""
        return dict(self._counts.get(obj_category, {}))

    def placement_prior(
        self, obj_category: str, receptacles: tuple[str, ...] | list[str] | None = None
    ) -> dict[str, float]:
        """P(receptacle category | object category), optionally restricted to `receptacles`
        (e.g. the furniture we build), normalized to sum 1. Computed from the counts: for
        procthor categories count(rec, obj) / sum over rec of count(rec, obj), which is Bayes'
        rule on receptacles.json's per-receptacle p. Empty if nothing is known."""
        row = self._counts.get(obj_category, {})
        if receptacles is not None:
            allowed = set(receptacles)
            row = {r: c for r, c in row.items() if r in allowed}
        total = sum(row.values())
        if total <= 0:
            return {}
        return {r: c / total for r, c in sorted(row.items()) if c > 0}

    def objects_given_receptacle(
        self, rec_category: str, objects: tuple[str, ...] | list[str] | None = None
    ) -> dict[str, float]:
        """P(object category | receptacle category) from the same counts, optionally
        restricted to `objects`, normalized to sum 1."""
        allowed = set(objects) if objects is not None else None
        row = {
            obj: recs[rec_category]
            for obj, recs in self._counts.items()
            if rec_category in recs and (allowed is None or obj in allowed)
        }
        total = sum(row.values())
        if total <= 0:
            return {}
        return {o: c / total for o, c in sorted(row.items()) if c > 0}

    def room_affinity(self, obj_category: str, room_type: str) -> float:
        """How typical `obj_category` is in a room of `room_type` (0.05 never ... 2 typical);
        1.0 when nothing is known."""
        return self._affinity.get(obj_category, {}).get(room_type, 1.0)

    # -- data file --------------------------------------------------------------------

    def room_spec(self, room_type: str) -> dict:
        try:
            return self.data["rooms"][room_type]
        except KeyError:
            raise InputError(f"no furniture list for room type {room_type!r}") from None

    def attribute_vocabulary(self, category: str) -> dict[str, list[str]]:
        try:
            return self.data["attributes"][category]
        except KeyError:
            raise InputError(f"no attribute vocabulary for category {category!r}") from None


def _override(value: float, rule: Any) -> float:
    """A number replaces `value`; a [low, high] pair clamps it; None keeps it."""
    if rule is None:
        return value
    if isinstance(rule, list | tuple):
        return min(max(value, float(rule[0])), float(rule[1]))
    return float(rule)


def _replace(info: CategoryInfo, **changes: Any) -> CategoryInfo:
    import dataclasses

    return dataclasses.replace(info, **changes)


@functools.lru_cache(maxsize=1)
def catalogue() -> AssetCatalogue:
    """The catalogue, loaded on first use and cached."""
    return AssetCatalogue(
        asset_db=_procthor_json("asset-database.json"),
        receptacles=_procthor_json("receptacles.json"),
        annotations=_procthor_json("placement-annotations.json"),
        data=_generator_data(),
    )


def asset_size(asset_id: str) -> Size3 | None:
    """Size (sx, sy, sz) in HEVEN axes of an AI2-THOR asset, metres; None if unknown."""
    return catalogue().asset_size(asset_id)


def category_of(ai2thor_type: str) -> str:
    """HEVEN category of an AI2-THOR objectType."""
    return catalogue().category_of(ai2thor_type)


def placement_prior(obj_category: str) -> dict[str, float]:
    """P(receptacle category | object category) over every receptacle we know."""
    return catalogue().placement_prior(obj_category)
