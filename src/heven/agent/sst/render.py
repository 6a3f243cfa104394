"""Views of an SST: a compact text tree (`heven sst show`) and a top-down PNG overlay drawn
from the tree and the agent's own floor grid (no scene file: this is the agent's view)."""

from __future__ import annotations

import io
import math
import os

from heven.agent.sst.model import SST, SSTNode
from heven.core.grid import FloorGrid
from heven.core.io import write_bytes_atomic

_INDENT = "  "


def _line(sst: SST, node: SSTNode, width: int) -> str:
    text = sst.describe(node.id) if node.kind != "root" else ""
    if len(text) > width:
        text = text[: width - 3] + "..."
    x, y = node.center
    edges = [
        f"{other.id} {sst.reach_distance(node.id, other.id):.1f} m"
        for other in sst.siblings(node.id)
        if math.isfinite(sst.reach_distance(node.id, other.id))
    ]
    reach = f"  [reach: {', '.join(edges)}]" if edges else ""
    return f"{node.id} ({x:.1f}, {y:.1f}) {text}{reach}".rstrip()


def render_text(sst: SST, width: int = 100) -> str:
    """The tree as indented lines: a header of counts, then one line per node with its id,
    centre (m), description (cut to `width` characters) and reachability edges."""
    stats = sst.stats()
    lines = [
        f"SST depth {sst.depth}: {stats['rooms']} rooms, {stats['areas']} areas, "
        f"{stats['pillars']} pillars, {stats['members']} members, {stats['objects']} objects, "
        f"{stats['size_mb']:.3f} MB"
    ]

    def visit(node_id: str, level: int) -> None:
        for child in sst.children(node_id):
            lines.append(_INDENT * level + _line(sst, child, width))
            visit(child.id, level + 1)

    visit(SST.ROOT, 0)
    return "\n".join(lines)


def map_figure(grid: FloorGrid):
    """A matplotlib (figure, axes) in metres showing the grid's free space in white, the rest
    grey (Agg backend: no screen needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w = grid.shape
    x0, y0 = grid.origin
    extent = (x0, x0 + w * grid.resolution, y0, y0 + h * grid.resolution)
    figure, axes = plt.subplots(figsize=(8, 8 * h / max(w, 1) + 0.5))
    axes.imshow(~grid.free, origin="lower", extent=extent, cmap="Greys", vmin=0.0, vmax=1.6)
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_aspect("equal")
    return figure, axes


def save_figure(figure, path: str | os.PathLike, dpi: int) -> None:
    """Write the figure as a PNG atomically, then close it."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(figure)
    write_bytes_atomic(path, buffer.getvalue())


def render_png(sst: SST, grid: FloorGrid, path: str | os.PathLike, dpi: int = 120) -> None:
    """A top-down figure written atomically to `path`: the grid's free space in white (the
    rest grey), each pillar's key footprint (members as dots) coloured by its area, room and
    area ids at their centres, reachability edges as dashed lines labelled with their length."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    figure, axes = map_figure(grid)
    colours = plt.get_cmap("tab20")
    groups = [n for n in sst.nodes.values() if n.kind == "area"] or [sst.node(SST.ROOT)]
    for index, group in enumerate(groups):
        colour = colours(index % 20)
        for leaf in sst.leaves(group.id):
            if leaf.key is None:
                continue
            axes.add_patch(Polygon(leaf.key.box.footprint(), closed=True, fc=colour, alpha=0.6))
            for member in leaf.members:
                axes.plot(*member.box.center[:2], "o", ms=3, color="black")
    for (a, b), weight in sst.reach.items():
        if math.isfinite(weight):
            pa, pb = sst.node(a).center, sst.node(b).center
            axes.plot([pa[0], pb[0]], [pa[1], pb[1]], "--", lw=0.8, color="tab:blue")
            mid = (pa + pb) / 2.0
            axes.text(mid[0], mid[1], f"{weight:.1f}", fontsize=6, color="tab:blue")
    for node in sst.nodes.values():
        if node.kind in ("room", "area"):
            size, weight = (10, "bold") if node.kind == "room" else (7, "normal")
            axes.text(*node.center, node.id, fontsize=size, weight=weight, ha="center")
    axes.set_title(f"SST depth {sst.depth}")
    save_figure(figure, path, dpi)
