"""Support and containment between mapped objects, and pillars (paper Sec. 3.2.2, stage 1).

Support o_i -> o_j ("o_i supports o_j"): o_j rests on o_i's top surface. Perception gives
partial boxes (the part of an object that was seen), so the test is tolerant:
- height: o_j's bottom lies between `sink` below and `lift` above o_i's top, and its centroid
  above o_i's top less `sink`;
- bird's-eye footprint: at least `footprint_fraction` of o_j's footprint lies inside o_i's,
  grown by `footprint_margin` (sampled on a 7 x 7 lattice of o_j's footprint);
- o_i's top is at least `min_support_height` above the floor (a mat is floor, not a support).
Containment (shelves, cabinets, drawers: a label holding one of `container_words`): o_j's
centroid lies inside o_i's box grown by `footprint_margin`, and the footprint test holds.
Partial supporters: a table seen from one side gets a box of that side only, and objects on
its far half fail the footprint test. An object off the floor (bottom above
`min_support_height`) that no candidate passes is given the furniture-sized supporter (the
partial boxes are furniture's) whose top matches its bottom (the height test) and whose
footprint is horizontally nearest, within `partial_reach`. Small objects are never such
guesses: a counter slab or a cabinet whose base was not seen (imported AI2-THOR kitchens have
both) would otherwise be put on a pepper shaker a metre away whose top is at that height.

Each object gets at most one supporter: among the candidates, the one with the highest top
(the surface it rests on; a container counts at its bottom for the objects it holds), ties
within `same_height` going to the one on top of a stack (a 2 cm counter slab on a cabinet
ties with the cabinet; the mug is on the slab), then to the largest base area. Following
supporters down gives each object's bottommost supporter: the key entity of its pillar.

Roots (objects that nothing supports) are key entities when they are furniture-sized (base
area >= `key_min_area` or height >= `key_min_height`), or when they support something. The
others, small objects with nothing under them (on the floor, or mislocalised), follow the
floor rule: they join the pillar whose key entity's footprint is nearest, if it is within
`floor_anchor_radius` horizontally (a bag against a sofa belongs with the sofa), else they
become a pillar of their own (a lone navigable unit, e.g. a backpack in the middle of a room).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from heven.agent.sst.model import Entity
from heven.core import Box3D, InputError

# Sample lattice of a footprint in its own frame, fractions of the half-size, (49, 2).
_LATTICE = np.stack(np.meshgrid(*(np.linspace(-1.0, 1.0, 7),) * 2), axis=-1).reshape(-1, 2)


@dataclass(frozen=True)
class SupportConfig:
    """Thresholds of the support, containment and floor rules (metres, m², fractions).

    sink / lift: a supported object's bottom lies within [top - sink, top + lift] of its
        supporter's top. footprint_fraction / footprint_margin: share of its footprint that
        must lie inside the supporter's footprint grown by the margin.
    min_support_height: supporters' tops are higher than this above the floor (z = 0).
    same_height: supporter tops closer than this are a tie, broken by the largest base area.
    container_words: labels holding one of these contain things (shelves, cabinets, drawers).
    key_min_area / key_min_height: a root at least this large is furniture, a key entity.
    floor_anchor_radius: an unsupported small object within this horizontal distance of a
        key entity's footprint joins that pillar (module docstring).
    partial_reach: horizontal reach of the partial-supporter rule (module docstring).
    """

    sink: float = 0.06
    lift: float = 0.12
    footprint_fraction: float = 0.6
    footprint_margin: float = 0.05
    min_support_height: float = 0.05
    same_height: float = 0.02
    container_words: tuple[str, ...] = (
        "shelf",
        "shelving",
        "bookcase",
        "cabinet",
        "cupboard",
        "drawer",
        "dresser",
        "wardrobe",
    )
    key_min_area: float = 0.09
    key_min_height: float = 0.35
    floor_anchor_radius: float = 0.5
    partial_reach: float = 1.5

    def __post_init__(self) -> None:
        lengths = (self.sink, self.lift, self.footprint_margin, self.floor_anchor_radius)
        if min(lengths) < 0 or not 0.0 < self.footprint_fraction <= 1.0:
            raise InputError(f"support margins must be >= 0 and the fraction in (0, 1]: {self}")


def is_container(label: str, config: SupportConfig) -> bool:
    """Whether a label names something that holds objects inside it."""
    words = label.lower().replace("_", " ")
    return any(word in words for word in config.container_words)


def footprint_share(inner: Entity, outer: Entity, margin: float) -> float:
    """Share of `inner`'s bird's-eye footprint inside `outer`'s grown by `margin`, in [0, 1]."""
    half = np.array(inner.box.size[:2]) / 2.0
    local = _LATTICE * half
    c, s = np.cos(inner.box.yaw), np.sin(inner.box.yaw)
    points = local @ np.array([[c, s], [-s, c]]) + np.array(inner.box.center[:2])
    return float(np.mean(outer.box.contains_xy(points, -margin)))


def supports(lower: Entity, upper: Entity, config: SupportConfig) -> bool:
    """Whether `lower` supports or contains `upper` (module docstring)."""
    if lower.box.top_z < config.min_support_height:
        return False
    if footprint_share(upper, lower, config.footprint_margin) < config.footprint_fraction:
        return False
    if is_container(lower.label, config):
        centre = np.array(upper.box.center)
        inside = lower.box.contains(centre, -config.footprint_margin)[0]
        if inside and upper.box.bottom_z >= lower.box.bottom_z - config.sink:
            return True
    return _rests_on_top(lower, upper, config)


def _rests_on_top(lower: Entity, upper: Entity, config: SupportConfig) -> bool:
    """The height test: `upper`'s bottom near `lower`'s top, its centroid above it."""
    top, bottom = lower.box.top_z, upper.box.bottom_z
    return top - config.sink <= bottom <= top + config.lift and upper.box.center[2] > top


def _partial_supporter(entities: Sequence[Entity], j: int, config: SupportConfig) -> int | None:
    """The partial-supporter rule (module docstring) for entity j, or None."""
    upper = entities[j]
    if upper.box.bottom_z <= config.min_support_height:
        return None
    xy = np.array(upper.box.center[:2])
    near = [
        (lower.box.horizontal_distance_to(xy), i)
        for i, lower in enumerate(entities)
        if i != j
        and lower.box.top_z >= config.min_support_height
        and is_key_sized(lower.box, config)
        and _rests_on_top(lower, upper, config)
    ]
    near = [(d, i) for d, i in near if d <= config.partial_reach]
    return min(near)[1] if near else None


def _resting_height(lower: Entity, upper: Entity, config: SupportConfig) -> float:
    """Height of the surface `upper` rests on: `lower`'s top, or for an object held inside a
    container, the container's bottom (the shelf board is not mapped)."""
    if is_container(lower.label, config) and upper.box.bottom_z < lower.box.top_z - config.sink:
        return min(upper.box.bottom_z, lower.box.top_z)
    return lower.box.top_z


def supporter_of(entities: Sequence[Entity], j: int, config: SupportConfig) -> int | None:
    """Index of entity j's supporter among `entities` (module docstring), or None."""
    upper = entities[j]
    candidates = [
        i for i, lower in enumerate(entities) if i != j and supports(lower, upper, config)
    ]
    if not candidates:
        return _partial_supporter(entities, j, config)
    highest = max(_resting_height(entities[i], upper, config) for i in candidates)
    level = [
        i
        for i in candidates
        if _resting_height(entities[i], upper, config) >= highest - config.same_height
    ]
    on_top = [
        i
        for i in level
        if not any(k != i and supports(entities[i], entities[k], config) for k in level)
    ]
    return max(on_top or level, key=lambda i: (entities[i].box.footprint_area, -i))


def support_parents(entities: Sequence[Entity], config: SupportConfig) -> list[int | None]:
    """For each entity, the index of its supporter (module docstring) or None."""
    return _break_cycles([supporter_of(entities, j, config) for j in range(len(entities))])


def is_key_sized(box: Box3D, config: SupportConfig) -> bool:
    """Whether an object of this box is large enough to be furniture, a key entity by itself."""
    return box.footprint_area >= config.key_min_area or box.size[2] >= config.key_min_height


def _break_cycles(parents: list[int | None]) -> list[int | None]:
    """Cut the support chains that loop (two partial boxes each "on" the other) at the
    entity where the loop is found."""
    parents = list(parents)
    for start in range(len(parents)):
        seen, node = {start}, parents[start]
        while node is not None:
            if node in seen:
                parents[start] = None
                break
            seen.add(node)
            node = parents[node]
    return parents


def bottommost(index: int, parents: Sequence[int | None]) -> int:
    """The bottommost supporter of an entity (itself if nothing supports it)."""
    while parents[index] is not None:
        index = parents[index]  # type: ignore[assignment]
    return index


def group_pillars(
    entities: Sequence[Entity], config: SupportConfig
) -> tuple[list[tuple[int, list[int]]], list[int | None]]:
    """Pillars as (key entity index, member indices) sorted by key index, and each entity's
    supporter (None for roots and floor-rule members)."""
    parents = support_parents(entities, config)
    roots = [i for i in range(len(entities)) if parents[i] is None]
    supporting = {p for p in parents if p is not None}
    keys = [i for i in roots if i in supporting or is_key_sized(entities[i].box, config)]
    members: dict[int, list[int]] = {k: [] for k in keys}
    for i in range(len(entities)):
        if parents[i] is not None:
            members[bottommost(i, parents)].append(i)
    for i in sorted(set(roots) - set(keys)):
        anchor = floor_anchor([entities[k] for k in keys], entities[i], config)
        if anchor is None:
            members[i] = []
        else:
            members[keys[anchor]].append(i)
    return sorted((k, sorted(m)) for k, m in members.items()), parents


def floor_anchor(keys: Sequence[Entity], entity: Entity, config: SupportConfig) -> int | None:
    """Index of the key entity whose footprint is horizontally nearest an unsupported object,
    if within `floor_anchor_radius` (the floor rule), else None."""
    xy = np.array(entity.box.center[:2])
    distances = [(key.box.horizontal_distance_to(xy), k) for k, key in enumerate(keys)]
    near = [(d, k) for d, k in distances if d <= config.floor_anchor_radius]
    return min(near)[1] if near else None
