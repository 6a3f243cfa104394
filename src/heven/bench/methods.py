"""The benchmark's methods: HEVEN and its variants (one search config each) and the oracle.

A new method is one entry of METHODS. "oracle" knows the target (ground truth) and drives the
shortest path: the upper bound (`bench.oracle`). "flat-memory" is the flat-memory baseline of
DESIGN.md (3D-Mem / ConceptGraphs style): the whole object memory shown to the VLM in one call,
its objects visited best score first with no travel cost, the robot waiting for the VLM
before it moves; it runs the same perception, VLM, verification and controller as HEVEN.
"no-memory" is the no-memory baseline (`heven.agent.baselines.no_memory`): no SST and no map,
frontier exploration on the map it builds during the episode, the same on-the-move and
close-range verification, VLM and controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from heven.agent.baselines import NoMemoryConfig
from heven.agent.search import SearchConfig
from heven.core import InputError

#: k that keeps every child: the flat baseline's one scoring call ranks the whole memory.
ALL_CHILDREN = 1_000_000


@dataclass(frozen=True)
class Method:
    """name: as given to --methods. kind: "heven" (the search planner on the SST of depth
    `sst_depth`), "no-memory" (the no-memory planner, `no_memory` its config) or "oracle".
    search: the engine's config (for "no-memory", its verification settings)."""

    name: str
    kind: str
    sst_depth: int = 3
    search: SearchConfig = field(default_factory=SearchConfig)
    description: str = ""
    no_memory: NoMemoryConfig = field(default_factory=NoMemoryConfig)


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("heven", "heven", description="HEVEN: L3 SST, full utility, speculative"),
        Method(
            "heven-blocking",
            "heven",
            search=SearchConfig(speculative=False),
            description="HEVEN waiting for the full pruning before moving",
        ),
        Method("heven-L0", "heven", sst_depth=0, description="HEVEN on a flat object list"),
        Method("heven-L1", "heven", sst_depth=1, description="HEVEN on pillars only"),
        Method("heven-L2", "heven", sst_depth=2, description="HEVEN on areas and pillars"),
        Method(
            "heven-dis",
            "heven",
            search=SearchConfig(strategy="distance"),
            description="traversal by distance only",
        ),
        Method(
            "heven-sc",
            "heven",
            search=SearchConfig(strategy="score"),
            description="traversal by score only",
        ),
        Method(
            "heven-sib",
            "heven",
            search=SearchConfig(strategy="siblings"),
            description="siblings first, no backtracking",
        ),
        Method(
            "flat-memory",
            "heven",
            sst_depth=0,
            search=SearchConfig(k=ALL_CHILDREN, speculative=False, strategy="score"),
            description="baseline: flat memory shown whole to the VLM, blocking, no travel cost",
        ),
        Method(
            "no-memory",
            "no-memory",
            description="baseline: no memory, frontier exploration, verification on the move",
        ),
        Method("oracle", "oracle", description="knows the target, drives the shortest path"),
    )
}


def resolve_methods(names: str | list[str]) -> list[Method]:
    """Methods from a comma-separated string or a list; InputError naming an unknown one."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    if not names:
        raise InputError("no method given (known: " + ", ".join(METHODS) + ")")
    unknown = [n for n in names if n not in METHODS]
    if unknown:
        raise InputError(f"unknown method {unknown[0]!r} (known: {', '.join(METHODS)})")
    return [METHODS[n] for n in dict.fromkeys(names)]
