"""Hand-made spatial semantic trees for search tests, built through `heven.agent.sst`'s model.

`home_tree()` is a three-room home (L3) on an 8 m x 6 m floor:

    bedroom    area b.1 "bedside":  pillar:1 nightstand (1, 1), pillar:2 bed (1, 5),
                                    pillar:3 chair (3, 5)
               area b.2 "study":    pillar:4 desk (3, 1), pillar:5 shelf (3, 3)
    living     area l.1 "lounge":   pillar:6 sofa (6, 1), pillar:7 tv_stand (7, 5)
    kitchen    area k.1 "cooking":  pillar:8 counter (6, 3.5)

Captions are the room and area names; each pillar has one member (a plain object), so a
pillar's `describe` text is "<key>: <member>", a room's or area's "<name> with <members>".
"""

from __future__ import annotations

import numpy as np

from heven.agent.sst.model import SST, Entity, SSTNode, reach_key
from heven.core import Box3D

PILLARS = {
    "pillar:1": ("nightstand", (1.0, 1.0), "area:b.1", "lamp"),
    "pillar:2": ("bed", (1.0, 5.0), "area:b.1", "pillow"),
    "pillar:3": ("chair", (3.0, 5.0), "area:b.1", "towel"),
    "pillar:4": ("desk", (3.0, 1.0), "area:b.2", "pen"),
    "pillar:5": ("shelf", (3.0, 3.0), "area:b.2", "vase"),
    "pillar:6": ("sofa", (6.0, 1.0), "area:l.1", "cushion"),
    "pillar:7": ("tv_stand", (7.0, 5.0), "area:l.1", "remote_control"),
    "pillar:8": ("counter", (6.0, 3.5), "area:k.1", "mug"),
}
AREAS = {
    "area:b.1": ("room:b", "bedside"),
    "area:b.2": ("room:b", "study"),
    "area:l.1": ("room:l", "lounge"),
    "area:k.1": ("room:k", "cooking"),
}
ROOMS = {"room:b": "bedroom", "room:l": "living room", "room:k": "kitchen"}


def entity(entity_id: str, label: str, xy, size=(0.4, 0.4, 0.5)) -> Entity:
    box = Box3D((xy[0], xy[1], size[2] / 2), size)
    return Entity(entity_id, label, {}, box, np.ones(4, np.float32) / 2.0, 1.0, 3)


def home_tree(reach: dict | None = None) -> SST:
    """The L3 home above; `reach` maps (a, b) sibling pairs to edge lengths (m)."""
    nodes = {SST.ROOT: SSTNode(SST.ROOT, "root", None, [], "", np.zeros(2))}
    for room, caption in ROOMS.items():
        nodes[room] = SSTNode(room, "room", SST.ROOT, [], caption, np.zeros(2))
        nodes[SST.ROOT].children.append(room)
    for area, (room, caption) in AREAS.items():
        nodes[area] = SSTNode(area, "area", room, [], caption, np.zeros(2))
        nodes[room].children.append(area)
    for pillar, (label, xy, area, member) in PILLARS.items():
        number = pillar.split(":")[1]
        key = entity(f"object:{number}", label, xy)
        members = [entity(f"object:{number}0", member, xy, (0.1, 0.1, 0.1))]
        nodes[pillar] = SSTNode(pillar, "pillar", area, [], "", np.array(xy), key, members)
        nodes[area].children.append(pillar)
    for node_id in [*AREAS, *ROOMS]:  # centres: mean of the pillars below
        node = nodes[node_id]
        leaves = [n for n in PILLARS if _under(nodes, n, node_id)]
        node.center = np.mean([nodes[leaf].center for leaf in leaves], axis=0)
    edges = {reach_key(a, b): d for (a, b), d in (reach or {}).items()}
    return SST(nodes, 3, edges)


def _under(nodes, node_id: str, ancestor: str) -> bool:
    while node_id is not None:
        if node_id == ancestor:
            return True
        node_id = nodes[node_id].parent
    return False


def flat_tree() -> SST:
    """The same home's key entities and members as an L0 flat object list."""
    nodes = {SST.ROOT: SSTNode(SST.ROOT, "root", None, [], "", np.zeros(2))}
    for pillar, (label, xy, _, member) in PILLARS.items():
        number = pillar.split(":")[1]
        for object_id, name in ((f"object:{number}", label), (f"object:{number}0", member)):
            nodes[object_id] = SSTNode(
                object_id, "object", SST.ROOT, [], "", np.array(xy), entity(object_id, name, xy)
            )
            nodes[SST.ROOT].children.append(object_id)
    return SST(nodes, 0)
