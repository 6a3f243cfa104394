"""Hand-made object maps for SST tests, on an analytic two-room floor grid.

The grid: 8 m x 4 m at 0.1 m, a wall at x = 4 m with a 1 m door at y 1.5-2.5 m; room 1 west
(x < 4), room 2 east. Embeddings are 8-d unit vectors: "sleep" things near e0, "work" things
near e1, small objects near e2 (the mug apart), so clustering by meaning is known by construction.
"""

from __future__ import annotations

import numpy as np
import pytest

from heven.agent.mapping.rooms import segment_rooms
from heven.agent.sst.model import Entity
from heven.core import Box3D, CameraIntrinsics, Caption, Frame, Usage
from heven.core.grid import FloorGrid

RESOLUTION = 0.1
CAPTION_USAGE = Usage(input_tokens=10, output_tokens=3, latency_s=0.5)


def unit(*weights: float) -> np.ndarray:
    vector = np.zeros(8, np.float32)
    vector[: len(weights)] = weights
    return (vector / np.linalg.norm(vector)).astype(np.float32)


SLEEP, WORK, SMALL, MUG = unit(1, 0.1), unit(0.1, 1), unit(0, 0, 1), unit(0, 0, 0.3, 0, 0, 1)


def entity(
    n: int, label: str, center, size, embedding=SMALL, attributes=None, yaw: float = 0.0
) -> Entity:
    return Entity(
        id=f"object:{n}",
        label=label,
        attributes=dict(attributes or {}),
        box=Box3D(tuple(map(float, center)), tuple(map(float, size)), yaw),
        embedding=embedding,
        confidence=0.9,
        n_views=3,
    )


class EchoVLM:
    """A VLM whose caption joins the children's texts with " | ", each call costing
    CAPTION_USAGE; it counts its caption calls."""

    def __init__(self) -> None:
        self.captions = 0

    def caption(self, children):
        self.captions += 1
        return Caption(" | ".join(children), CAPTION_USAGE)

    def parse_query(self, query):  # pragma: no cover - not used by the SST
        raise NotImplementedError

    def score(self, query, candidates):  # pragma: no cover
        raise NotImplementedError

    def verify(self, query, view):  # pragma: no cover
        raise NotImplementedError


def two_room_free() -> np.ndarray:
    """(40, 80) free mask of the two-room floor, furniture not marked (cells, 0.1 m)."""
    free = np.ones((40, 80), bool)
    free[[0, -1], :] = False
    free[:, [0, -1]] = False
    free[:, 40] = False
    free[15:25, 40] = True  # the door
    return free


@pytest.fixture
def grid() -> FloorGrid:
    return FloorGrid(two_room_free(), (0.0, 0.0), RESOLUTION)


@pytest.fixture
def rooms():
    return segment_rooms(two_room_free(), np.zeros(2), RESOLUTION)


def bedroom_and_office() -> list[Entity]:
    """Room 1 (west): a bed (1) with a book (2) and a pillow (3) on it and a phone (13) on the
    book; a night stand (4) with a lamp (5); a desk (6) across the room with a bag (7); a
    shelf (8) holding a red mug (9) on a middle board. Room 2 (east): a sofa (10), a backpack
    on the floor beside it (11), a lone shoe in the open (12)."""
    return [
        entity(1, "bed", (1.2, 1.2, 0.25), (2.0, 1.6, 0.5), SLEEP),
        entity(2, "book", (1.0, 1.0, 0.52), (0.2, 0.15, 0.04)),
        entity(3, "pillow", (1.6, 1.4, 0.56), (0.4, 0.3, 0.12)),
        entity(4, "nightstand", (2.6, 0.5, 0.3), (0.4, 0.4, 0.6), SLEEP),
        entity(5, "lamp", (2.6, 0.5, 0.75), (0.15, 0.15, 0.3)),
        entity(6, "desk", (1.0, 3.5, 0.375), (1.2, 0.6, 0.75), WORK),
        entity(7, "bag", (0.9, 3.5, 0.85), (0.3, 0.2, 0.2)),
        entity(8, "shelving_unit", (3.7, 3.6, 0.9), (0.8, 0.35, 1.8), WORK),
        entity(9, "mug", (3.7, 3.6, 0.95), (0.08, 0.08, 0.1), MUG, {"color": "red"}),
        entity(10, "sofa", (6.0, 3.4, 0.4), (2.0, 0.8, 0.8), SLEEP),
        entity(11, "backpack", (7.2, 3.4, 0.15), (0.3, 0.2, 0.3)),
        entity(12, "shoe", (6.0, 1.0, 0.05), (0.25, 0.1, 0.1)),
        entity(13, "phone", (1.0, 1.0, 0.555), (0.07, 0.12, 0.01)),
    ]


def camera_frame(position, yaw: float, depth: float | np.ndarray = 20.0) -> Frame:
    """A 64 x 48 frame (90 degree field of view) from a level camera at `position` (3,) facing
    `yaw`; `depth` is the measured depth everywhere (or a (48, 64) image)."""
    c, s = np.cos(yaw), np.sin(yaw)
    forward, right, down = np.array([c, s, 0.0]), np.array([s, -c, 0.0]), np.array([0, 0, -1.0])
    transform = np.eye(4)
    transform[:3, :3] = np.column_stack([right, down, forward])
    transform[:3, 3] = position
    image = np.broadcast_to(np.asarray(depth, np.float32), (48, 64)).copy()
    return Frame(0.0, image, CameraIntrinsics.from_fov(64, 48, np.pi / 2), transform)
