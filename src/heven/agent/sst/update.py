"""Continuous SST update from observations (paper Sec. 3.2.3).

`SSTUpdater(sst, builder).observe(observation)` localises the frame's detections (3D boxes
from depth, `heven.agent.perception`; features from the embedder), then `apply`:

1. Match. Each sighting is matched to the nearest entity (key entity or member) of the same
   label, or of feature cosine >= `match_similarity`, whose box, grown by `match_radius`,
   holds the sighting's centre, or whose centre lies within `match_radius` of it. A matched
   entity regains confidence (c += gain * (1 - c)) and counts a view. A member takes the new
   box. A key entity's single view is often partial: a view covering at least
   `whole_fraction` of its stored footprint replaces the box, its centre's shift being the
   displacement; a smaller one keeps the box, the displacement being how far it sticks out of
   the stored footprint (0 for a partial view of furniture that did not move). Displacements
   above `still_tolerance` add to the room's tally.
2. Decay. A member not matched whose recorded centre is in view — inside the image, in front
   of the camera within `max_range`, and not hidden: the depth measured at its pixel is not
   shorter than its own depth by more than `occlusion_margin` — loses confidence
   (c *= decay) and is removed below `remove_below`. A member out of view, occluded, or at a
   pixel without depth keeps its confidence.
3. New and moved. A furniture-sized unmatched sighting that matches (label and feature
   cosine >= `move_similarity`) a pillar's key entity within `push_radius`, not seen in this
   frame though the top of its recorded box is in view (or whose footprint the sighting's
   touches, within `match_radius`), is that furniture, pushed: the pillar takes the new box,
   its members go with it, and the shift adds to the room's displacement tally (step 4). An
   unmatched sighting that matches a member not seen or moved in this frame is that member,
   moved: it leaves its old pillar. Other unmatched sightings are new once seen in
   `confirm_views` frames (pending sightings are matched like entities). A moved member or a
   new object is attached to the pillar that now supports it (`support.supports`, against
   every key entity and member), else by the floor rule; furniture-sized objects that nothing
   supports start a new pillar, placed in its room's nearest area.
4. Restructure. The room whose tally of key-entity displacements exceeds
   `displacement_threshold`, or whose pillar count changed by `count_fraction` of its count at
   the last (re)build, is rebuilt locally: its pillars re-clustered into areas, re-captioned,
   its area reachability edges recomputed. Then every area and room caption is brought up
   to date through the builder's cache (`SSTBuilder.caption`, seeded with the tree at the
   start): a node whose caption input — an area's key entities, a room's areas' captions —
   is what it was asks the VLM nothing. Captions hold no small objects
   (`heven.agent.sst.build`, step 4), so a moved, new or removed small object costs no call;
   a new or removed pillar re-captions its area and room, and a re-clustered room only the
   areas that came out different. A full rebuild happens only on request (`rebuild`); it
   captions everything afresh.

Rooms are known from the area ids ("area:<room>.<k>"), so depths 2 and 3 restructure; at
depth 1 pillars and at depth 0 objects are kept current without any restructuring.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from heven.agent.perception.backproject import (
    BoxEstimateConfig,
    backproject,
    estimate_box,
    thinned,
)
from heven.agent.perception.embedding import DescriptionEmbedder, DetectionEmbedder
from heven.agent.sst.build import SSTBuilder, id_order, make_object, make_pillar
from heven.agent.sst.model import SST, Entity, SSTNode
from heven.agent.sst.support import floor_anchor, is_key_sized, supporter_of
from heven.core import Box3D, Frame, InputError, Observation

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class UpdateConfig:
    """Continuous-update parameters (module docstring; metres, fractions).

    decay / gain: confidence factor when in view and not seen / share of the gap to 1 regained
    when seen. remove_below: reliability threshold. max_range: farther entities count as out
    of view. occlusion_margin: depth tolerance of the visibility test. match_radius /
    match_similarity / move_similarity: the matching rules. confirm_views: frames a new object
    must be seen in before it is added. whole_fraction / still_tolerance: how a key entity's
    view counts as whole, and the displacement below which it did not move.
    displacement_threshold / count_fraction: the local reconstruction triggers. push_radius:
    how far a piece of furniture may have been pushed to be recognised (step 3).
    max_points_per_detection: larger masks are thinned evenly to this many pixels before their
    box is fitted (as the object map does).
    """

    decay: float = 0.6
    gain: float = 0.5
    remove_below: float = 0.25
    max_range: float = 4.0
    occlusion_margin: float = 0.1
    match_radius: float = 0.3
    match_similarity: float = 0.85
    move_similarity: float = 0.9
    confirm_views: int = 2
    whole_fraction: float = 0.7
    still_tolerance: float = 0.1
    displacement_threshold: float = 0.5
    push_radius: float = 2.0
    count_fraction: float = 0.25
    max_points_per_detection: int = 800
    box: BoxEstimateConfig = field(default_factory=BoxEstimateConfig)

    def __post_init__(self) -> None:
        if not (0.0 < self.decay < 1.0 and 0.0 <= self.gain <= 1.0):
            raise InputError(f"update config: decay in (0, 1), gain in [0, 1]: {self}")
        if min(self.confirm_views, self.max_points_per_detection) < 1:
            raise InputError(f"update config: confirm_views, max_points_per_detection >= 1: {self}")
        if min(self.max_range, self.match_radius, self.push_radius) <= 0:
            raise InputError(f"update config: ranges > 0: {self}")


@dataclass(frozen=True)
class Sighting:
    """A localised detection: label, attributes, world box, (D,) unit feature, score."""

    label: str
    attributes: dict[str, str]
    box: Box3D
    embedding: np.ndarray
    score: float


@dataclass
class UpdateReport:
    """What one `apply` changed: entity ids per outcome, and the rooms rebuilt."""

    seen: list[str] = field(default_factory=list)
    decayed: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    added: list[str] = field(default_factory=list)
    moved: list[str] = field(default_factory=list)
    rebuilt_rooms: list[int] = field(default_factory=list)


def view_states(points: np.ndarray, frame: Frame, config: UpdateConfig) -> list[str]:
    """ "visible", "occluded" or "out_of_view" for each world point of (N, 3) in a frame
    (module docstring, step 2); a pixel without depth counts as occluded (unknown)."""
    points = np.asarray(points, float).reshape(-1, 3)
    camera_from_world = np.linalg.inv(np.asarray(frame.world_from_camera, float))
    local = points @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
    x, y, z = local.T
    k = frame.intrinsics
    ahead = (z > 1e-3) & (z <= config.max_range)
    safe_z = np.where(ahead, z, 1.0)
    u = np.rint(k.fx * x / safe_z + k.cx).astype(int)
    v = np.rint(k.fy * y / safe_z + k.cy).astype(int)
    in_image = ahead & (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
    measured = np.full(len(points), np.nan)
    measured[in_image] = frame.depth[v[in_image], u[in_image]]
    hidden = ~np.isfinite(measured) | (measured < z - config.occlusion_margin)
    return [
        "out_of_view" if not seen else "occluded" if hide else "visible"
        for seen, hide in zip(in_image, hidden, strict=True)
    ]


def view_state(point: np.ndarray, frame: Frame, config: UpdateConfig) -> str:
    """`view_states` of one world point (3,)."""
    return view_states(np.asarray(point)[None], frame, config)[0]


def _touching(a: Box3D, b: Box3D, margin: float) -> bool:
    """Whether two footprints overlap or come within `margin` m (corners and centres tested
    both ways)."""
    for one, other in ((a, b), (b, a)):
        points = np.vstack([one.footprint(), one.center[:2]])
        if min(other.horizontal_distance_to(p) for p in points) <= margin:
            return True
    return False


def _entity_of(sighting: Sighting, entity_id: str) -> Entity:
    return Entity(
        id=entity_id,
        label=sighting.label,
        attributes=dict(sighting.attributes),
        box=sighting.box,
        embedding=np.asarray(sighting.embedding, np.float32),
        confidence=float(sighting.score),
        n_views=1,
    )


@dataclass
class _Pending:
    entity: Entity
    views: int


class SSTUpdater:
    """Keeps one SST current (module docstring). `builder` holds the agent's grid, rooms and
    VLM, and the build config; `embedder` gives detection features (default: the offline
    description embedder, as the object map's)."""

    def __init__(
        self,
        sst: SST,
        builder: SSTBuilder,
        config: UpdateConfig | None = None,
        embedder: DetectionEmbedder | None = None,
    ) -> None:
        self.sst, self.builder = sst, builder
        self.config = config or UpdateConfig()
        self._embedder = embedder
        self._pending: list[_Pending] = []
        builder.remember(sst)
        self._reset_tallies()

    # ----------------------------------------------------------------- entry points

    def observe(self, observation: Observation) -> UpdateReport:
        """Update the tree from one observation."""
        return self.apply(self.sightings(observation), observation.frame)

    def sightings(self, observation: Observation) -> list[Sighting]:
        """The observation's detections with a usable 3D box, localised."""
        frame, boxed = observation.frame, []
        for detection in observation.detections:
            if np.asarray(detection.mask).shape != frame.depth.shape:
                continue
            points = backproject(
                thinned(np.asarray(detection.mask, bool), self.config.max_points_per_detection),
                frame.depth,
                frame.intrinsics,
                frame.world_from_camera,
            )
            box = estimate_box(points, self.config.box)
            if box is not None:
                boxed.append((detection, box))
        if not boxed:
            return []
        if self._embedder is None:
            self._embedder = DescriptionEmbedder()
        features = self._embedder.embed_detections(frame, [d for d, _ in boxed])
        return [
            Sighting(d.label, dict(d.attributes), box, np.asarray(f, np.float32), d.score)
            for (d, box), f in zip(boxed, features, strict=True)
        ]

    def rebuild(self) -> SST:
        """A full rebuild from the tree's current entities (on request only)."""
        self.sst = self.builder.build(self.sst.entities())
        self._reset_tallies()
        return self.sst

    def apply(self, sightings: Sequence[Sighting], frame: Frame) -> UpdateReport:
        """Update the tree from localised sightings made in `frame` (module docstring)."""
        report = UpdateReport()
        entities = {e.id: e for e in self.sst.entities()}
        leaf_of = self._leaf_index()
        matched, unmatched = self._match(sightings, list(entities.values()))
        for entity_id, sighting in matched.items():
            self._see(entities[entity_id], sighting, leaf_of[entity_id])
            report.seen.append(entity_id)
        unpushed = []
        for sighting in unmatched:  # first, so that pushed pillars' members decay where they are
            pushed = self._pushed(sighting, frame, set(matched) | set(report.moved))
            if pushed is None:
                unpushed.append(sighting)
                continue
            self._push(pushed, sighting)
            report.moved.append(pushed.key.id)  # type: ignore[union-attr]
        states = view_states(
            np.array([e.box.center for e in entities.values()]).reshape(-1, 3), frame, self.config
        )
        for (entity_id, entity), state in zip(entities.items(), states, strict=True):
            leaf = self.sst.node(leaf_of[entity_id])
            furniture = leaf.kind == "pillar" and leaf.key is entity
            if entity_id in matched or (
                furniture and is_key_sized(entity.box, self.builder.config.support)
            ):
                continue
            if state != "visible":
                continue
            entity.confidence *= self.config.decay
            report.decayed.append(entity_id)
            if entity.confidence < self.config.remove_below:
                self._remove(entity, leaf)
                report.removed.append(entity_id)
        for sighting in unpushed:
            excluded = set(matched) | set(report.removed) | set(report.moved)
            moved = self._moved(sighting, entities, excluded)
            if moved is not None:
                self._remove(moved, self.sst.node(leaf_of[moved.id]))
                moved.box, moved.n_views = sighting.box, moved.n_views + 1
                moved.confidence = max(moved.confidence, float(sighting.score))
                self._attach(moved)
                report.moved.append(moved.id)
                continue
            confirmed = self._confirm(sighting)
            if confirmed is not None:
                self._attach(confirmed)
                report.added.append(confirmed.id)
        report.rebuilt_rooms = self._restructure()
        self._recaption()
        return report

    # ----------------------------------------------------------------- steps

    def _leaf_index(self) -> dict[str, str]:
        """Entity id -> id of the leaf holding it."""
        index = {}
        for leaf in self.sst.leaves():
            for entity in ([leaf.key] if leaf.key is not None else []) + leaf.members:
                index[entity.id] = leaf.id
        return index

    def _same(self, entity: Entity, sighting: Sighting, similarity: float) -> bool:
        if entity.label == sighting.label:
            return True
        return float(np.dot(entity.embedding, sighting.embedding)) >= similarity

    def _near(self, entity: Entity, sighting: Sighting) -> float | None:
        """Distance (m) between the centres if the sighting is near the entity, else None."""
        centre = np.array(sighting.box.center)
        distance = float(np.linalg.norm(np.array(entity.box.center) - centre))
        if distance <= self.config.match_radius:
            return distance
        inside = entity.box.contains(centre, -self.config.match_radius)[0]
        return distance if inside else None

    def _match(
        self, sightings: Sequence[Sighting], entities: Sequence[Entity]
    ) -> tuple[dict[str, Sighting], list[Sighting]]:
        """Greedy one-to-one matching by centre distance (module docstring, step 1)."""
        pairs = []
        for s, sighting in enumerate(sightings):
            for entity in entities:
                if not self._same(entity, sighting, self.config.match_similarity):
                    continue
                distance = self._near(entity, sighting)
                if distance is not None:
                    pairs.append((distance, s, entity.id))
        matched: dict[str, Sighting] = {}
        used: set[int] = set()
        for _, s, entity_id in sorted(pairs, key=lambda p: (p[0], p[1], id_order(p[2]))):
            if s not in used and entity_id not in matched:
                matched[entity_id] = sightings[s]
                used.add(s)
        return matched, [s for i, s in enumerate(sightings) if i not in used]

    def _see(self, entity: Entity, sighting: Sighting, leaf_id: str) -> None:
        entity.confidence += self.config.gain * (1.0 - entity.confidence)
        entity.n_views += 1
        leaf = self.sst.node(leaf_id)
        if leaf.key is not entity:
            entity.box = sighting.box
            return
        whole = (
            sighting.box.footprint_area >= self.config.whole_fraction * entity.box.footprint_area
        )
        if whole:
            shift = float(np.linalg.norm(np.subtract(sighting.box.center, entity.box.center)[:2]))
            entity.box = sighting.box
            leaf.center = np.array(sighting.box.center[:2], float)
        else:
            shift = max(entity.box.horizontal_distance_to(c) for c in sighting.box.footprint())
        if shift > self.config.still_tolerance:
            self._tally(leaf_id, shift)

    def _tally(self, pillar_id: str, shift: float) -> None:
        """Add a key entity's displacement (m) to its room's tally (step 4)."""
        room = self._room_number(pillar_id)
        if room is not None:
            self._displacement[room] = self._displacement.get(room, 0.0) + shift

    def _pushed(self, sighting: Sighting, frame: Frame, excluded: set[str]) -> SSTNode | None:
        """The pillar whose key entity this unmatched sighting shows pushed, if any (module
        docstring, step 3): the nearest furniture-sized key of the same label and feature
        cosine >= `move_similarity`, within `push_radius`, not seen in this frame although
        the top of its recorded box is in it, or whose footprint the sighting's touches
        (within `match_radius`)."""
        support, cfg = self.builder.config.support, self.config
        if not is_key_sized(sighting.box, support):
            return None
        centre = np.array(sighting.box.center[:2])
        candidates = []
        for leaf in self.sst.of_kind("pillar"):
            key = leaf.key
            if key is None or key.id in excluded or not is_key_sized(key.box, support):
                continue
            if key.label != sighting.label or (
                float(np.dot(key.embedding, sighting.embedding)) < cfg.move_similarity
            ):
                continue
            distance = float(np.linalg.norm(np.array(key.box.center[:2]) - centre))
            if distance > cfg.push_radius:
                continue
            top = np.array((*key.box.center[:2], key.box.top_z))
            if _touching(key.box, sighting.box, cfg.match_radius) or (
                view_state(top, frame, cfg) != "out_of_view"
            ):
                candidates.append((distance, id_order(leaf.id), leaf))
        return min(candidates, key=lambda c: c[:2])[2] if candidates else None

    def _push(self, pillar: SSTNode, sighting: Sighting) -> None:
        """Move a pillar to where its key entity was seen: the key takes the sighting's box,
        the members go with it, and the shift adds to the room's displacement tally."""
        key = pillar.key
        assert key is not None
        shift = np.subtract(sighting.box.center[:2], key.box.center[:2])
        for member in pillar.members:
            x, y, z = member.box.center
            member.box = Box3D((x + shift[0], y + shift[1], z), member.box.size, member.box.yaw)
        key.box, key.n_views = sighting.box, key.n_views + 1
        key.confidence += self.config.gain * (1.0 - key.confidence)
        pillar.center = np.array(sighting.box.center[:2], float)
        self._tally(pillar.id, float(np.linalg.norm(shift)))

    def _moved(
        self,
        sighting: Sighting,
        entities: dict[str, Entity],
        excluded: set[str],
    ) -> Entity | None:
        """The member this sighting shows moved, if any (module docstring, step 3)."""
        keys = {leaf.key.id for leaf in self.sst.leaves() if leaf.kind == "pillar" and leaf.key}
        candidates = [
            e
            for e in entities.values()
            if e.id not in excluded
            and e.id not in keys
            and e.label == sighting.label
            and float(np.dot(e.embedding, sighting.embedding)) >= self.config.move_similarity
        ]
        if not candidates:
            return None
        return max(candidates, key=lambda e: float(np.dot(e.embedding, sighting.embedding)))

    def _confirm(self, sighting: Sighting) -> Entity | None:
        """The new entity once the sighting has been seen `confirm_views` times, else None."""
        for pending in self._pending:
            if self._same(pending.entity, sighting, self.config.match_similarity) and (
                self._near(pending.entity, sighting) is not None
            ):
                pending.views += 1
                pending.entity.box = sighting.box
                break
        else:
            pending = _Pending(_entity_of(sighting, self._new_id()), 1)
            self._pending.append(pending)
        if pending.views < self.config.confirm_views:
            return None
        self._pending.remove(pending)
        pending.entity.n_views = pending.views
        return pending.entity

    def _new_id(self) -> str:
        used = [e.id for e in self.sst.entities()] + [p.entity.id for p in self._pending]
        numbers = [int(i.split(":")[1]) for i in used if i.split(":")[-1].isdigit()]
        return f"object:{max(numbers, default=0) + 1}"

    def _remove(self, entity: Entity, leaf: SSTNode) -> None:
        """Take an entity out of its leaf; a leaf left without its object goes."""
        if leaf.key is entity:
            self.sst.detach(leaf.id)  # an L0 object, or a lone floor pillar
            return
        leaf.members = [m for m in leaf.members if m is not entity]

    def _attach(self, entity: Entity) -> None:
        """Put an entity where it now belongs (module docstring, step 3)."""
        sst, support = self.sst, self.builder.config.support
        if sst.depth == 0:
            self.sst.add(make_object(entity), SST.ROOT)
            return
        pillars = [leaf for leaf in sst.leaves() if leaf.key is not None]
        pool = [e for p in pillars for e in (p.key, *p.members)]
        owners = [p for p in pillars for _ in (p.key, *p.members)]
        below = supporter_of([*pool, entity], len(pool), support)
        pillar = owners[below] if below is not None else None
        if pillar is None and not is_key_sized(entity.box, support):
            anchor = floor_anchor([p.key for p in pillars], entity, support)  # type: ignore[misc]
            pillar = pillars[anchor] if anchor is not None else None
        if pillar is not None:
            pillar.members = sorted([*pillar.members, entity], key=lambda e: id_order(e.id))
            return
        node = make_pillar(entity, [])
        self.sst.add(node, self._area_for(node))

    def _area_for(self, pillar: SSTNode) -> str:
        """The parent of a new pillar: the nearest area of its room (the root if none)."""
        if self.sst.depth == 1:
            return SST.ROOT
        room = self.builder.room_of(pillar.key.box)  # type: ignore[union-attr]
        areas = [a for a in self.sst.of_kind("area") if self._room_number(a.id) == room]
        if not areas:
            areas = self.sst.of_kind("area")
        if not areas:
            return SST.ROOT
        return min(areas, key=lambda a: float(np.linalg.norm(a.center - pillar.center))).id

    # ----------------------------------------------------------------- structure

    def _room_number(self, node_id: str) -> int | None:
        """The room of a pillar or area, from its area's id; None above depth 2."""
        node = self.sst.node(node_id)
        while node.kind not in ("area", "root"):
            node = self.sst.node(node.parent)  # type: ignore[arg-type]
        if node.kind != "area":
            return None
        return int(node.id.split(":")[1].split(".")[0])

    def _room_pillars(self) -> dict[int, list[SSTNode]]:
        rooms: dict[int, list[SSTNode]] = {}
        for leaf in self.sst.leaves():
            room = self._room_number(leaf.id) if leaf.kind == "pillar" else None
            if room is not None:
                rooms.setdefault(room, []).append(leaf)
        return rooms

    def _reset_tallies(self) -> None:
        self._displacement: dict[int, float] = {}
        self._counts = {room: len(p) for room, p in self._room_pillars().items()}

    def _restructure(self) -> list[int]:
        """Rebuild the rooms that passed a trigger (module docstring, step 4)."""
        rebuilt = []
        for room, pillars in sorted(self._room_pillars().items()):
            baseline = self._counts.get(room, 0)
            count_change = abs(len(pillars) - baseline) / max(baseline, 1)
            moved = self._displacement.get(room, 0.0)
            if moved > self.config.displacement_threshold or (
                count_change >= self.config.count_fraction
            ):
                log.info(
                    "room %d rebuilt: key entities moved %.2f m, pillars %d -> %d",
                    room,
                    moved,
                    baseline,
                    len(pillars),
                )
                self.rebuild_room(room)
                rebuilt.append(room)
                self._displacement[room] = 0.0
                self._counts[room] = len(pillars)
        return rebuilt

    def rebuild_room(self, room: int) -> None:
        """Re-cluster one room's pillars into areas, re-caption, relink (local
        reconstruction)."""
        sst, builder = self.sst, self.builder
        pillars = sorted(self._room_pillars().get(room, []), key=lambda p: id_order(p.id))
        areas = {p.parent for p in pillars}
        parent = sst.node(next(iter(areas))).parent if areas else None  # type: ignore[arg-type]
        if parent is None:
            return
        for area_id in areas:
            area = sst.nodes.pop(area_id)  # type: ignore[arg-type]
            sst.node(area.parent).children.remove(area_id)  # type: ignore[arg-type]
            sst.reach = {k: v for k, v in sst.reach.items() if area_id not in k}
        for pillar in pillars:
            del sst.nodes[pillar.id]  # re-added under the new areas
        builder.usage = sst.usage
        builder.add_areas(sst, parent, room, pillars)
        new_areas = {p.parent for p in pillars}
        if sst.node(parent).kind == "room":
            builder.caption_room(sst, parent)
            builder.link(sst, parent)
        else:
            builder.link(sst, parent, involving=new_areas)  # type: ignore[arg-type]
        sst.usage = builder.usage

    def _recaption(self) -> None:
        """Bring every area's caption, then every room's, up to date through the caption
        cache: only a node whose input changed (an area whose furniture changed, a room whose
        areas' captions did) asks the VLM."""
        builder, sst = self.builder, self.sst
        builder.usage = sst.usage
        for kind in ("area", "room"):
            for node in sst.of_kind(kind):
                node.caption = builder.caption(builder.caption_input(sst, node.id))
        sst.usage = builder.usage
