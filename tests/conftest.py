"""Shared fixtures: small hand-made scenes whose geometry the tests can reason about by hand.

`two_rooms` (and `two_rooms_data`, the same as a dict to alter): a 4 m x 3 m kitchen (x 0-4)
and a 5 m x 3 m living room (x 4-9) joined by a 1 m door at (4, 1.5); a table in the kitchen
carrying a brown wallet and a cup, a shelf against the living room's east wall holding a black
wallet on its lower level. `make_room`: a factory of one-room scenes.
"""

from __future__ import annotations

import copy
import math

import pytest

from heven.world.scene import Scene, parse_scene


def box(center, size, yaw=0.0):
    return {"center": list(center), "size": list(size), "yaw": yaw}


def rectangle(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def outer_walls(x0, y0, x1, y1, prefix="w"):
    corners = rectangle(x0, y0, x1, y1)
    return [
        {"id": f"{prefix}{i}", "a": corners[i], "b": corners[(i + 1) % 4], "thickness": 0.1}
        for i in range(4)
    ]


def _empty_room(width=6.0, depth=4.0, walls=(), furniture=(), objects=(), meta=None) -> Scene:
    """One room [0, width] x [0, depth] with extra `walls`, `furniture` and `objects` dicts."""
    return parse_scene(
        {
            "id": "empty-room",
            "meta": meta or {},
            "rooms": [{"id": "room", "type": "office", "polygon": rectangle(0, 0, width, depth)}],
            "walls": list(walls),
            "furniture": list(furniture),
            "objects": list(objects),
        }
    )


TABLE = {
    "id": "table",
    "category": "dining_table",
    "room": "kitchen",
    "box": box((2.0, 1.5, 0.375), (1.2, 0.8, 0.75)),
    "shape": "table",
    "surfaces": [{"name": "top", "z": 0.75}],
}

SHELF = {
    "id": "shelf",
    "category": "shelving_unit",
    "room": "living",
    "box": box((8.7, 1.5, 0.9), (0.4, 1.2, 1.8)),
    "shape": "shelf",
    "container": "shelves",
    "surfaces": [
        {"name": "level0", "z": 0.4, "relation": "in", "clearance": 0.45},
        {"name": "level1", "z": 0.9, "relation": "in", "clearance": 0.45},
        {"name": "top", "z": 1.8},
    ],
}

BROWN_WALLET = {
    "id": "wallet-brown",
    "category": "wallet",
    "attributes": {"color": "brown", "material": "leather", "detail": "with a zip"},
    "box": box((2.0, 1.5, 0.765), (0.11, 0.09, 0.03)),
    "support": {"furniture": "table", "relation": "on", "surface": "top"},
    "room": "kitchen",
}

BLACK_WALLET = {
    "id": "wallet-black",
    "category": "wallet",
    "attributes": {"color": "black", "material": "canvas", "detail": "with a logo"},
    "box": box((8.7, 1.2, 0.415), (0.11, 0.09, 0.03)),
    "support": {"furniture": "shelf", "relation": "in", "surface": "level0"},
    "room": "living",
}

CUP = {
    "id": "cup",
    "category": "cup",
    "box": box((2.3, 1.3, 0.8), (0.08, 0.08, 0.1)),
    "support": {"furniture": "table", "relation": "on", "surface": "top"},
    "room": "kitchen",
}


def _two_rooms_data() -> dict:
    return {
        "id": "two-rooms",
        "meta": {},
        "rooms": [
            {"id": "kitchen", "type": "kitchen", "polygon": rectangle(0, 0, 4, 3)},
            {"id": "living", "type": "living_room", "polygon": rectangle(4, 0, 9, 3)},
        ],
        "walls": [
            *outer_walls(0, 0, 9, 3),
            {"id": "inner-south", "a": [4, 0], "b": [4, 1.0], "thickness": 0.1},
            {"id": "inner-north", "a": [4, 2.0], "b": [4, 3], "thickness": 0.1},
        ],
        "doors": [
            {
                "id": "door",
                "rooms": ["kitchen", "living"],
                "center": [4, 1.5],
                "width": 1.0,
                "yaw": math.pi / 2,
            }
        ],
        "furniture": [dict(TABLE), dict(SHELF)],
        "objects": [dict(BROWN_WALLET), dict(BLACK_WALLET), dict(CUP)],
    }


@pytest.fixture
def two_rooms_data() -> dict:
    """The `two_rooms` scene as a fresh plain dict, to be altered by a test before parsing."""
    return copy.deepcopy(_two_rooms_data())


@pytest.fixture
def two_rooms() -> Scene:
    return parse_scene(_two_rooms_data())


@pytest.fixture
def make_room():
    """`make_room(width=6, depth=4, walls=(), furniture=(), objects=(), meta=None) -> Scene`:
    one room [0, width] x [0, depth] with the given extra element dicts."""
    return _empty_room
