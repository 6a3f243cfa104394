"""Floor plans: rooms as axis-aligned rectangles, wall segments with door gaps, and doors.

Two layouts:

* **hallway**: a corridor runs the length of the home; the other rooms line it on one or both
  sides, each with a door onto it (so every room is reachable from the hallway, the home's
  entry); neighbouring rooms on the same side sometimes get a door between them too.
* **split**: recursive guillotine splitting of the home's rectangle (the longer side of the
  largest piece is cut at 35-65 %); doors follow a random spanning tree of the rooms'
  adjacency (rooms sharing a wall long enough for a door), so every room is reachable, plus
  an occasional extra door.

Rooms' polygons run along the walls' centre lines (rooms sharing a wall share an edge); every
wall is `wall_thickness` thick, centred on that line, so it eats half its thickness of each room.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from heven.core import HevenError


class LayoutError(HevenError):
    """A floor plan could not be laid out with the drawn sizes (the generator retries)."""


@dataclass(frozen=True, slots=True)
class Rect:
    """An axis-aligned rectangle [x0, x1] x [y0, y1], metres."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)

    def shrink(self, d: float) -> Rect:
        return Rect(self.x0 + d, self.y0 + d, self.x1 - d, self.y1 - d)

    def grow(self, d: float) -> Rect:
        return self.shrink(-d)

    def intersects(self, other: Rect, tol: float = 1e-9) -> bool:
        """Whether the interiors overlap (touching edges do not count)."""
        return (
            self.x0 < other.x1 - tol
            and other.x0 < self.x1 - tol
            and self.y0 < other.y1 - tol
            and other.y0 < self.y1 - tol
        )

    def contains(self, other: Rect, tol: float = 1e-9) -> bool:
        return (
            other.x0 >= self.x0 - tol
            and other.x1 <= self.x1 + tol
            and other.y0 >= self.y0 - tol
            and other.y1 <= self.y1 + tol
        )

    def polygon(self) -> list[list[float]]:
        """Counter-clockwise corners, rounded to 0.1 mm."""
        return [
            [_r(self.x0), _r(self.y0)],
            [_r(self.x1), _r(self.y0)],
            [_r(self.x1), _r(self.y1)],
            [_r(self.x0), _r(self.y1)],
        ]


def _r(v: float) -> float:
    return round(float(v), 4)


@dataclass(frozen=True, slots=True)
class DoorSpec:
    """A door between rooms `a` and `b` (indices into the plan's rooms) on an axis-aligned wall
    line: `axis` "x" for a wall running along x (at y = `line`), "y" for one along y."""

    a: int
    b: int
    axis: str
    line: float
    center: float
    width: float

    @property
    def center_xy(self) -> tuple[float, float]:
        return (self.center, self.line) if self.axis == "x" else (self.line, self.center)

    @property
    def yaw(self) -> float:
        return 0.0 if self.axis == "x" else math.pi / 2.0


@dataclass(frozen=True)
class FloorPlan:
    """Rooms (rectangles and types), doors, the entry room and the outline."""

    rooms: tuple[Rect, ...]
    types: tuple[str, ...]
    doors: tuple[DoorSpec, ...]
    entry: int
    outline: Rect
    kind: str

    def wall_segments(self) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Wall centre lines: every room edge, merged where rooms share it, minus door gaps."""
        lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
        for r in self.rooms:
            for axis, line, lo, hi in (
                ("x", r.y0, r.x0, r.x1),
                ("x", r.y1, r.x0, r.x1),
                ("y", r.x0, r.y0, r.y1),
                ("y", r.x1, r.y0, r.y1),
            ):
                lines.setdefault((axis, round(line, 4)), []).append((lo, hi))
        gaps: dict[tuple[str, float], list[tuple[float, float]]] = {}
        for d in self.doors:
            gaps.setdefault((d.axis, round(d.line, 4)), []).append(
                (d.center - d.width / 2.0, d.center + d.width / 2.0)
            )
        segments = []
        for key in sorted(lines):
            axis, line = key
            for lo, hi in _subtract(_union(lines[key]), sorted(gaps.get(key, []))):
                if hi - lo < 1e-3:
                    continue
                if axis == "x":
                    segments.append(((lo, line), (hi, line)))
                else:
                    segments.append(((line, lo), (line, hi)))
        return segments


def _union(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if merged and lo <= merged[-1][1] + 1e-6:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return [(a, b) for a, b in merged]


def _subtract(
    intervals: list[tuple[float, float]], holes: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    out = []
    for lo, hi in intervals:
        pieces = [(lo, hi)]
        for h0, h1 in holes:
            nxt = []
            for a, b in pieces:
                if h1 <= a or h0 >= b:
                    nxt.append((a, b))
                    continue
                if h0 > a:
                    nxt.append((a, h0))
                if h1 < b:
                    nxt.append((h1, b))
            pieces = nxt
        out.extend(pieces)
    return out


def shared_edge(a: Rect, b: Rect, tol: float = 1e-6) -> tuple[str, float, float, float] | None:
    """The wall two rectangles share: (axis, line, lo, hi), or None."""
    for line_a, line_b in ((a.y1, b.y0), (a.y0, b.y1)):
        if abs(line_a - line_b) < tol:
            lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
            if hi - lo > tol:
                return ("x", line_a, lo, hi)
    for line_a, line_b in ((a.x1, b.x0), (a.x0, b.x1)):
        if abs(line_a - line_b) < tol:
            lo, hi = max(a.y0, b.y0), min(a.y1, b.y1)
            if hi - lo > tol:
                return ("y", line_a, lo, hi)
    return None


def _door_on(
    rng: np.random.Generator, a: int, b: int, edge: tuple, width: float, corner_margin: float
) -> DoorSpec | None:
    axis, line, lo, hi = edge
    room = hi - lo - width - 2.0 * corner_margin
    if room < 0:
        return None
    center = lo + corner_margin + width / 2.0 + float(rng.uniform(0.0, room))
    return DoorSpec(a, b, axis, round(line, 4), round(center, 4), round(width, 4))


def hallway_plan(
    rng: np.random.Generator,
    room_types: list[str],
    widths: list[float],
    hallway_width: float,
    side_depths: tuple[float, float],
    door_width: tuple[float, float],
    corner_margin: float,
    extra_door_p: float,
) -> FloorPlan:
    """A corridor along x; the rooms `room_types[i]` (along-corridor width `widths[i]`, the
    shorter side stretched to the corridor's length) line it on its south side (depth
    `side_depths[0]`) and north side (`side_depths[1]`), balanced by length. The hallway is
    the last room and the entry."""
    k = len(room_types)
    # balance the two sides' lengths: widest rooms first, each onto the shorter side (ties
    # at random), so that little stretching is needed
    order = sorted(rng.permutation(k).tolist(), key=lambda i: -widths[i])
    south: list[int] = []
    north: list[int] = []
    for i in order:
        s_len, n_len = sum(widths[j] for j in south), sum(widths[j] for j in north)
        if not south or (north and s_len < n_len) or (s_len == n_len and rng.random() < 0.5):
            south.append(i)
        else:
            north.append(i)
    south = [south[j] for j in rng.permutation(len(south))]
    north = [north[j] for j in rng.permutation(len(north))]
    d_south, d_north = side_depths
    lengths = [sum(widths[i] for i in side) for side in (south, north) if side]
    length = round(max(lengths), 4)
    rooms: list[Rect | None] = [None] * k
    y_hall0 = round(d_south, 4) if south else 0.0
    y_hall1 = round(y_hall0 + hallway_width, 4)
    for side, is_south in ((south, True), (north, False)):
        if not side:
            continue
        # the shorter side is stretched, mostly through its non-bathroom rooms
        extra = length - sum(widths[i] for i in side)
        give = [0.2 if room_types[i] == "bathroom" else 1.0 for i in side]
        x = 0.0
        for n, i in enumerate(side):
            w = widths[i] + extra * give[n] / sum(give)
            x1 = length if n == len(side) - 1 else round(x + w, 4)
            rooms[i] = (
                Rect(x, 0.0, x1, y_hall0)
                if is_south
                else Rect(x, y_hall1, x1, round(y_hall1 + d_north, 4))
            )
            x = x1
    hall = Rect(0.0, y_hall0, length, y_hall1)
    all_rooms = [*rooms, hall]  # type: ignore[list-item]
    types = [*room_types, "hallway"]
    hall_index = k
    doors = []
    for i in range(k):
        edge = shared_edge(all_rooms[i], hall)
        w = float(rng.uniform(*door_width))
        door = _door_on(rng, i, hall_index, edge, w, corner_margin) if edge else None
        if door is None:
            raise LayoutError(f"room {i} has no wall onto the hallway long enough for a door")
        doors.append(door)
    for side in (south, north):
        for i, j in itertools.pairwise(side):
            if rng.random() < extra_door_p:
                edge = shared_edge(all_rooms[i], all_rooms[j])
                door = _door_on(rng, i, j, edge, float(rng.uniform(*door_width)), corner_margin)
                if door is not None:
                    doors.append(door)
    outline = Rect(0.0, 0.0, length, max(r.y1 for r in all_rooms))
    return FloorPlan(tuple(all_rooms), tuple(types), tuple(doors), hall_index, outline, "hallway")


def split_plan(
    rng: np.random.Generator, n_rooms: int, width: float, depth: float, min_side: float
) -> list[Rect]:
    """`n_rooms` rectangles from recursive guillotine splits of a `width` x `depth` home:
    the largest piece that can be cut is cut across its longer side at 35-65 % (never leaving
    a side under `min_side`). Sorted by (y0, x0)."""
    pieces = [Rect(0.0, 0.0, width, depth)]
    while len(pieces) < n_rooms:
        pieces.sort(key=lambda r: (-r.area, r.x0, r.y0))
        splittable = [i for i, p in enumerate(pieces) if max(p.width, p.height) >= 2 * min_side]
        if not splittable:
            raise LayoutError("no room is large enough to split again")
        piece = pieces.pop(splittable[0])
        along_x = piece.width >= piece.height
        extent = piece.width if along_x else piece.height
        lo = max(0.35, min_side / extent)
        hi = min(0.65, 1.0 - min_side / extent)
        t = float(rng.uniform(lo, hi))
        if along_x:
            cut = round(piece.x0 + t * piece.width, 3)
            pieces += [
                Rect(piece.x0, piece.y0, cut, piece.y1),
                Rect(cut, piece.y0, piece.x1, piece.y1),
            ]
        else:
            cut = round(piece.y0 + t * piece.height, 3)
            pieces += [
                Rect(piece.x0, piece.y0, piece.x1, cut),
                Rect(piece.x0, cut, piece.x1, piece.y1),
            ]
    pieces.sort(key=lambda r: (r.y0, r.x0))
    return pieces


def connect(
    rng: np.random.Generator,
    rooms: list[Rect],
    door_width: tuple[float, float],
    corner_margin: float,
    extra_door_p: float,
    root: int,
) -> tuple[DoorSpec, ...]:
    """Doors along a random spanning tree of the rooms' door-wide adjacency, grown from
    `root`, plus extra doors with probability `extra_door_p` per remaining adjacency."""
    n = len(rooms)
    min_len = door_width[1] + 2.0 * corner_margin
    edges = {}
    for i in range(n):
        for j in range(i + 1, n):
            e = shared_edge(rooms[i], rooms[j])
            if e is not None and e[3] - e[2] >= min_len:
                edges[(i, j)] = e
    seen = {root}
    frontier = [root]
    doors = []
    used = set()
    while frontier:
        current = frontier.pop(int(rng.integers(0, len(frontier))))
        neighbours = [
            j for j in range(n) if j not in seen and (min(current, j), max(current, j)) in edges
        ]
        for j in rng.permutation(neighbours) if neighbours else []:
            j = int(j)
            if j in seen:
                continue
            key = (min(current, j), max(current, j))
            door = _door_on(
                rng, current, j, edges[key], float(rng.uniform(*door_width)), corner_margin
            )
            if door is None:
                continue
            doors.append(door)
            used.add(key)
            seen.add(j)
            frontier.append(j)
    if len(seen) < n:
        raise LayoutError("the split rooms are not all connected by door-wide walls")
    for key in sorted(edges):
        if key not in used and rng.random() < extra_door_p:
            door = _door_on(rng, *key, edges[key], float(rng.uniform(*door_width)), corner_margin)
            if door is not None:
                doors.append(door)
    return tuple(doors)
