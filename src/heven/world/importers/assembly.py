"""AI2-THOR objects, already in HEVEN's frame, assembled into furniture and supported objects.

Both importers (ProcTHOR houses and AI2-THOR scene metadata) reduce their input to `ThorItem`s
(id, HEVEN category, upright box, the receptacles it rests on) and hand them to
`assemble_scene`, which decides by the asset catalogue's role what each becomes:

- "furniture": a piece of furniture with the catalogue's shape, container and surfaces. A solid
  piece without a container (sofa, armchair, bed) is built up to its seat as the generator
  builds it, so its height follows the catalogue's height override.
- "structure" that holds things (AI2-THOR's drawers, cabinets and shelf boards are separate
  objects): merged into the catalogue furniture that encloses it, else made a piece of
  furniture of its own. Other structure standing on the floor (chairs, bins, lamps) becomes a
  plain solid obstacle; the rest (walls, windows, paintings, switches) is skipped.
- "object": a small object seated on the furniture that holds it (through stacked objects, if
  it rests on a plate), on the floor, or skipped when nothing holds it. HEVEN models no object
  on another: a stacked object that would end up inside the one under it is skipped.

A catalogue piece keeps the catalogue's "on" surfaces (its top, a seat); its "in" levels (shelf
boards, drawer floors) are where the house puts things, not the catalogue's generic fractions,
so that the MuJoCo shelves get their boards where the objects are.

Seating: an object's box bottom within `snap_tolerance` of one of its furniture's surfaces is
moved onto it ("snapped"); an object resting where the catalogue knows no surface gets a
surface added there ("in" for containers, "on" otherwise); one resting above every surface,
e.g. on a plate or on a seat cut down to its catalogue height, is lowered onto the highest one.
An added surface is "in" when the furniture contains things and the object fits under its top.
Everything but an exact fit is recorded in the ImportReport.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import shapely
from shapely.geometry.polygon import orient

from heven.core import Box3D
from heven.world.assets import AssetCatalogue
from heven.world.importers.report import ImportReport
from heven.world.scene import (
    BoxSpec,
    Door,
    Furniture,
    Room,
    Scene,
    SmallObject,
    Support,
    Surface,
    Wall,
)


@dataclass(frozen=True)
class ImportConfig:
    """Tolerances and choices of the ProcTHOR/AI2-THOR importers (metres, degrees).

    snap_tolerance: an object's box bottom this close to a surface is moved onto it.
    floor_tolerance: a box bottom this close to z = 0 stands on the floor.
    snap_report_min: snaps smaller than this are float noise and not reported.
    tilt_tolerance_deg: an object tipped further off upright than this is reported (its box
        stays upright; ProcTHOR boxes come from the upright asset).
    wall_thickness: thickness given to imported walls (ProcTHOR's walls are planes).
    min_wall_length: wall pieces shorter than this, left between door gaps, are dropped.
    part_containers: how AI2-THOR's receptacle parts that are not catalogue furniture contain
        things when they become furniture of their own (by HEVEN category).
    building_categories: categories that are part of the building and never obstacles.
    """

    snap_tolerance: float = 0.05
    floor_tolerance: float = 0.05
    snap_report_min: float = 0.001
    tilt_tolerance_deg: float = 10.0
    wall_thickness: float = 0.1
    min_wall_length: float = 0.05
    part_containers: tuple[tuple[str, str], ...] = (
        ("drawer", "drawers"),
        ("cabinet", "cabinet"),
        ("shelf", "shelves"),
    )
    building_categories: tuple[str, ...] = (
        "floor",
        "wall",
        "window",
        "doorway",
        "doorframe",
        "ceiling",
    )


@dataclass(frozen=True)
class ThorItem:
    """One AI2-THOR object in HEVEN's frame.

    category: its HEVEN category (heven.world.assets). box: its upright box. parents: ids of
    the receptacles it rests on or in, nearest first (ProcTHOR: its parent in `children`;
    AI2-THOR metadata: `parentReceptacles`). tilt_deg: how far it is tipped off upright.
    """

    id: str
    category: str
    box: Box3D
    asset: str | None = None
    parents: tuple[str, ...] = ()
    tilt_deg: float = 0.0


@dataclass
class _Draft:
    """A piece of furniture while objects are seated on it; surfaces grow as needed."""

    id: str
    category: str
    box: Box3D
    shape: str = "solid"
    container: str | None = None
    surfaces: list[Surface] = field(default_factory=list)
    asset: str | None = None

    def covers(self, xy: Sequence[float]) -> bool:
        return bool(self.box.contains_xy([xy])[0])

    def add_level(self, z: float, relation: str) -> Surface:
        count = sum(1 for s in self.surfaces if s.name.startswith("level_"))
        surface = Surface(name=f"level_{count + 1}", z=round(z, 5), relation=relation)
        self.surfaces.append(surface)
        return surface

    def build(self, room: str | None) -> Furniture:
        return Furniture(
            id=self.id,
            category=self.category,
            room=room,
            box=_spec(self.box),
            shape=self.shape,
            container=self.container,
            surfaces=_with_clearances(self.surfaces, self.box.top_z),
            asset=self.asset,
        )


class _Placement(NamedTuple):
    """Where an object goes (surface None: it is skipped) and the issue to report, if any."""

    surface: Surface | None
    box: Box3D | None
    kind: str | None
    reason: str


@dataclass(frozen=True)
class SceneParts:
    """The structural part of an imported scene: rooms, walls and doors."""

    rooms: list[Room]
    walls: list[Wall]
    doors: list[Door]


def assemble_scene(
    scene_id: str,
    meta: dict,
    parts: SceneParts,
    items: Iterable[ThorItem],
    catalogue: AssetCatalogue,
    report: ImportReport,
    config: ImportConfig,
    floor_ids: frozenset[str] = frozenset(),
) -> Scene:
    """Build the scene from its structure and items, recording every change in `report`."""
    assembler = _Assembler(list(items), catalogue, report, config, floor_ids)
    furniture, objects = assembler.run()
    rooms = [(room.id, shapely.Polygon(room.polygon)) for room in parts.rooms]
    report.furniture, report.objects = len(furniture), len(objects)
    return Scene(
        id=scene_id,
        meta=meta,
        rooms=parts.rooms,
        walls=parts.walls,
        doors=parts.doors,
        furniture=[d.build(_room_at(d.box.center, rooms)) for d in furniture],
        objects=[o.model_copy(update={"room": _room_at(o.box.center, rooms)}) for o in objects],
    )


def room_polygon(points: Sequence[Sequence[float]]) -> list[list[float]]:
    """A floor outline as HEVEN stores it: counter-clockwise, not closed, (N, 2) metres."""
    ring = orient(shapely.Polygon(points), sign=1.0).exterior.coords[:-1]
    return [[round(x, 4), round(y, 4)] for x, y in ring]


class _Assembler:
    def __init__(
        self,
        items: list[ThorItem],
        catalogue: AssetCatalogue,
        report: ImportReport,
        config: ImportConfig,
        floor_ids: frozenset[str],
    ) -> None:
        self.catalogue, self.report, self.config = catalogue, report, config
        self.items: dict[str, ThorItem] = {}
        for item in items:
            if item.id in self.items:
                report.add("skipped", item.id, "a second element with the same id")
            else:
                self.items[item.id] = item
        self.floor_ids = floor_ids
        self.hosts = {parent for item in items for parent in item.parents}
        self.drafts: dict[str, _Draft] = {}
        self.alias: dict[str, str] = {}  # receptacle part id -> furniture id holding it
        self.part_containers = dict(config.part_containers)

    def role(self, item: ThorItem) -> str:
        if not self.catalogue.has(item.category):
            return "structure"
        return self.catalogue.info(item.category).role

    def run(self) -> tuple[list[_Draft], list[SmallObject]]:
        parts = []
        for item in self.items.values():
            role = self.role(item)
            if role == "furniture":
                self.drafts[item.id] = self._catalogue_furniture(item)
            elif role == "structure":
                if item.category in self.config.building_categories:
                    self.report.add("skipped", item.id, f"{item.category}: part of the building")
                elif item.id in self.hosts or item.category in self.part_containers:
                    parts.append(item)
                elif item.box.bottom_z <= self.config.floor_tolerance:
                    self.drafts[item.id] = self._obstacle(item)
                else:
                    reason = f"{item.category}: not built (fixed above the floor, holds nothing)"
                    self.report.add("skipped", item.id, reason)
        catalogue_pieces = [
            self.drafts[i.id] for i in self.items.values() if self.role(i) == "furniture"
        ]
        for item in parts:
            self._place_part(item, catalogue_pieces)
        objects = []
        for item in self.items.values():
            if self.role(item) == "object":
                seated = self._seat(item)
                if seated is not None:
                    objects.append(seated)
        return list(self.drafts.values()), objects

    # -- furniture ----------------------------------------------------------------------

    def _catalogue_furniture(self, item: ThorItem) -> _Draft:
        info = self.catalogue.info(item.category)
        box = item.box
        cut = info.size_overrides.get("height")
        if info.shape == "solid" and info.container is None and cut and cut < box.size[2]:
            box = _with_height(box, float(cut))
            self.report.add(
                "approximated",
                item.id,
                f"{item.category} built up to its seat: height {item.box.size[2]:.2f} m "
                f"cut to the catalogue's {cut:.2f} m",
            )
        height = box.size[2]
        # The catalogue's inner levels are generic fractions; an imported piece's come from
        # where the house puts things (see _surface_for).
        surfaces = [
            Surface(name=s.name, z=round(s.z(box.bottom_z, height), 5), relation=s.relation)
            for s in info.surfaces
            if s.relation == "on"
        ]
        return _Draft(
            item.id, item.category, box, info.shape or "solid", info.container, surfaces, item.asset
        )

    def _obstacle(self, item: ThorItem) -> _Draft:
        reason = f"{item.category}: not catalogue furniture, built as a plain solid obstacle"
        self.report.add("approximated", item.id, reason)
        top = Surface(name="top", z=round(item.box.top_z, 5), relation="on")
        return _Draft(item.id, item.category, item.box, surfaces=[top], asset=item.asset)

    def _place_part(self, item: ThorItem, pieces: list[_Draft]) -> None:
        """A receptacle part: merged into the catalogue furniture around it, else furniture."""
        center = item.box.center
        tol = self.config.snap_tolerance
        for piece in pieces:
            inside_z = piece.box.bottom_z - tol <= center[2] <= piece.box.top_z + tol
            if inside_z and piece.covers(center[:2]):
                self.alias[item.id] = piece.id
                reason = f"{item.category}: a part of {piece.id}, merged into it"
                self.report.add("skipped", item.id, reason)
                return
        container = self.part_containers.get(item.category)
        surfaces = [] if container else [Surface(name="top", z=round(item.box.top_z, 5))]
        self.drafts[item.id] = _Draft(
            item.id, item.category, item.box, container=container, surfaces=surfaces
        )
        reason = (
            f"{item.category}: a receptacle part outside any catalogue furniture, "
            "built as furniture of its own"
        )
        self.report.add("approximated", item.id, reason)

    # -- objects ------------------------------------------------------------------------

    def _holder(self, item: ThorItem) -> tuple[_Draft | None, str | None, bool]:
        """(furniture, stacked-on object id, rests on the floor) from the item's parents,
        following stacked objects down to the furniture under them."""
        seen = {item.id}
        stacked_on = None
        queue = list(item.parents)
        while queue:
            parent = queue.pop(0)
            if parent in seen:
                continue
            seen.add(parent)
            furniture_id = self.alias.get(parent, parent)
            if furniture_id in self.drafts:
                return self.drafts[furniture_id], stacked_on, False
            if parent in self.floor_ids:
                return None, stacked_on, True
            below = self.items.get(parent)
            if below is not None and self.role(below) == "object":
                stacked_on = stacked_on or parent
                queue.extend(below.parents)
        return None, stacked_on, False

    def _seat(self, item: ThorItem) -> SmallObject | None:
        cfg = self.config
        if item.tilt_deg > cfg.tilt_tolerance_deg:
            reason = f"tipped {item.tilt_deg:.0f} deg off upright: an upright box around it"
            self.report.add("approximated", item.id, reason)
        holder, stacked_on, on_floor = self._holder(item)
        if holder is None and not on_floor:
            holder = self._holder_by_geometry(item)
            if holder is not None:
                how = "its parents were not imported" if item.parents else "no parent given"
                self.report.add("approximated", item.id, f"{how}; rests on {holder.id}")
        if holder is None:
            return self._on_floor(item, stacked_on, on_floor)
        placed = self._surface_for(item, holder, stacked_on)
        below = self.items[stacked_on].box if stacked_on is not None else None
        if placed.surface is not None and below is not None and _boxes_overlap(placed.box, below):
            reason = (
                f"rests on {stacked_on}; seated on {holder.id} it would be inside it "
                "(objects on objects are not modelled)"
            )
            placed = _Placement(None, None, "skipped", reason)
        if placed.kind is not None:
            self.report.add(placed.kind, item.id, placed.reason)
        if placed.surface is None:
            return None
        surface = placed.surface
        support = Support(furniture=holder.id, relation=surface.relation, surface=surface.name)
        return self._object(item, placed.box, support)

    def _holder_by_geometry(self, item: ThorItem) -> _Draft | None:
        bottom, tol = item.box.bottom_z, self.config.snap_tolerance
        for draft in self.drafts.values():
            if draft.covers(item.box.center[:2]) and any(
                abs(s.z - bottom) <= tol for s in draft.surfaces
            ):
                return draft
        return None

    def _on_floor(
        self, item: ThorItem, stacked_on: str | None, on_floor: bool
    ) -> SmallObject | None:
        bottom = item.box.bottom_z
        if bottom <= self.config.floor_tolerance:
            if abs(bottom) > self.config.snap_report_min:
                self.report.add("snapped", item.id, f"bottom moved {-bottom:+.3f} m onto the floor")
        elif stacked_on is not None and on_floor:
            reason = f"rested on {stacked_on}; lowered {bottom:.3f} m onto the floor"
            self.report.add("approximated", item.id, reason)
        else:
            if on_floor:
                why = "its parent is the floor"
            elif item.parents:
                why = f"its parents ({', '.join(item.parents)}) hold no imported furniture"
            else:
                why = "nothing holds it"
            self.report.add("skipped", item.id, f"{why}, but it is {bottom:.2f} m above the floor")
            return None
        return self._object(item, _with_bottom(item.box, 0.0), None)

    def _surface_for(self, item: ThorItem, holder: _Draft, stacked_on: str | None) -> _Placement:
        """Where on `holder` the item goes, and what to report about it."""
        cfg, bottom = self.config, item.box.bottom_z
        nearest = min(holder.surfaces, key=lambda s: abs(s.z - bottom), default=None)
        if nearest is not None and abs(nearest.z - bottom) <= cfg.snap_tolerance:
            delta = nearest.z - bottom
            note = f"bottom moved {delta:+.3f} m onto {holder.id} {nearest.name}"
            kind = "snapped" if abs(delta) > cfg.snap_report_min else None
            return _Placement(nearest, _with_bottom(item.box, nearest.z), kind, note)
        below = [s for s in holder.surfaces if s.z < bottom]
        if stacked_on is not None or (below and bottom > holder.box.top_z):
            if not below:
                reason = f"rests on {stacked_on}, above no surface of {holder.id}"
                return _Placement(None, None, "skipped", reason)
            surface = max(below, key=lambda s: s.z)
            why = f"rested on {stacked_on}" if stacked_on else f"rested above {holder.id}"
            reason = f"{why}; lowered {bottom - surface.z:.3f} m onto its {surface.name}"
            return _Placement(surface, _with_bottom(item.box, surface.z), "approximated", reason)
        low, high = holder.box.bottom_z - cfg.snap_tolerance, holder.box.top_z + cfg.snap_tolerance
        if not low <= bottom <= high:
            reason = (
                f"does not rest on {holder.id}: bottom at {bottom:.2f} m, "
                f"furniture spans {holder.box.bottom_z:.2f}-{holder.box.top_z:.2f} m"
            )
            return _Placement(None, None, "skipped", reason)
        top = holder.box.top_z
        fits = bottom < top - cfg.snap_tolerance and item.box.top_z <= top + cfg.snap_tolerance
        inside = holder.container is not None and fits
        surface = holder.add_level(bottom, "in" if inside else "on")
        reason = (
            f"rests where no surface was known; {holder.id} got surface {surface.name} "
            f"({surface.relation}) at {bottom:.2f} m"
        )
        return _Placement(surface, item.box, "approximated", reason)

    def _object(self, item: ThorItem, box: Box3D, support: Support | None) -> SmallObject:
        return SmallObject(
            id=item.id, category=item.category, box=_spec(box), support=support, asset=item.asset
        )


def _spec(box: Box3D) -> BoxSpec:
    return BoxSpec(
        center=[round(v, 5) for v in box.center],
        size=[round(v, 5) for v in box.size],
        yaw=round(box.yaw, 6),
    )


def _with_bottom(box: Box3D, bottom: float) -> Box3D:
    x, y, _ = box.center
    return Box3D((x, y, bottom + box.size[2] / 2.0), box.size, box.yaw)


def _with_height(box: Box3D, height: float) -> Box3D:
    x, y, _ = box.center
    sx, sy, _ = box.size
    return Box3D((x, y, box.bottom_z + height / 2.0), (sx, sy, height), box.yaw)


def _boxes_overlap(a: Box3D, b: Box3D, depth: float = 1e-3) -> bool:
    """Whether two upright boxes share volume deeper than `depth` (m) vertically."""
    vertical = min(a.top_z, b.top_z) - max(a.bottom_z, b.bottom_z)
    if vertical <= depth:
        return False
    footprints = shapely.Polygon(a.footprint()).intersection(shapely.Polygon(b.footprint()))
    return footprints.area > depth * depth


def _with_clearances(surfaces: list[Surface], top: float) -> list[Surface]:
    """Added "in" levels get the free height up to the next surface above (or the top)."""
    heights = sorted({s.z for s in surfaces} | {top})
    out = []
    for s in surfaces:
        if s.relation == "in" and s.clearance is None:
            above = [h for h in heights if h > s.z + 1e-6]
            if above:
                s = s.model_copy(update={"clearance": above[0] - s.z})
        out.append(s)
    return out


def _room_at(center: Sequence[float], rooms: list[tuple[str, shapely.Polygon]]) -> str | None:
    point = shapely.Point(center[0], center[1])
    for room_id, polygon in rooms:
        if polygon.covers(point):
            return room_id
    return None
