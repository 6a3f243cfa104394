"""Furniture placement in one rectangular room.

Every piece is axis-aligned (yaw a multiple of 90 degrees). A "wall" piece stands with its
back against one of the room's walls, facing into the room; a "center" piece stands free.
Each piece has a body (its footprint) and an access zone: for a wall piece the strip of
`front_clearance` in front of it, for a free-standing one a ring of `center_clearance` around
it. A new piece is accepted only if

* its body stays `furniture_gap` clear of the walls and of every other body,
* its body is outside every other piece's access zone and its access zone holds no other body,
* its body is outside the keep-out zone of every door of the room (`door_clearance` deep on
  both sides, 0.2 m wider than the door on each side),
* its access zone lies inside the room.

So the robot can always come up to the front of every piece, doors are never blocked, and the
pieces do not overlap. Whether the free space still connects all doors is checked afterwards
on the navigation grid (`heven.world.generation.scenes`), which drops pieces until it does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heven.world.assets import AssetCatalogue
from heven.world.generation.config import PlacementConfig
from heven.world.generation.layout import DoorSpec, Rect

_SIDES = ("south", "north", "west", "east")
#: yaw that turns a piece's local +y (its front) to face into the room from that wall
_SIDE_YAW = {"south": 0.0, "north": math.pi, "west": -math.pi / 2.0, "east": math.pi / 2.0}
_CANDIDATES = 40


@dataclass(frozen=True)
class PlacedPiece:
    """A placed piece of furniture: its category, asset, size along its own axes, yaw, body
    (world footprint rectangle), access zone and the room it stands in."""

    category: str
    asset: str | None
    size: tuple[float, float, float]
    yaw: float
    body: Rect
    zone: Rect
    room: int
    place: str

    @property
    def access_points(self) -> list[tuple[float, float]]:
        """Points in its access zone from which the robot can reach it (any one suffices)."""
        if self.place == "wall":
            return [self.zone.center]
        b, z = self.body, self.zone
        cx, cy = b.center
        return [
            (cx, (b.y0 + z.y0) / 2.0),
            (cx, (b.y1 + z.y1) / 2.0),
            ((b.x0 + z.x0) / 2.0, cy),
            ((b.x1 + z.x1) / 2.0, cy),
        ]


def door_keepouts(room: Rect, doors: list[DoorSpec], depth: float) -> list[Rect]:
    """The zone in front of each door of `room` that furniture must leave free."""
    zones = []
    for d in doors:
        half = d.width / 2.0 + 0.2
        if d.axis == "x":
            zones.append(Rect(d.center - half, d.line - depth, d.center + half, d.line + depth))
        else:
            zones.append(Rect(d.line - depth, d.center - half, d.line + depth, d.center + half))
    return [z for z in zones if z.intersects(room)]


def _footprint(size: tuple[float, float, float], yaw: float) -> tuple[float, float]:
    """World-axis extents (dx, dy) of a piece of `size` turned by a multiple of 90 degrees."""
    quarter = round(yaw / (math.pi / 2.0)) % 2
    return (size[1], size[0]) if quarter else (size[0], size[1])


def _wall_candidate(
    rng: np.random.Generator, inner: Rect, size: tuple, side: str, front: float
) -> tuple[Rect, Rect] | None:
    dx, dy = _footprint(size, _SIDE_YAW[side])
    if side in ("south", "north"):
        if dx > inner.width or dy + front > inner.height:
            return None
        x = float(rng.uniform(inner.x0, inner.x1 - dx))
        if side == "south":
            body = Rect(x, inner.y0, x + dx, inner.y0 + dy)
            zone = Rect(x, body.y1, x + dx, body.y1 + front)
        else:
            body = Rect(x, inner.y1 - dy, x + dx, inner.y1)
            zone = Rect(x, body.y0 - front, x + dx, body.y0)
    else:
        if dy > inner.height or dx + front > inner.width:
            return None
        y = float(rng.uniform(inner.y0, inner.y1 - dy))
        if side == "west":
            body = Rect(inner.x0, y, inner.x0 + dx, y + dy)
            zone = Rect(body.x1, y, body.x1 + front, y + dy)
        else:
            body = Rect(inner.x1 - dx, y, inner.x1, y + dy)
            zone = Rect(body.x0 - front, y, body.x0, y + dy)
    return body, zone


def _center_candidate(
    rng: np.random.Generator, inner: Rect, size: tuple, yaw: float, clearance: float
) -> tuple[Rect, Rect] | None:
    dx, dy = _footprint(size, yaw)
    region = inner.shrink(clearance)
    if dx > region.width or dy > region.height:
        return None
    x = float(rng.uniform(region.x0, region.x1 - dx))
    y = float(rng.uniform(region.y0, region.y1 - dy))
    body = Rect(x, y, x + dx, y + dy)
    return body, body.grow(clearance)


def _fits(
    body: Rect, zone: Rect, placed: list[PlacedPiece], keepouts: list[Rect], gap: float
) -> bool:
    grown = body.grow(gap)
    for other in placed:
        if (
            grown.intersects(other.body)
            or body.intersects(other.zone)
            or zone.intersects(other.body)
        ):
            return False
    return not any(body.intersects(k) for k in keepouts)


def _snap(rect: Rect) -> Rect:
    return Rect(*(round(v, 4) for v in (rect.x0, rect.y0, rect.x1, rect.y1)))


def furnish_room(
    rng: np.random.Generator,
    cat: AssetCatalogue,
    room: Rect,
    room_index: int,
    entries: list[dict],
    doors: list[DoorSpec],
    cfg: PlacementConfig,
) -> list[PlacedPiece]:
    """Place the furniture list `entries` (the data file's per-room-type list) in `room`."""
    inner = room.shrink(cfg.wall_thickness / 2.0 + cfg.furniture_gap)
    keepouts = door_keepouts(room, doors, cfg.door_clearance)
    placed: list[PlacedPiece] = []
    for entry in entries:
        if rng.random() >= float(entry.get("p", 1.0)):
            continue
        low, high = entry.get("count", [1, 1])
        count = int(rng.integers(int(low), int(high) + 1))
        category = entry["category"]
        info = cat.info(category)
        for _ in range(count):
            asset = str(rng.choice(info.asset_ids)) if info.asset_ids else None
            # millimetres, so that half-sizes (box centres) are exact at 0.1 mm
            size = tuple(round(v, 3) for v in cat.furniture_size(category, asset))
            piece = None
            for _ in range(_CANDIDATES):
                if entry.get("place", "wall") == "center":
                    yaw = float(rng.choice([0.0, math.pi / 2.0]))
                    cand = _center_candidate(rng, inner, size, yaw, cfg.center_clearance)
                else:
                    lengths = [inner.width, inner.width, inner.height, inner.height]
                    p = np.array(lengths) / sum(lengths)
                    side = str(rng.choice(_SIDES, p=p))
                    yaw = _SIDE_YAW[side]
                    cand = _wall_candidate(rng, inner, size, side, cfg.front_clearance)
                if cand is None:
                    continue
                body, zone = _snap(cand[0]), _snap(cand[1])
                if entry.get("place", "wall") == "wall" and not inner.contains(zone):
                    continue
                if _fits(body, zone, placed, keepouts, cfg.furniture_gap):
                    piece = PlacedPiece(
                        category,
                        asset,
                        size,
                        yaw,
                        body,
                        zone,
                        room_index,
                        entry.get("place", "wall"),
                    )
                    break
            if piece is not None:
                placed.append(piece)
    return placed
