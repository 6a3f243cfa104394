"""How well an SST recovered a scene's support structure and rooms (issue 5).

Matching: each SST entity (key entity or member) is matched to at most one scene element
(furniture or small object) by `eval_perception.match_objects`: same category, and 3D box
IoU >= 0.1 or the entity's centre inside the element's box grown by 0.1 m; greedy by IoU.

Support. The truth's relations are the scene's `support` fields (furniture -> small object;
an imported ProcTHOR or AI2-THOR house carries them from the house file's receptacles). The
SST's relations are recomputed from its entities with the builder's support rule. The scene
records only furniture -> object (an object on a plate is recorded on the plate's furniture),
while the SST's support chains may pass through other objects and, in imported houses, through
furniture standing on furniture (a counter slab on cabinets, a drawer on a drawer). So the
SST's supporter of an object is the first entity down its chain that matched a piece of the
scene's furniture (the bottommost supporter when none did; it counts as wrong). Precision:
among the SST's relations whose supported entity matched a scene small object, the share whose
supporter is that object's true furniture. Recall: among the truth's relations whose two ends
were both matched (perception found them), the share the SST holds; `recall_all` divides by
every truth relation instead. The truth relations not held are split into `missed`:
"object_undetected" (the object matched no entity; of them `object_undetected_in` were held
inside furniture, a drawer, cabinet or shelf, and `object_undetected_thin` are thinner than
`THIN` = 2 cm, pens, pencils, credit cards), "furniture_undetected" (the object was found, its
furniture was not) and "wrong_supporter" (both found, the SST holds another supporter).
`wrong` lists the SST relations judged wrong: the object's category, its true furniture's
category ("floor" when it has none) and the SST supporter's label ("(unmatched)" when that
entity matched nothing in the scene).

Pillar purity: over the members (matched to a small object) of pillars whose key entity
matched a piece of furniture, the share whose true support is the pillar's furniture: its key
entity or a member that matched furniture (a counter slab resting on the cabinet that keys
the pillar).
Room / area assignment accuracy: over pillars whose key entity matched furniture with a room,
the share whose true room is the majority true room of their SST room (area).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from heven.agent.mapping.explore import ExplorationResult, ExploreConfig
from heven.agent.sst.build import SSTConfig, build_sst
from heven.agent.sst.model import SST, Entity
from heven.agent.sst.support import bottommost, support_parents
from heven.bench.eval_perception import PerceptionEvalConfig, match_objects
from heven.bench.explore_run import explore_scene
from heven.core import VLM, Box3D
from heven.world.scene import Scene

THIN = 0.02
"""m: a small object whose smallest side is below this is "thin" in the miss counts."""


@dataclass(frozen=True, slots=True)
class _Element:
    id: str
    category: str
    box: Box3D
    furniture: bool
    room: str | None
    support: str | None


def _elements(scene: Scene) -> list[_Element]:
    elements = [
        _Element(f.id, f.category, f.box.to_box(), True, f.room, None) for f in scene.furniture
    ]
    for o in scene.objects:
        support = o.support.furniture if o.support is not None else None
        elements.append(_Element(o.id, o.category, o.box.to_box(), False, o.room, support))
    return elements


def _ratio(numerator: int, denominator: int) -> float | None:
    return numerator / denominator if denominator else None


def match_entities(scene: Scene, entities: Sequence[Entity]) -> dict[str, _Element]:
    """Entity id -> the scene element it matched (module docstring)."""
    elements = _elements(scene)
    matches = match_objects(elements, list(entities), PerceptionEvalConfig())  # type: ignore[arg-type]
    return {entities[j].id: elements[i] for i, j, _ in matches}


def evaluate_support(scene: Scene, sst: SST, config: SSTConfig | None = None) -> dict:
    """Support precision, recall and recall_all with their counts, and why the truth
    relations not held were missed (module docstring)."""
    config = config or SSTConfig()
    entities = sst.entities()
    matched = match_entities(scene, entities)
    parents = support_parents(entities, config.support)
    predicted: dict[str, str] = {}  # supported entity id -> its supporter (module docstring)
    for j, parent in enumerate(parents):
        if parent is not None:
            predicted[entities[j].id] = entities[
                _furniture_supporter(j, parents, entities, matched)
            ].id
    categories = {f.id: f.category for f in scene.furniture}
    labels = {e.id: e.label for e in entities}
    judged = correct = 0
    wrong = []
    for child, supporter in predicted.items():
        truth = matched.get(child)
        if truth is None or truth.furniture:
            continue
        judged += 1
        found = matched.get(supporter)
        if found is not None and found.id == truth.support:
            correct += 1
            continue
        wrong.append(
            {
                "object": truth.category,
                "truth": categories.get(truth.support, "floor"),  # type: ignore[arg-type]
                "sst": labels[supporter] + ("" if found is not None else " (unmatched)"),
            }
        )
    by_element = {e.id: entity_id for entity_id, e in matched.items()}
    relations = [o for o in scene.objects if o.support is not None]
    detected = [o for o in relations if o.id in by_element and o.support.furniture in by_element]
    held = sum(predicted.get(by_element[o.id]) == by_element[o.support.furniture] for o in detected)
    missed = Counter()
    for o in relations:
        if o.id not in by_element:
            missed["object_undetected"] += 1
            missed["object_undetected_in"] += o.support.relation == "in"
            missed["object_undetected_thin"] += min(o.box.size) < THIN
        elif o.support.furniture not in by_element:
            missed["furniture_undetected"] += 1
        elif predicted.get(by_element[o.id]) != by_element[o.support.furniture]:
            missed["wrong_supporter"] += 1
    kinds = (
        "object_undetected",
        "object_undetected_in",
        "object_undetected_thin",
        "furniture_undetected",
        "wrong_supporter",
    )
    return {
        "relations_truth": len(relations),
        "relations_detected": len(detected),
        "relations_predicted": judged,
        "precision": _ratio(correct, judged),
        "recall": _ratio(held, len(detected)),
        "recall_all": _ratio(held, len(relations)),
        "correct": correct,
        "held": held,
        "missed": {kind: missed[kind] for kind in kinds},
        "wrong": wrong,
    }


def _furniture_supporter(
    index: int, parents: Sequence[int | None], entities: Sequence[Entity], matched: dict
) -> int:
    """The first supporter down entity `index`'s chain that matched scene furniture, else its
    bottommost supporter."""
    node = parents[index]
    while node is not None:
        truth = matched.get(entities[node].id)
        if truth is not None and truth.furniture:
            return node
        node = parents[node]
    return bottommost(index, parents)


def _majority_accuracy(groups: dict[str, list[str]]) -> tuple[int, int]:
    """(pillars in their group's majority true room, pillars) over groups of true rooms."""
    hits = total = 0
    for true_rooms in groups.values():
        hits += Counter(true_rooms).most_common(1)[0][1]
        total += len(true_rooms)
    return hits, total


def evaluate_sst(scene: Scene, sst: SST, config: SSTConfig | None = None) -> dict:
    """Support, pillar purity, room and area assignment accuracy, and the tree's stats."""
    matched = match_entities(scene, sst.entities())
    pure = members = 0
    by_room: dict[str, list[str]] = {}
    by_area: dict[str, list[str]] = {}
    for pillar in sst.of_kind("pillar"):
        key = matched.get(pillar.key.id) if pillar.key is not None else None
        if key is None or not key.furniture:
            continue
        furniture = {key.id} | {
            matched[m.id].id for m in pillar.members if m.id in matched and matched[m.id].furniture
        }
        for member in pillar.members:
            truth = matched.get(member.id)
            if truth is not None and not truth.furniture:
                members += 1
                pure += truth.support in furniture
        if key.room is None:
            continue
        area = sst.parent(pillar.id)
        if area is not None and area.kind == "area":
            by_area.setdefault(area.id, []).append(key.room)
            room = sst.parent(area.id)
            if room is not None and room.kind == "room":
                by_room.setdefault(room.id, []).append(key.room)
    room_hits, room_total = _majority_accuracy(by_room)
    area_hits, area_total = _majority_accuracy(by_area)
    return {
        "support": evaluate_support(scene, sst, config),
        "pillar_purity": _ratio(pure, members),
        "pillar_members_judged": members,
        "room_accuracy": _ratio(room_hits, room_total),
        "area_accuracy": _ratio(area_hits, area_total),
        "keyless_pillars": sum(p.key is None for p in sst.of_kind("pillar")),
        "levels": sst.depth,
        "stats": sst.stats(),
    }


def build_scene_sst(
    scene: Scene,
    seed: int,
    vlm: VLM,
    config: SSTConfig | None = None,
    explore_config: ExploreConfig | None = None,
) -> tuple[SST, ExplorationResult]:
    """Explore the scene (`explore_run.explore_scene`), then build its SST on the agent's
    own floor grid and rooms."""
    explore_config = explore_config or ExploreConfig()
    result, object_map = explore_scene(scene, seed, explore_config)
    grid = result.map.to_floor_grid(explore_config.planning_radius)
    return build_sst(object_map, grid, result.rooms, vlm, config), result
