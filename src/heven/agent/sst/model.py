"""The spatial semantic tree as a hybrid graph (paper Sec. 3.2.1).

Nodes form a tree under `SST.ROOT` (hierarchy edges, parent -> children); reachability edges
join sibling rooms and sibling areas, weighted by the geodesic distance on the agent's floor
grid; pillars have none (the robot judges the way between nearby pillars as it goes).

Node ids are stable across saves and updates: "room:<room id of the segmentation>",
"area:<room>.<k>" (k = 1.. in order of the area's lowest pillar id), "pillar:<key entity's
object id>", "object:<object id>" (L0 leaves). Entity ids are "object:<object id>".
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from heven.core import Box3D, InputError, Usage, listing

NodeKind = Literal["root", "room", "area", "pillar", "object"]
NODE_KINDS: tuple[str, ...] = ("root", "room", "area", "pillar", "object")
LEAF_KINDS: tuple[str, ...] = ("pillar", "object")
#: Objects a room's or area's text lists (`SST.describe`); the others are counted.
SHOWN_OBJECTS = 6


@dataclass
class Entity:
    """One mapped object: a pillar's key entity or one of its members.

    box: world frame; embedding: (D,) float32, unit norm; confidence in [0, 1], lowered while
    the object is in view and not seen (`heven.agent.sst.update`)."""

    id: str
    label: str
    attributes: dict[str, str]
    box: Box3D
    embedding: np.ndarray
    confidence: float
    n_views: int

    def describe(self) -> str:
        """The entity in words: its attributes' values then its label, e.g. "red ceramic mug"."""
        attrs = self.attributes
        words = [attrs.get("color", ""), attrs.get("material", ""), readable(self.label)]
        text = " ".join(word for word in words if word)
        return f"{text} {attrs['detail']}" if attrs.get("detail") else text


def readable(label: str) -> str:
    """A label as words: underscores become spaces ("coffee_table" -> "coffee table")."""
    return label.replace("_", " ")


@dataclass
class SSTNode:
    """One node. center: (2,) world xy, metres (room/area: centroid of its pillars' key
    entities; pillar: key entity box centre; object: box centre). key: the pillar's key entity,
    or the object itself at L0. members: a pillar's supported or contained objects."""

    id: str
    kind: NodeKind
    parent: str | None
    children: list[str]
    caption: str
    center: np.ndarray
    key: Entity | None = None
    members: list[Entity] = field(default_factory=list)


def reach_key(a: str, b: str) -> tuple[str, str]:
    """The key of the undirected reachability edge between nodes `a` and `b`."""
    return (a, b) if a <= b else (b, a)


class SST:
    """A spatial semantic tree of `depth` 0-3.

    depth 0: root -> objects (flat list); 1: root -> pillars; 2: root -> areas -> pillars;
    3: root -> rooms -> areas -> pillars. `reach` maps `reach_key(a, b)` of two sibling rooms
    or areas to their geodesic distance (m). `usage` is what the VLM's captions cost.
    """

    ROOT = "root"

    def __init__(
        self,
        nodes: dict[str, SSTNode],
        depth: int,
        reach: dict[tuple[str, str], float] | None = None,
        usage: Usage | None = None,
    ) -> None:
        if depth not in (0, 1, 2, 3):
            raise InputError(f"SST depth must be 0, 1, 2 or 3 (got {depth})")
        if self.ROOT not in nodes:
            raise InputError("an SST needs a root node")
        self.nodes = nodes
        self.depth = depth
        self.reach = dict(reach or {})
        self.usage = usage or Usage()

    # ----------------------------------------------------------------- navigation

    def node(self, node_id: str) -> SSTNode:
        try:
            return self.nodes[node_id]
        except KeyError:
            raise InputError(f"the SST has no node {node_id!r}") from None

    def children(self, node_id: str) -> list[SSTNode]:
        """The children of a node, in order; children(SST.ROOT) is the top level."""
        return [self.nodes[c] for c in self.node(node_id).children]

    def parent(self, node_id: str) -> SSTNode | None:
        parent = self.node(node_id).parent
        return None if parent is None else self.nodes[parent]

    def siblings(self, node_id: str) -> list[SSTNode]:
        """The other children of the node's parent (none for the root)."""
        parent = self.parent(node_id)
        if parent is None:
            return []
        return [self.nodes[c] for c in parent.children if c != node_id]

    def reach_distance(self, a: str, b: str) -> float:
        """Geodesic weight (m) of the reachability edge between two sibling rooms or areas;
        inf if there is none (pillars, non-siblings, unreachable)."""
        self.node(a), self.node(b)
        return self.reach.get(reach_key(a, b), math.inf)

    def leaves(self, node_id: str = ROOT) -> list[SSTNode]:
        """The pillars (objects at L0) below a node, depth-first in child order."""
        stack, found = [node_id], []
        while stack:
            node = self.node(stack.pop())
            if node.kind in LEAF_KINDS:
                found.append(node)
            stack.extend(reversed(node.children))
        return found

    def of_kind(self, kind: str) -> list[SSTNode]:
        """Every node of one kind, in id order."""
        return [n for _, n in sorted(self.nodes.items()) if n.kind == kind]

    def entities(self) -> list[Entity]:
        """Every mapped object: key entities and members of the leaves."""
        found = []
        for leaf in self.leaves():
            found += ([leaf.key] if leaf.key is not None else []) + leaf.members
        return found

    # ----------------------------------------------------------------- text

    def describe(self, node_id: str) -> str:
        """The candidate text shown to the VLM. A room or area: its caption (the VLM's summary
        of its furniture) "with" the objects its pillars hold now (`objects_in`; at most
        `SHOWN_OBJECTS`, then "and N more"), e.g. "sofa, tv stand with newspaper, remote
        control". A pillar: "<key label>: <member descriptions>"; an L0 object "<label>
        (<attributes>)"."""
        node = self.node(node_id)
        if node.kind == "root":
            return node.caption
        if node.kind in ("room", "area"):
            objects = self.objects_in(node_id)
            if not objects:
                return node.caption
            shown = listing(objects, SHOWN_OBJECTS)
            return f"{node.caption} with {shown}" if node.caption else shown
        if node.key is None:
            raise InputError(f"leaf {node_id!r} has no key entity")
        if node.kind == "object":
            values = ", ".join(v for _, v in sorted(node.key.attributes.items()) if v)
            label = readable(node.key.label)
            return f"{label} ({values})" if values else label
        members = ", ".join(member.describe() for member in node.members)
        label = readable(node.key.label)
        return f"{label}: {members}" if members else label

    def objects_in(self, node_id: str) -> list[str]:
        """The descriptions of the members of the pillars below a node, each once, in tree
        order."""
        members = (m.describe() for leaf in self.leaves(node_id) for m in leaf.members)
        return list(dict.fromkeys(members))

    # ----------------------------------------------------------------- editing

    def copy(self) -> SST:
        """A deep copy."""
        return SST(copy.deepcopy(self.nodes), self.depth, dict(self.reach), self.usage)

    def remove_leaves(self, ids: Iterable[str]) -> SST:
        """A copy without those pillars (objects at L0); rooms and areas left without children
        go too, with their reachability edges."""
        result = self.copy()
        for leaf_id in ids:
            if result.node(leaf_id).kind not in LEAF_KINDS:
                raise InputError(f"{leaf_id!r} is not a pillar or an object")
            result.detach(leaf_id)
        return result

    def add(self, node: SSTNode, parent: str) -> str:
        """Put `node` in the tree as the last child of `parent`; its id."""
        if node.id in self.nodes:
            raise InputError(f"the SST already has a node {node.id!r}")
        node.parent = parent
        self.node(parent).children.append(node.id)
        self.nodes[node.id] = node
        return node.id

    def detach(self, node_id: str) -> None:
        """Remove a node and its subtree in place, then its ancestors left childless."""
        node = self.node(node_id)
        if node.parent is None:
            raise InputError("the root cannot be removed")
        gone, stack = set(), [node_id]
        while stack:
            current = self.nodes.pop(stack.pop())
            gone.add(current.id)
            stack.extend(current.children)
        self.reach = {k: v for k, v in self.reach.items() if not gone & set(k)}
        parent = self.nodes[node.parent]
        parent.children.remove(node_id)
        if not parent.children and parent.id != self.ROOT:
            self.detach(parent.id)

    # ----------------------------------------------------------------- files and figures

    def save(self, path) -> None:
        """Write the tree to `path` atomically (`heven.agent.sst.io`)."""
        from heven.agent.sst.io import save_sst

        save_sst(self, path)

    @classmethod
    def load(cls, path) -> SST:
        """Read a tree written by `save`; InputError for a corrupted or future-version file."""
        from heven.agent.sst.io import load_sst

        return load_sst(path)

    def size_bytes(self) -> int:
        """Bytes the tree takes on disk."""
        from heven.agent.sst.io import encode_sst

        return len(encode_sst(self))

    def stats(self) -> dict:
        """Counts, size and VLM cost: rooms, areas, pillars, objects (L0 leaves), members,
        entities, reach_edges, depth, size_mb, caption_tokens."""
        counts = {kind: 0 for kind in NODE_KINDS[1:]}
        for node in self.nodes.values():
            if node.kind != "root":
                counts[node.kind] += 1
        return {
            "depth": self.depth,
            "rooms": counts["room"],
            "areas": counts["area"],
            "pillars": counts["pillar"],
            "objects": counts["object"],
            "members": sum(len(n.members) for n in self.nodes.values()),
            "entities": len(self.entities()),
            "reach_edges": len(self.reach),
            "size_mb": self.size_bytes() / 1e6,
            "caption_tokens": self.usage.input_tokens + self.usage.output_tokens,
        }
