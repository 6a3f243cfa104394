"""Bottom-up SST construction (paper Sec. 3.2.2): objects -> pillars -> areas -> rooms.

1. Pillars from support and containment (`heven.agent.sst.support`).
2. Rooms: each pillar goes to the room of the agent's segmentation (`RoomMap`) that holds its
   key entity's footprint (majority of 9 points over the footprint; if none lies in a room,
   the room of the nearest labelled cell). Areas are clustered within each room, so every
   area lies in exactly one room (spatial containment).
3. Areas: average-linkage agglomerative clustering (`scipy.cluster.hierarchy`) of a room's
   pillars on

       d_link(i, j) = alpha * min(d_geo(i, j) / geo_scale, geo_cap)
                      + (1 - alpha) * (1 - cos(f_i, f_j)),

   alpha = 0.3 (paper). d_geo is the geodesic distance on the agent's `FloorGrid` between the
   pillars' approach regions (free cells of their room within `approach_radius` of the key
   entity's footprint: a region does not reach through a wall), normalised by geo_scale = 3 m
   (the span of one functional area: a bed and its night stands, a sofa and its coffee
   table); an unreachable pair counts as geo_cap. f is the key entity's embedding: areas
   group furniture by function, and the small objects on it, which move, do not pull a pillar
   from one area to another. The dendrogram is cut at d_link = `cut` = 0.55 (criterion
   "distance"; on homes 4 and 7 of the multi-room suite, seed 0, cuts of 0.5 / 0.55 / 0.6 /
   0.7 gave 26 / 18 / 17 / 12 areas for 41 pillars: 0.5 leaves most pillars alone, 0.7 merges
   whole rooms).
4. Captions bottom-up through the VLM, of what stays: each area from its pillars' key
   entities (the furniture), each room from its areas' captions; their usage is summed in
   `SST.usage`. The small objects, which move, are in no caption: the text the search shows
   the VLM for a room or an area is its caption with the objects its pillars hold now
   (`SST.describe`), so an object that moves, appears or goes changes no caption (as it
   moves no pillar between areas, step 3), and the text is never stale. A failed caption
   falls back to the children's texts joined by "; " (logged). Captions are cached by their
   input (the children's texts, in order): a node whose input did not change keeps its
   caption without a VLM call (`SSTBuilder.caption`). `build` starts from an empty cache, so
   a full build captions every area and room; the local update (`heven.agent.sst.update`)
   re-captions through the cache, seeded with the tree it was given (`SSTBuilder.remember`),
   so it asks the VLM only for the areas whose furniture changed, and their rooms.
5. Reachability edges between sibling rooms and between sibling areas: the geodesic distance
   between their anchors, the free cell nearest the node's centre (a room: among its own
   cells; an area: the centroid of its pillars' key entities).

Depth (the paper's ablation, Fig. 13) only decides which of these levels become nodes:
0 the flat object list, 1 pillars, 2 areas over pillars, 3 rooms over areas over pillars.
"""

from __future__ import annotations

import logging
import math
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from heven.agent.mapping.rooms import RoomMap
from heven.agent.perception.objects import ObjectMap
from heven.agent.sst.model import SST, Entity, SSTNode, reach_key
from heven.agent.sst.support import SupportConfig, group_pillars
from heven.core import VLM, ConfigError, InputError, Usage
from heven.core.grid import FloorGrid

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SSTConfig:
    """SST construction parameters (module docstring).

    depth: 0-3. support: the pillar rules. alpha: weight of the geodesic term in d_link.
    geo_scale: m, normalisation of d_geo. geo_cap: normalised d_geo of unreachable pairs (and
    its ceiling). cut: d_link at which the dendrogram is cut into areas. approach_radius: m,
    free cells this close to a key entity's footprint are where the robot reaches the pillar.
    """

    depth: int = 3
    support: SupportConfig = field(default_factory=SupportConfig)
    alpha: float = 0.3
    geo_scale: float = 3.0
    geo_cap: float = 3.0
    cut: float = 0.55
    approach_radius: float = 0.6

    def __post_init__(self) -> None:
        if self.depth not in (0, 1, 2, 3):
            raise InputError(f"SST depth must be 0, 1, 2 or 3 (got {self.depth})")
        if not 0.0 <= self.alpha <= 1.0 or self.geo_scale <= 0 or self.cut <= 0:
            raise InputError(f"SST config: alpha in [0, 1], geo_scale and cut > 0: {self}")

    @classmethod
    def from_dict(cls, data: dict) -> SSTConfig:
        """The inverse of `dataclasses.asdict` (e.g. a TOML/YAML table); ConfigError naming an
        unknown field."""
        known = {f.name for f in fields(cls)} | {f"support.{f.name}" for f in fields(SupportConfig)}
        values = dict(data)
        support = dict(values.pop("support", {}))
        unknown = sorted((set(values) | {f"support.{k}" for k in support}) - known)
        if unknown:
            raise ConfigError(f"unknown SST config field {unknown[0]!r}")
        if "container_words" in support:
            support["container_words"] = tuple(support["container_words"])
        return cls(**values, support=SupportConfig(**support))


def entities_of(object_map: ObjectMap) -> list[Entity]:
    """The object map's reported objects as entities, ids "object:<map id>"."""
    return [
        Entity(
            id=f"object:{o.id}",
            label=o.label,
            attributes=o.attributes,
            box=o.box,
            embedding=o.feature,
            confidence=float(o.confidence),
            n_views=o.n_views,
        )
        for o in object_map.objects()
    ]


def id_order(node_id: str) -> tuple:
    """Sort key of ids: numbers in them compare as numbers ("pillar:9" < "pillar:10")."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", node_id))


def make_pillar(key: Entity, members: list[Entity]) -> SSTNode:
    """A pillar node (parent unset) for a key entity and its members."""
    return SSTNode(
        id="pillar:" + key.id.split(":", 1)[-1],
        kind="pillar",
        parent=None,
        children=[],
        caption="",
        center=np.array(key.box.center[:2], float),
        key=key,
        members=sorted(members, key=lambda e: id_order(e.id)),
    )


def make_object(entity: Entity) -> SSTNode:
    """An L0 object node (parent unset) for an entity."""
    centre = np.array(entity.box.center[:2], float)
    return SSTNode(entity.id, "object", None, [], "", centre, key=entity)


class SSTBuilder:
    """Builds trees on one agent map: its floor grid, its rooms and a VLM for captions.
    `heven.agent.sst.update` reuses it to rebuild one room.

    usage: what the VLM's captions cost since the last `build`. caption_calls / caption_hits:
    captions asked of the VLM / served from the cache, counted over the builder's life.
    """

    CACHE_SIZE = 4096
    """Caption inputs remembered; the oldest are forgotten beyond this."""

    def __init__(
        self, grid: FloorGrid, rooms: RoomMap | None, vlm: VLM, config: SSTConfig | None = None
    ) -> None:
        self.grid, self.rooms, self.vlm = grid, rooms, vlm
        self.config = config or SSTConfig()
        self.usage = Usage()
        self.caption_calls = self.caption_hits = 0
        self._captions: dict[tuple[str, ...], str] = {}

    # ----------------------------------------------------------------- whole trees

    def build(self, entities: Sequence[Entity]) -> SST:
        """The tree of `config.depth` over the entities."""
        entities = sorted(entities, key=lambda e: id_order(e.id))
        self.usage = Usage()
        self._captions = {}  # a full build captions everything afresh
        root = SSTNode(SST.ROOT, "root", None, [], "", np.zeros(2))
        sst = SST({SST.ROOT: root}, self.config.depth)
        if self.config.depth == 0:
            for entity in entities:
                sst.add(make_object(entity), SST.ROOT)
            return sst
        groups, _ = group_pillars(entities, self.config.support)
        pillars = [make_pillar(entities[k], [entities[m] for m in ms]) for k, ms in groups]
        if self.config.depth == 1:
            for pillar in pillars:
                sst.add(pillar, SST.ROOT)
            return sst
        by_room: dict[int, list[SSTNode]] = {}
        for pillar in pillars:
            by_room.setdefault(self.room_of(pillar.key.box), []).append(pillar)  # type: ignore[union-attr]
        for room_id in sorted(by_room):
            parent = SST.ROOT
            if self.config.depth == 3:
                parent = f"room:{room_id}"
                centre = self._room_centre(room_id, by_room[room_id])
                sst.add(SSTNode(parent, "room", None, [], "", centre), SST.ROOT)
            self.add_areas(sst, parent, room_id, by_room[room_id])
        if self.config.depth == 3:
            for room in sst.children(SST.ROOT):
                self.caption_room(sst, room.id)
        self.link(sst, SST.ROOT)
        sst.usage = self.usage
        return sst

    # ----------------------------------------------------------------- parts

    def room_of(self, box) -> int:
        """Id of the agent's room holding a key entity's footprint (module docstring), 0 when
        there is no room map."""
        if self.rooms is None or not self.rooms.rooms:
            return 0
        centre = np.array(box.center[:2])
        points = np.vstack([centre, box.footprint(), (box.footprint() + centre) / 2.0])
        votes = Counter(self.rooms.room_at(p) for p in points)
        votes.pop(0, None)
        if votes:
            return min(votes, key=lambda r: (-votes[r], r))
        rows, cols = np.nonzero(self.rooms.labels)
        cells = self.rooms.origin + (np.column_stack([cols, rows]) + 0.5) * self.rooms.resolution
        nearest = int(np.argmin(np.linalg.norm(cells - centre, axis=1)))
        return int(self.rooms.labels[rows[nearest], cols[nearest]])

    def add_areas(self, sst: SST, parent: str, room_id: int, pillars: list[SSTNode]) -> None:
        """Cluster a room's pillars into captioned areas "area:<room>.<k>" under `parent`."""
        labels = self.cluster(pillars, room_id)
        groups: dict[int, list[SSTNode]] = {}
        for label, pillar in zip(labels, pillars, strict=True):
            groups.setdefault(int(label), []).append(pillar)
        ordered = sorted(groups.values(), key=lambda g: min(id_order(p.id) for p in g))
        for k, group in enumerate(ordered, start=1):
            area_id = f"area:{room_id}.{k}"
            centre = np.mean([p.center for p in group], axis=0)
            sst.add(SSTNode(area_id, "area", None, [], "", centre), parent)
            for pillar in sorted(group, key=lambda p: id_order(p.id)):
                sst.add(pillar, area_id)
            sst.node(area_id).caption = self.caption(self.caption_input(sst, area_id))

    def caption_room(self, sst: SST, room_id: str) -> None:
        sst.node(room_id).caption = self.caption(self.caption_input(sst, room_id))

    def cluster(self, pillars: Sequence[SSTNode], room_id: int = 0) -> np.ndarray:
        """Area label (1..) of each pillar of room `room_id`, (N,) int (module docstring,
        step 3)."""
        if len(pillars) < 2:
            return np.ones(len(pillars), int)
        cfg = self.config
        geo = np.minimum(self.pillar_geodesics(pillars, room_id) / cfg.geo_scale, cfg.geo_cap)
        features = np.array([p.key.embedding for p in pillars], float)  # type: ignore[union-attr]
        semantic = 1.0 - np.clip(features @ features.T, -1.0, 1.0)
        d_link = cfg.alpha * geo + (1.0 - cfg.alpha) * semantic
        d_link = (d_link + d_link.T) / 2.0
        np.fill_diagonal(d_link, 0.0)
        tree = linkage(squareform(d_link, checks=False), method="average")
        return fcluster(tree, t=cfg.cut, criterion="distance")

    def approach_region(self, pillar: SSTNode, room_id: int = 0) -> np.ndarray:
        """Free cells within `approach_radius` of the key entity's footprint, (H, W) bool;
        only those of room `room_id` when there is a room map and some of them are."""
        grid, box = self.grid, pillar.key.box  # type: ignore[union-attr]
        reach = math.hypot(*box.size[:2]) / 2.0 + self.config.approach_radius
        lo = grid.to_cell(np.array(box.center[:2]) - reach)
        hi = grid.to_cell(np.array(box.center[:2]) + reach) + 1
        (r0, c0), (r1, c1) = np.maximum(lo, 0), np.minimum(hi, grid.shape)
        region = np.zeros(grid.shape, bool)
        if r0 >= r1 or c0 >= c1:
            return region
        rows, cols = np.mgrid[r0:r1, c0:c1]
        centres = grid.to_world(np.column_stack([rows.ravel(), cols.ravel()]))
        local = box.to_local_xy(centres)
        excess = np.maximum(np.abs(local) - np.array(box.size[:2]) / 2.0, 0.0)
        near = np.hypot(excess[:, 0], excess[:, 1]) <= self.config.approach_radius
        in_room = np.ones(len(centres), bool)
        if self.rooms is not None and room_id:
            in_room = np.array([self.rooms.room_at(c) == room_id for c in centres])
            in_room = in_room if (in_room & near).any() else np.ones(len(centres), bool)
        region[r0:r1, c0:c1] = (near & in_room).reshape(rows.shape)
        return region & grid.free

    def pillar_geodesics(self, pillars: Sequence[SSTNode], room_id: int = 0) -> np.ndarray:
        """Geodesic distances (N, N), metres, between the pillars' approach regions in room
        `room_id` (inf when unreachable or when a pillar has no free cell near it)."""
        regions = [self.approach_region(p, room_id) for p in pillars]
        n = len(pillars)
        distances = np.full((n, n), np.inf)
        np.fill_diagonal(distances, 0.0)
        for i in range(n):
            if not regions[i].any():
                continue
            field = self.grid.distance_field(regions[i])
            for j in range(i + 1, n):
                if regions[j].any():
                    distances[i, j] = distances[j, i] = float(field[regions[j]].min())
        return distances

    def caption(self, children: Sequence[str]) -> str:
        """The caption of the children's texts: the cached one for this exact input, else the
        VLM's (usage accounted; cached), else, if the VLM failed, their join (not cached, so
        the next update asks again)."""
        key = tuple(children)
        cached = self._captions.get(key)
        if cached is not None:
            self.caption_hits += 1
            return cached
        result = self.vlm.caption(list(children))
        self.caption_calls += 1
        self.usage = self.usage + result.usage
        if result.ok and result.text:
            self._remember(key, result.text)
            return result.text
        log.warning("caption failed (%s); using the children's texts", result.error)
        return "; ".join(children)

    def caption_input(self, sst: SST, node_id: str) -> list[str]:
        """What a room's or area's caption is made from: its areas' captions (a room), its
        pillars' key entities (an area). Never the small objects (module docstring, step 4)."""
        children = sst.children(node_id)
        if sst.node(node_id).kind == "room":
            return [c.caption for c in children]
        return [c.key.describe() for c in children if c.key is not None]

    def remember(self, sst: SST) -> None:
        """Cache the tree's captions, each area's and room's keyed by its current input (a
        tree handed to the updater, e.g. loaded from a file, keeps them while that input does
        not change). Captions that fell back to the join of two or more inputs are not cached
        (the next update asks again); a one-input caption equal to its input is a caption."""
        for kind in ("area", "room"):
            for node in sst.of_kind(kind):
                children = self.caption_input(sst, node.id)
                fallback = len(children) > 1 and node.caption == "; ".join(children)
                if node.caption and children and not fallback:
                    self._remember(tuple(children), node.caption)

    def _remember(self, key: tuple[str, ...], caption: str) -> None:
        self._captions.pop(key, None)
        self._captions[key] = caption
        while len(self._captions) > self.CACHE_SIZE:
            del self._captions[next(iter(self._captions))]

    def link(self, sst: SST, parent: str, involving: set[str] | None = None) -> None:
        """Reachability edges among the room or area children of `parent` (only the pairs
        with a node of `involving`, if given), and recursively among the areas of each room
        child (module docstring, step 5)."""
        children = [c for c in sst.children(parent) if c.kind in ("room", "area")]
        anchors = [self._anchor(c) for c in children]
        for i, a in enumerate(children):
            for j in range(i + 1, len(children)):
                b = children[j]
                if involving is None or a.id in involving or b.id in involving:
                    sst.reach[reach_key(a.id, b.id)] = self._geodesic(anchors[i], anchors[j])
        for child in children:
            if child.kind == "room" and involving is None:
                self.link(sst, child.id)

    # ----------------------------------------------------------------- helpers

    def _room_centre(self, room_id: int, pillars: Sequence[SSTNode]) -> np.ndarray:
        if self.rooms is not None:
            for room in self.rooms.rooms:
                if room.id == room_id:
                    return np.asarray(room.centroid, float)
        return np.mean([p.center for p in pillars], axis=0)

    def _anchor(self, node: SSTNode) -> np.ndarray | None:
        """The free cell (2,) nearest a room's or area's centre (a room: among its cells)."""
        if node.kind == "room" and self.rooms is not None:
            room_id = int(node.id.split(":")[1])
            rows, cols = np.nonzero(self.rooms.labels == room_id)
            cells = (
                self.rooms.origin + (np.column_stack([cols, rows]) + 0.5) * self.rooms.resolution
            )
            cells = cells[np.asarray(self.grid.is_free(cells), bool)] if len(cells) else cells
            if len(cells):
                return cells[int(np.argmin(np.linalg.norm(cells - node.center, axis=1)))]
        if not self.grid.free.any():
            return None
        return self.grid.nearest_free(node.center)

    def _geodesic(self, a: np.ndarray | None, b: np.ndarray | None) -> float:
        if a is None or b is None:
            return math.inf
        goal = np.zeros(self.grid.shape, bool)
        row, col = np.clip(self.grid.to_cell(b), 0, np.array(self.grid.shape) - 1)
        goal[row, col] = True
        return self.grid.geodesic_distance(a, goal)


def build_sst(
    object_map: ObjectMap | Sequence[Entity],
    grid: FloorGrid,
    rooms: RoomMap | None,
    vlm: VLM,
    config: SSTConfig | None = None,
) -> SST:
    """The SST of an object map (or of entities) on the agent's floor grid and rooms, with
    captions from `vlm` (module docstring)."""
    entities = entities_of(object_map) if isinstance(object_map, ObjectMap) else object_map
    return SSTBuilder(grid, rooms, vlm, config).build(list(entities))
