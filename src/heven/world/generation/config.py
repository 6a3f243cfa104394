"""Configuration of the scene generator: frozen dataclasses with documented defaults.

Lengths in metres. `(low, high)` pairs are uniform ranges drawn per scene (or per room).
Invalid values raise `ConfigError` when the config is made.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from heven.core import ConfigError


def _check_range(name: str, value: tuple[float, float], low: float = 0.0) -> None:
    if len(value) != 2 or not (low <= value[0] <= value[1]):
        raise ConfigError(f"{name} must be a (low, high) pair with {low} <= low <= high: {value}")


@dataclass(frozen=True)
class PlacementConfig:
    """What both suites share: furniture spacing, object placement, checks.

    wall_thickness, wall_height: of every wall.
    furniture_gap: free space between a piece of furniture and a wall or another piece.
    front_clearance: depth of the free access zone in front of every piece (no other furniture
        there), so that the robot (0.25 m radius) can come up to it.
    center_clearance: free margin all around a free-standing piece (coffee, dining table).
    door_clearance: depth, on both sides of a door, of the zone kept free of furniture.
    door_width: (low, high) clear width of a door.
    instances_per_category: instances of each of the ten target categories (multi-room).
    target_reach: a target object's centre lies within this horizontal distance of a cell
        where the robot can stand (in the free space connected to every room), so that a
        search can end within the 1 m success radius.
    surface_margin: an object's footprint stays this far inside its surface's edge.
    object_gap: minimum gap between two objects' footprints on a surface.
    clutter: whether to dress furniture with non-target objects (cups, plants, lamps, ...).
    clutter_density: mean clutter items per m² of surface (None: the data file's value).
    robot_radius, nav_resolution: for the reachability check on the navigation grid.
    settle: drop the objects in MuJoCo (`heven.world.physics.settle_objects`) after placing
        them analytically, when that module is available.
    max_attempts: layouts tried before giving up with an error.
    """

    wall_thickness: float = 0.1
    wall_height: float = 2.5
    furniture_gap: float = 0.05
    front_clearance: float = 0.75
    center_clearance: float = 0.8
    door_clearance: float = 1.0
    door_width: tuple[float, float] = (0.9, 1.0)
    instances_per_category: int = 5
    target_reach: float = 0.9
    surface_margin: float = 0.02
    object_gap: float = 0.01
    clutter: bool = True
    clutter_density: float | None = None
    robot_radius: float = 0.25
    nav_resolution: float = 0.05
    settle: bool = True
    max_attempts: int = 25

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple):
                _check_range(f.name, value)
            elif isinstance(value, bool) or value is None:
                continue
            elif isinstance(value, int | float) and value < 0:
                raise ConfigError(f"{f.name} must be >= 0 (got {value})")
        if self.instances_per_category < 1:
            raise ConfigError("instances_per_category must be >= 1")
        if self.max_attempts < 1:
            raise ConfigError("max_attempts must be >= 1")
        if self.door_width[0] <= 2 * self.robot_radius:
            raise ConfigError("doors must be wider than the robot")


@dataclass(frozen=True)
class MultiRoomConfig(PlacementConfig):
    """The multi-room suite: homes of `min_rooms` (>= 2)..`max_rooms` rooms (hallway included) no
    larger than `max_extent` x `max_extent`.

    hallway_min_rooms, hallway_p: a home with at least that many rooms is laid out along a
        hallway with probability hallway_p, otherwise by recursive splitting.
    hallway_width: (low, high) corridor width.
    side_depth: (low, high) depth of the rooms on each side of the hallway.
    min_room_side: no room is narrower than this.
    split_room_area: (low, high) m² per room of a split-layout home.
    door_corner_margin: a door keeps this far from the ends of its wall.
    extra_door_p: chance of an extra door between two neighbouring rooms.
    """

    min_rooms: int = 3
    max_rooms: int = 8
    max_extent: float = 20.0
    hallway_min_rooms: int = 4
    hallway_p: float = 0.8
    hallway_width: tuple[float, float] = (1.5, 1.9)
    side_depth: tuple[float, float] = (3.4, 5.2)
    min_room_side: float = 2.6
    split_room_area: tuple[float, float] = (11.0, 20.0)
    door_corner_margin: float = 0.25
    extra_door_p: float = 0.3

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 2 <= self.min_rooms <= self.max_rooms:
            raise ConfigError(
                f"need 2 <= min_rooms <= max_rooms (got {self.min_rooms}, {self.max_rooms})"
            )
        if not 0.0 <= self.hallway_p <= 1.0 or not 0.0 <= self.extra_door_p <= 1.0:
            raise ConfigError("hallway_p and extra_door_p are probabilities in [0, 1]")


@dataclass(frozen=True)
class SingleRoomConfig(PlacementConfig):
    """The single-room suite: one room whose object count and spatial entropy are set
    independently.

    object_count: number of target-category objects (all ten categories; each gets
        object_count // 10 instances and the first object_count % 10 categories, in
        heven.core.TARGET_CATEGORIES order, one more). None: drawn per scene from
        object_count_range (in steps of 10).
    spatial_entropy: target normalized spatial entropy in [0, 1] (see
        heven.world.generation.entropy). None: drawn per scene from spatial_entropy_range.
    entropy_cell: side of the grid cells over which the entropy is measured.
    room_width, room_depth: (low, high) of the room.
    """

    object_count: int | None = 50
    spatial_entropy: float | None = 0.7
    object_count_range: tuple[float, float] = (20, 100)
    spatial_entropy_range: tuple[float, float] = (0.0, 1.0)
    entropy_cell: float = 1.0
    room_width: tuple[float, float] = (7.0, 8.5)
    room_depth: tuple[float, float] = (5.5, 7.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.object_count is not None and self.object_count < 10:
            raise ConfigError(
                f"object_count must be >= 10 (one per category), got {self.object_count}"
            )
        if self.spatial_entropy is not None and not 0.0 <= self.spatial_entropy <= 1.0:
            raise ConfigError(f"spatial_entropy must be in [0, 1], got {self.spatial_entropy}")
        if self.entropy_cell <= 0:
            raise ConfigError("entropy_cell must be > 0")
