"""Spatial entropy of small objects over a grid of cells (paper Sec. 4.2.2), and placement
that aims at a given entropy.

Definition used here. The room's bounding rectangle is divided into square cells of side
`cell` (aligned with its lower-left corner). A cell is a *support cell* when at least
`MIN_CELL_AREA` of furniture surface in it lies within `target_reach` of the robot's
reachable free space: only there can target objects be. With N objects, n_i
of them with their centre in cell i and p_i = n_i / N,

    H = -sum_i p_i ln p_i                     (nats; empty cells add nothing)
    H_max = ln(min(M, N))                     (M = number of support cells)
    H_s = H / H_max  in [0, 1]                (0 when H_max = 0)

The paper writes H_s = -(1/N) sum_i p_i log p_i; its 1/N is a constant for a given N, so the
ratio to the maximum is the same with or without it. We report H_s (normalized, what the
`spatial_entropy` parameter targets), H in nats, and the paper's form H / N, all in
`scene.meta["spatial_entropy"]`.

Control. Support cells are ranked by capacity (largest first, ties broken at random); cell i
gets a share proportional to exp(-t i), capped at its capacity, and the counts are rounded
(largest remainder). t = 0 spreads the objects evenly over all support cells (maximum
entropy); growing t concentrates them on the first cells until their capacity is full. t is
chosen on a grid so that H_s of the counts is closest to the target. Objects are then placed
cell by cell; one that fits in no cell of its quota goes to another. Optionally (`REFINEMENTS` > 1)
a cell that took fewer objects than its quota gets that count as its capacity and the
allocation is redone, keeping the round closest to the target. Because of that spill-over,
H_s is monotone in the target only up to placement noise (about 0.01). The achieved H_s is
measured on the placed (and settled) objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from heven.world.generation.config import PlacementConfig
from heven.world.generation.populate import (
    ObjectDraft,
    PlacedObject,
    PlacementError,
    Slot,
    try_place,
)

#: a cell with less surface than this (m²) is not a support cell
MIN_CELL_AREA = 0.04
#: fraction of a cell's surface area that objects may cover (the rest is gaps and edges)
PACKING = 0.8
#: allocate-and-place rounds: after each, cells that took fewer objects than their quota get
#: that count as their capacity, and the allocation is redone. One round by default: more
#: cost a full placement each (seconds with 100 objects) and moved H_s by < 0.01 in trials.
REFINEMENTS = 1
_T_GRID = np.concatenate([[0.0], np.geomspace(1e-3, 60.0, 400)])


@dataclass(frozen=True)
class Grid:
    """Cells of side `cell` from `origin`, `shape` = (columns, rows)."""

    origin: tuple[float, float]
    cell: float
    shape: tuple[int, int]

    def index(self, x: float, y: float) -> int:
        col = min(max((math.floor((x - self.origin[0]) / self.cell)), 0), self.shape[0] - 1)
        row = min(max((math.floor((y - self.origin[1]) / self.cell)), 0), self.shape[1] - 1)
        return row * self.shape[0] + col

    def box(self, index: int) -> shapely.Polygon:
        row, col = divmod(index, self.shape[0])
        x0 = self.origin[0] + col * self.cell
        y0 = self.origin[1] + row * self.cell
        return shapely.box(x0, y0, x0 + self.cell, y0 + self.cell)

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


def make_grid(x0: float, y0: float, x1: float, y1: float, cell: float) -> Grid:
    cols = max(1, math.ceil((x1 - x0) / cell - 1e-9))
    rows = max(1, math.ceil((y1 - y0) / cell - 1e-9))
    return Grid((x0, y0), cell, (cols, rows))


def entropy_nats(counts: np.ndarray) -> float:
    counts = np.asarray(counts, dtype=float)
    n = counts.sum()
    if n <= 0:
        return 0.0
    p = counts[counts > 0] / n
    return float(-(p * np.log(p)).sum())


def normalized_entropy(counts: np.ndarray, m_cells: int) -> float:
    """H / ln(min(M, N)); 0 when that maximum is 0."""
    n = int(np.asarray(counts).sum())
    h_max = math.log(min(m_cells, n)) if min(m_cells, n) > 1 else 0.0
    return entropy_nats(counts) / h_max if h_max > 0 else 0.0


def measure(points_xy: list[tuple[float, float]], grid: Grid, m_cells: int) -> dict:
    """The entropy record of objects at `points_xy` on `grid` with `m_cells` support cells."""
    counts = np.zeros(grid.size)
    for x, y in points_xy:
        counts[grid.index(x, y)] += 1
    n = len(points_xy)
    h = entropy_nats(counts)
    return {
        "achieved": round(normalized_entropy(counts, m_cells), 4),
        "entropy_nats": round(h, 4),
        "paper_hs": round(h / n, 6) if n else 0.0,
        "objects": n,
        "support_cells": m_cells,
        "grid_cells": grid.size,
        "occupied_cells": int((counts > 0).sum()),
        "cell": grid.cell,
    }


def _waterfill(n: int, weights: np.ndarray, caps: np.ndarray) -> np.ndarray:
    alloc = np.zeros(len(weights))
    active = np.ones(len(weights), dtype=bool)
    remaining = float(n)
    while remaining > 1e-9 and active.any():
        share = remaining * weights * active / (weights * active).sum()
        over = active & (share >= caps - alloc)
        if not over.any():
            alloc += share
            break
        remaining -= float((caps - alloc)[over].sum())
        alloc[over] = caps[over]
        active &= ~over
    return alloc


def _round(alloc: np.ndarray, caps: np.ndarray, n: int) -> np.ndarray:
    counts = np.minimum(np.floor(alloc + 1e-9), caps).astype(int)
    order = np.argsort(-(alloc - counts), kind="stable")
    i = 0
    while counts.sum() < n:
        k = order[i % len(order)]
        if counts[k] < caps[k]:
            counts[k] += 1
        i += 1
    return counts


def allocate(n: int, caps: np.ndarray, target: float) -> np.ndarray:
    """Counts per support cell (in the cells' rank order) whose normalized entropy is the
    closest to `target` over the exp(-t i) family."""
    caps = np.asarray(caps, dtype=float)
    if caps.sum() < n:
        raise PlacementError(f"{n} objects do not fit on the room's surfaces")
    ranks = np.arange(len(caps), dtype=float)
    m = len(caps)
    best, best_err = None, math.inf
    for t in _T_GRID:
        weights = np.exp(-np.minimum(t * ranks, 700.0))
        counts = _round(_waterfill(n, weights, caps), caps.astype(int), n)
        err = abs(normalized_entropy(counts, m) - target)
        if err < best_err - 1e-12:
            best, best_err = counts, err
    assert best is not None
    return best


def _usable_area(piece: shapely.Geometry, slot: Slot, reach: float, step: float = 0.05) -> float:
    """Area of `piece` (part of a slot's surface) whose points lie within `reach` of the
    robot's reachable free space, estimated on a `step` lattice (all of it without a map)."""
    area = float(piece.area)
    if slot.reach is None or area <= 1e-9:
        return area
    minx, miny, maxx, maxy = piece.bounds
    xs = np.arange(minx + step / 2, maxx, step)
    ys = np.arange(miny + step / 2, maxy, step)
    if len(xs) == 0 or len(ys) == 0:
        return 0.0
    gx, gy = np.meshgrid(xs, ys)
    inside = shapely.contains_xy(piece, gx, gy)
    if not inside.any():
        return 0.0
    near = slot.reach.distances(gx[inside], gy[inside]) <= reach
    return area * float(near.mean())


def place_by_entropy(
    rng: np.random.Generator,
    slots: list[Slot],
    drafts: list[ObjectDraft],
    grid: Grid,
    target: float,
    cfg: PlacementConfig,
) -> tuple[list[PlacedObject], int]:
    """Place `drafts` so that their cell counts follow `allocate(..., target)`. Returns the
    placed objects and the number M of support cells."""
    regions: dict[int, list[tuple[Slot, float]]] = {}
    for slot in slots:
        for col in range(grid.shape[0]):
            for row in range(grid.shape[1]):
                index = row * grid.shape[0] + col
                cell = grid.box(index)
                if not cell.intersects(slot.polygon):
                    continue
                area = _usable_area(cell.intersection(slot.polygon), slot, cfg.target_reach)
                if area > 1e-6:
                    regions.setdefault(index, []).append((slot, area))
    support = sorted(i for i, rs in regions.items() if sum(a for _, a in rs) >= MIN_CELL_AREA)
    if not support:
        raise PlacementError("the room has no surface to put objects on")
    mean_area = float(np.mean([d.size[0] * d.size[1] for d in drafts]))
    area_of = {i: sum(a for _, a in regions[i]) for i in support}
    caps_by_cell = {i: max(1, int(PACKING * area_of[i] / mean_area)) for i in support}
    tiebreak = rng.permutation(len(support))
    ranked = sorted(range(len(support)), key=lambda k: (-caps_by_cell[support[k]], tiebreak[k]))
    cells = [support[k] for k in ranked]
    caps = np.array([caps_by_cell[c] for c in cells])
    best: tuple[float, list[PlacedObject], dict[int, list]] | None = None
    for _ in range(REFINEMENTS):
        for slot in slots:
            slot.placed = []
        counts = allocate(len(drafts), caps, target)
        quota = {c: int(q) for c, q in zip(cells, counts, strict=True) if q > 0}
        concentrate = normalized_entropy(counts, len(cells)) >= target
        placed, per_cell = _place_quota(rng, drafts, cells, regions, quota, grid, cfg, concentrate)
        achieved = np.array([per_cell.get(c, 0) for c in cells])
        err = abs(normalized_entropy(achieved, len(cells)) - target)
        if best is None or err < best[0] - 1e-9:
            best = (err, placed, {id(s): list(s.placed) for s in slots})
        if (achieved == counts).all():
            break
        # learn what actually fits: a cell that took fewer than its quota holds no more
        caps = np.where(achieved < counts, np.maximum(achieved, 1), caps)
        if caps.sum() < len(drafts):
            break
    assert best is not None
    for slot in slots:
        slot.placed = best[2][id(slot)]
    return best[1], len(support)


def _place_quota(
    rng: np.random.Generator,
    drafts: list[ObjectDraft],
    cells: list[int],
    regions: dict[int, list[tuple[Slot, float]]],
    quota: dict[int, int],
    grid: Grid,
    cfg: PlacementConfig,
    concentrate: bool,
) -> tuple[list[PlacedObject], dict[int, int]]:
    """Place the drafts (largest first) in the cells of their quota (the one with the most
    quota left first); one that fits in none goes to another cell: one that already holds
    objects if `concentrate` (the allocation's entropy is at or above the target), else a
    new one. Returns the objects in draft order and the count per cell."""
    quota = dict(quota)
    per_cell: dict[int, int] = {}
    placed: dict[int, PlacedObject] = {}
    order = sorted(range(len(drafts)), key=lambda i: -drafts[i].size[0] * drafts[i].size[1])
    for i in order:
        draft = drafts[i]
        wanted = sorted((c for c in cells if quota.get(c, 0) > 0), key=lambda c: -quota[c])
        rest = [c for c in cells if quota.get(c, 0) <= 0]
        used = [c for c in rest if per_cell.get(c, 0) > 0]
        unused = [c for c in rest if per_cell.get(c, 0) == 0]
        fallback = used + unused if concentrate else unused + used
        result = None
        for c in wanted + fallback:
            choices = regions[c]
            for k in rng.permutation(len(choices)) if len(choices) > 1 else [0]:
                result = try_place(
                    rng, choices[int(k)][0], draft, cfg, region=grid.box(c), reach=cfg.target_reach
                )
                if result is not None:
                    break
            if result is not None:
                quota[c] = quota.get(c, 0) - 1
                per_cell[c] = per_cell.get(c, 0) + 1
                break
        if result is None:
            raise PlacementError(f"no room for {draft.id} in the single room")
        placed[i] = result
    return [placed[i] for i in sorted(placed)], per_cell
