"""The tree-of-thought engine (paper Sec. 3.3): logical breadth-first pruning of the SST,
physical depth-first traversal with the utility U(v) = s_v / (1 + lambda d), on-the-move and
close-range verification, and the planner that runs them in `heven.agent.runtime`."""

from heven.agent.search.config import STRATEGIES, SearchConfig
from heven.agent.search.planner import Decision, SearchPlanner
from heven.agent.search.pruning import Pruned, prune
from heven.agent.search.sightings import Sighting, sightings
from heven.agent.search.traversal import Choice, Traversal

__all__ = [
    "STRATEGIES",
    "Choice",
    "Decision",
    "Pruned",
    "SearchConfig",
    "SearchPlanner",
    "Sighting",
    "Traversal",
    "prune",
    "sightings",
]
