"""Small hand-made scenes for the MuJoCo world tests, with geometry easy to reason about.

`walled_room(width, depth, furniture=(), objects=())`: one room [0, width] x [0, depth] closed
by four 0.1 m-thick walls on its border (inner faces at 0.05 m and width - 0.05 m, ...).
"""

from __future__ import annotations

from heven.world.scene import Scene, parse_scene

WALL_THICKNESS = 0.1


def box(center, size, yaw=0.0) -> dict:
    return {"center": list(center), "size": list(size), "yaw": yaw}


def walled_room(width: float, depth: float, furniture=(), objects=()) -> Scene:
    corners = [[0.0, 0.0], [width, 0.0], [width, depth], [0.0, depth]]
    names = ("south", "east", "north", "west")
    walls = [
        {"id": name, "a": corners[i], "b": corners[(i + 1) % 4], "thickness": WALL_THICKNESS}
        for i, name in enumerate(names)
    ]
    return parse_scene(
        {
            "id": "walled-room",
            "rooms": [{"id": "room", "type": "office", "polygon": corners}],
            "walls": walls,
            "furniture": list(furniture),
            "objects": list(objects),
        }
    )


def solid(furniture_id: str, center, size, yaw=0.0) -> dict:
    """A solid box with a "top" surface."""
    top = center[2] + size[2] / 2.0
    return {
        "id": furniture_id,
        "category": "cabinet",
        "box": box(center, size, yaw),
        "surfaces": [{"name": "top", "z": top}],
    }


def table(furniture_id: str, center_xy, size) -> dict:
    return {
        "id": furniture_id,
        "category": "dining_table",
        "box": box([*center_xy, size[2] / 2.0], size),
        "shape": "table",
        "surfaces": [{"name": "top", "z": size[2]}],
    }


def resting(object_id: str, xy, size, support: str | None, surface_z: float, yaw=0.0) -> dict:
    """A small object whose box bottom lies on the surface at `surface_z`."""
    return {
        "id": object_id,
        "category": "book",
        "box": box([*xy, surface_z + size[2] / 2.0], size, yaw),
        "support": None if support is None else {"furniture": support, "surface": "top"},
    }
