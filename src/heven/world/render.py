"""Top-down pictures of a scene: rooms, walls, doors, furniture, small objects, a trajectory.

Drawn with matplotlib's Agg canvas (no screen needed) in the world frame, metres on both axes,
x to the right and y up, so a picture reads like a floor plan.
"""

from __future__ import annotations

import io
import os
from collections import Counter
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon
from shapely.geometry import Point
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from heven.core import TARGET_CATEGORIES, InputError
from heven.core.io import write_bytes_atomic
from heven.world.scene import Scene

ROOM_COLORS: dict[str, str] = {
    "kitchen": "#fde2c8",
    "living_room": "#d8f0c8",
    "bedroom": "#fff2b3",
    "bathroom": "#cbe7f6",
    "office": "#e6dcf5",
    "dining_room": "#f8d3dc",
    "hallway": "#e8e8e8",
}
"""Fill colour of each known room type; other types get `RenderConfig.other_room_color`."""

TARGET_COLORS: dict[str, str] = dict(
    zip(
        TARGET_CATEGORIES,
        (
            "#1f77b4",
            "#ff7f0e",
            "#2ca02c",
            "#d62728",
            "#9467bd",
            "#8c564b",
            "#e377c2",
            "#17becf",
            "#bcbd22",
            "#000000",
        ),
        strict=True,
    )
)
"""A distinct colour for each of the ten target categories."""


@dataclass(frozen=True)
class RenderConfig:
    """How a scene is drawn.

    width_px, height_px: size of the PNG in pixels; dpi: its resolution (fonts scale with it).
    label_furniture: write each piece of furniture's category on it.
    highlight_radius: radius (m) of the circle drawn around the highlighted object, the
    benchmark's success radius by default.
    """

    width_px: int = 1400
    height_px: int = 1000
    dpi: int = 110
    label_furniture: bool = True
    highlight_radius: float = 1.0
    other_room_color: str = "#eeeeee"
    furniture_color: str = "#c9b79c"
    wall_color: str = "#333333"
    door_color: str = "#e07b00"
    clutter_color: str = "#8a8a8a"
    trajectory_color: str = "#0050d0"


def render_scene(
    scene: Scene,
    out_png: str | os.PathLike,
    trajectory: np.ndarray | None = None,
    title: str | None = None,
    highlight: str | None = None,
    config: RenderConfig | None = None,
) -> None:
    """Draw `scene` from above and write it to `out_png` atomically.

    trajectory: optional (N, 2) positions or (N, 3) poses (x, y, yaw), metres and radians;
    drawn as a line with start and stop markers. highlight: id of a small object to ring
    (e.g. an episode's target). Raises InputError for a malformed trajectory or an unknown id.
    """
    config = config or RenderConfig()
    path = _trajectory_xy(trajectory)
    target = _highlighted_object(scene, highlight)

    fig = Figure(figsize=(config.width_px / config.dpi, config.height_px / config.dpi))
    fig.set_dpi(config.dpi)
    ax = fig.add_subplot()
    handles = _draw_rooms(ax, scene, config)
    handles += _draw_furniture(ax, scene, config)
    handles += _draw_walls_and_doors(ax, scene, config)
    handles += _draw_objects(ax, scene, config)
    if path is not None:
        handles += _draw_trajectory(ax, path, config)
    if target is not None:
        handles += _draw_highlight(ax, target.box.center[:2], config)

    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, color="#dddddd", linewidth=0.5, zorder=0)
    ax.set_axisbelow(True)
    ax.set_title(title if title is not None else scene.id)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.subplots_adjust(left=0.06, right=0.78, bottom=0.07, top=0.94)

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=config.dpi)
    write_bytes_atomic(out_png, buffer.getvalue())


def _trajectory_xy(trajectory: np.ndarray | None) -> np.ndarray | None:
    if trajectory is None:
        return None
    path = np.asarray(trajectory, dtype=float)
    if path.ndim != 2 or path.shape[1] not in (2, 3) or len(path) == 0:
        raise InputError(f"trajectory must be an (N, 2) or (N, 3) array, got shape {path.shape}")
    if not np.all(np.isfinite(path[:, :2])):
        raise InputError("trajectory holds non-finite positions")
    return path[:, :2]


def _highlighted_object(scene: Scene, highlight: str | None):
    if highlight is None:
        return None
    try:
        return scene.object_by_id(highlight)
    except KeyError:
        raise InputError(f"no object {highlight!r} in scene {scene.id!r} to highlight") from None


def _readable(name: str) -> str:
    return name.replace("_", " ")


def _draw_rooms(ax: Axes, scene: Scene, config: RenderConfig) -> list:
    furniture = unary_union([ShapelyPolygon(f.box.to_box().footprint()) for f in scene.furniture])
    handles = {}
    for room in scene.rooms:
        color = ROOM_COLORS.get(room.type, config.other_room_color)
        ax.add_patch(Polygon(room.polygon, closed=True, facecolor=color, edgecolor="none"))
        anchor = _label_anchor(ShapelyPolygon(room.polygon), furniture)
        ax.text(
            anchor.x,
            anchor.y,
            _readable(room.type),
            ha="center",
            va="center",
            fontsize=11,
            fontweight="bold",
            color="#555555",
            zorder=1,
        )
        handles.setdefault(room.type, Patch(facecolor=color, label=_readable(room.type)))
    return list(handles.values())


def _label_anchor(room: ShapelyPolygon, furniture: BaseGeometry) -> Point:
    """A point inside the room and, where there is space, away from its furniture."""
    free = room.difference(furniture).buffer(-0.3)
    if free.is_empty:
        return room.representative_point()
    pieces = getattr(free, "geoms", [free])
    return max(pieces, key=lambda piece: piece.area).representative_point()


def _draw_furniture(ax: Axes, scene: Scene, config: RenderConfig) -> list:
    edge = "#6b5a43"
    for item in scene.furniture:
        box = item.box.to_box()
        ax.add_patch(
            Polygon(
                box.footprint(),
                closed=True,
                facecolor=config.furniture_color,
                edgecolor=edge,
                linewidth=0.8,
                hatch="///" if item.container else None,
                alpha=0.85,
                zorder=2,
            )
        )
        if config.label_furniture:
            ax.text(
                *box.center[:2],
                _readable(item.category),
                ha="center",
                va="center",
                fontsize=6,
                color="#3d3020",
                zorder=3,
            )
    handles = [Patch(facecolor=config.furniture_color, edgecolor=edge, label="furniture")]
    if any(item.container for item in scene.furniture):
        label = "furniture that contains things"
        handles.append(
            Patch(facecolor=config.furniture_color, edgecolor=edge, hatch="///", label=label)
        )
    return handles if scene.furniture else []


def _draw_walls_and_doors(ax: Axes, scene: Scene, config: RenderConfig) -> list:
    for wall in scene.walls:
        (x0, y0), (x1, y1) = wall.a, wall.b
        ax.plot([x0, x1], [y0, y1], color=config.wall_color, linewidth=2.5, zorder=4)
    for door in scene.doors:
        half = np.array([np.cos(door.yaw), np.sin(door.yaw)]) * door.width / 2.0
        ends = np.array([np.asarray(door.center) - half, np.asarray(door.center) + half])
        ax.plot(ends[:, 0], ends[:, 1], color=config.door_color, linewidth=4.0, zorder=5)
    handles = []
    if scene.walls:
        handles.append(Line2D([], [], color=config.wall_color, linewidth=2.5, label="wall"))
    if scene.doors:
        handles.append(Line2D([], [], color=config.door_color, linewidth=4.0, label="door"))
    return handles


def _draw_objects(ax: Axes, scene: Scene, config: RenderConfig) -> list:
    counts = Counter(obj.category for obj in scene.objects)
    handles = []
    clutter = np.array(
        [obj.box.center[:2] for obj in scene.objects if not obj.is_target_category]
    ).reshape(-1, 2)
    if len(clutter):
        ax.scatter(*clutter.T, s=9, marker="o", color=config.clutter_color, zorder=6)
        label = f"other objects ({len(clutter)})"
        handles.append(_marker_handle("o", config.clutter_color, label, size=4))
    for category in TARGET_CATEGORIES:
        points = np.array(
            [obj.box.center[:2] for obj in scene.objects if obj.category == category]
        ).reshape(-1, 2)
        if not len(points):
            continue
        color = TARGET_COLORS[category]
        ax.scatter(*points.T, s=42, marker="D", color=color, edgecolor="white", zorder=7)
        handles.append(_marker_handle("D", color, f"{category} ({counts[category]})"))
    return handles


def _marker_handle(marker: str, color: str, label: str, size: float = 7) -> Line2D:
    return Line2D(
        [], [], linestyle="none", marker=marker, color=color, markersize=size, label=label
    )


def _draw_trajectory(ax: Axes, path: np.ndarray, config: RenderConfig) -> list:
    ax.plot(*path.T, color=config.trajectory_color, linewidth=1.8, zorder=8)
    ax.scatter(*path[0], s=90, marker="o", color="#19a019", edgecolor="black", zorder=9)
    ax.scatter(*path[-1], s=110, marker="X", color="#d01010", edgecolor="black", zorder=9)
    return [
        Line2D([], [], color=config.trajectory_color, linewidth=1.8, label="trajectory"),
        _marker_handle("o", "#19a019", "start"),
        _marker_handle("X", "#d01010", "stop", size=8),
    ]


def _draw_highlight(ax: Axes, center_xy, config: RenderConfig) -> list:
    style = {"fill": False, "edgecolor": "#d01010", "linestyle": "--", "linewidth": 1.5}
    ax.add_patch(Circle(center_xy, config.highlight_radius, zorder=9, **style))
    ax.scatter(
        *center_xy,
        s=260,
        marker="o",
        facecolors="none",
        edgecolors="#d01010",
        linewidths=2.2,
        zorder=10,
    )
    label = f"target, {config.highlight_radius:g} m radius"
    handle = Line2D(
        [],
        [],
        linestyle="none",
        marker="o",
        markersize=12,
        markerfacecolor="none",
        markeredgecolor="#d01010",
        markeredgewidth=2.0,
        label=label,
    )
    return [handle]
