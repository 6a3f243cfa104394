"""The agent's own maps, built from depth: occupancy and traversability, frontiers, rooms, and
the frontier exploration loop that builds them (`heven.agent.mapping.explore.explore`, not
re-exported here, so that the name `explore` stays the module)."""

from heven.agent.mapping.explore import ExplorationResult, ExploreConfig
from heven.agent.mapping.frontiers import Frontier, FrontierConfig, find_frontiers, select_frontier
from heven.agent.mapping.occupancy import OccupancyConfig, OccupancyMap
from heven.agent.mapping.rooms import Room, RoomConfig, RoomMap, segment_rooms

__all__ = [
    "ExplorationResult",
    "ExploreConfig",
    "Frontier",
    "FrontierConfig",
    "OccupancyConfig",
    "OccupancyMap",
    "Room",
    "RoomConfig",
    "RoomMap",
    "find_frontiers",
    "segment_rooms",
    "select_frontier",
]
