"""Build a MuJoCo model of a scene: floor, walls, furniture, small objects and the robot body.

Geometry, in the world frame (metres, z up):
- floor: one plane at z = 0 covering the scene's extent;
- walls: a box per segment, `thickness` wide and `height` tall, standing on the floor;
- furniture by `shape`: "solid" is its box; "table" a top slab and four legs; "shelf" an
  open-front shelving unit: a board under each "in" surface and at the top, two sides and a
  back panel. The unit's depth is the shorter horizontal side of its box and its back stands
  at the end of that axis nearer a wall (shelving stands against a wall), the front is open;
- small objects: one box each, static unless named in `free_objects` (then a free body, for
  settling);
- robot (optional): a vertical cylinder on planar joints (slide x, slide y, hinge yaw), so its
  qpos is the pose (x, y, yaw).

Collision bits: every physical geom has contype 1. Walls and furniture also accept the robot's
bit (conaffinity 1 | 2); the robot has contype 2 and conaffinity 0, so it collides with walls
and furniture but never with the floor or small objects. Robot geoms are in geom group 3, which
the renderer hides.

Every non-robot geom maps to a scene element through an instance id (1-based; 0 means
"nothing"), so that a ray hit or a contact names the wall, piece of furniture or object hit.
Each piece of furniture and the static objects it supports share one static body (see
`_Builder.furniture_body`); the floor, walls and objects on the floor are in the world body.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import mujoco
import numpy as np
import shapely

from heven.core import InputError
from heven.world.scene import Furniture, Scene, Wall

ElementKind = Literal["floor", "wall", "furniture", "object"]

SCENE_BIT = 1
ROBOT_BIT = 2
ROBOT_GEOM_GROUP = 3
FLOOR_ELEMENT_ID = "floor"

_BOX = mujoco.mjtGeom.mjGEOM_BOX


@dataclass(frozen=True, slots=True)
class RobotBodyConfig:
    """The robot's collision body: a cylinder of `radius` from `floor_clearance` up to
    `top` metres. The default top (1.25 m) lies above the camera mount, so the robot cannot
    drive under a table top with its camera."""

    radius: float = 0.25
    top: float = 1.25
    floor_clearance: float = 0.02

    def __post_init__(self) -> None:
        if self.radius <= 0 or self.top <= self.floor_clearance or self.floor_clearance < 0:
            raise InputError(f"robot body needs radius > 0 and top > floor clearance: {self}")


@dataclass(frozen=True, slots=True)
class ModelConfig:
    """How scene elements become MuJoCo geometry (metres, kg/m^3)."""

    table_top_thickness: float = 0.04
    table_leg_width: float = 0.05
    panel_thickness: float = 0.02  # shelf boards, sides and back
    object_density: float = 300.0  # free objects only; sets their mass
    floor_margin: float = 2.0  # floor plane extends this far past the scene's extent
    timestep: float = 0.002


@dataclass(frozen=True, slots=True)
class SceneElement:
    """What an instance id stands for: the kind of element and its id in the scene."""

    kind: ElementKind
    id: str


@dataclass(frozen=True)
class WorldModel:
    """A compiled model and its lookup tables.

    geom_instance: (ngeom,) int32, the instance id of each geom (0 for robot geoms).
    elements: elements[i - 1] is the scene element of instance id i.
    object_bodies: body id of each free object, by object id.
    """

    model: mujoco.MjModel
    geom_instance: np.ndarray
    elements: tuple[SceneElement, ...]
    robot_body: int | None = None
    robot_geom: int | None = None
    object_bodies: dict[str, int] = field(default_factory=dict)

    def element(self, instance_id: int) -> SceneElement | None:
        """The scene element of an instance id, or None for 0 (nothing)."""
        if instance_id <= 0 or instance_id > len(self.elements):
            return None
        return self.elements[instance_id - 1]

    def instance_id(self, kind: ElementKind, element_id: str) -> int:
        """The instance id of a scene element; InputError if the model has no such element."""
        try:
            return self._instance_ids[SceneElement(kind, element_id)]
        except KeyError:
            raise InputError(f"the model has no {kind} {element_id!r}") from None

    @cached_property
    def _instance_ids(self) -> dict[SceneElement, int]:
        return {element: i for i, element in enumerate(self.elements, start=1)}

    def robot_qpos_address(self) -> int:
        """Index in qpos of the robot's x (then y, yaw)."""
        if self.robot_body is None:
            raise InputError("this model was built without a robot")
        return int(self.model.jnt_qposadr[self.model.body_jntadr[self.robot_body]])


def yaw_quat(yaw: float) -> list[float]:
    """Unit quaternion (w, x, y, z) of a rotation by `yaw` radians about z."""
    return [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]


def scene_extent(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper (2,) corners of the scene's horizontal bounding box, metres."""
    points = [np.asarray(room.polygon, dtype=float) for room in scene.rooms]
    points += [np.array([wall.a, wall.b], dtype=float) for wall in scene.walls]
    stacked = np.vstack(points)
    return stacked.min(axis=0), stacked.max(axis=0)


class _Builder:
    """Adds geoms to a spec and records which instance each belongs to."""

    def __init__(self, config: ModelConfig) -> None:
        self.config = config
        self.spec = mujoco.MjSpec()
        self.spec.option.timestep = config.timestep
        self.elements: list[SceneElement] = []
        self._geoms: list[tuple[mujoco.MjsGeom, int]] = []
        self._furniture_bodies: dict[str, mujoco.MjsBody] = {}

    def new_instance(self, kind: ElementKind, element_id: str) -> int:
        self.elements.append(SceneElement(kind, element_id))
        return len(self.elements)

    def add_box(
        self,
        body: mujoco.MjsBody,
        instance: int,
        center: list[float],
        half_size: list[float],
        yaw: float = 0.0,
        robot_obstacle: bool = False,
    ) -> mujoco.MjsGeom:
        """A box geom; `robot_obstacle` boxes also collide with the robot."""
        geom = body.add_geom(type=_BOX, pos=center, size=half_size, quat=yaw_quat(yaw))
        geom.contype = SCENE_BIT
        geom.conaffinity = SCENE_BIT | (ROBOT_BIT if robot_obstacle else 0)
        self._geoms.append((geom, instance))
        return geom

    def add_floor(self, center: np.ndarray, half_size: np.ndarray) -> None:
        """The floor plane at z = 0, finite for rays (`half_size` (2,))."""
        floor = self.spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[*center, 0.0], size=[*half_size, 1.0]
        )
        floor.contype = floor.conaffinity = SCENE_BIT
        self._geoms.append((floor, self.new_instance("floor", FLOOR_ELEMENT_ID)))

    def furniture_body(self, furniture: Furniture) -> mujoco.MjsBody:
        """The static body holding a piece of furniture and the static objects it supports.

        Grouping geoms in bodies lets ray casting skip a whole piece whose bounding sphere a
        ray misses. The body sits at the world origin, so geoms keep world coordinates. Its
        inertial frame is set explicitly, unrotated at the furniture's centre: mj_multiRay
        places a body's bounding sphere by adding its box offset, expressed in the inertial
        frame, to the inertial position without rotating it, so a principal-axes inertial
        frame (the inferred one) puts the sphere in the wrong place and rays miss the body.
        A static body's mass plays no part in the simulation.
        """
        if furniture.id not in self._furniture_bodies:
            body = self.spec.worldbody.add_body()
            body.explicitinertial = True
            body.ipos, body.iquat = list(furniture.box.center), [1.0, 0.0, 0.0, 0.0]
            body.mass, body.inertia = 1.0, [1.0, 1.0, 1.0]
            self._furniture_bodies[furniture.id] = body
        return self._furniture_bodies[furniture.id]

    def add_local_box(
        self, furniture: Furniture, instance: int, local_center: list[float], half: list[float]
    ) -> None:
        """A box given in the furniture box's own frame (origin at its centre, yaw-aligned)."""
        box = furniture.box
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        lx, ly, lz = local_center
        center = [box.center[0] + c * lx - s * ly, box.center[1] + s * lx + c * ly]
        self.add_box(
            self.furniture_body(furniture),
            instance,
            [*center, box.center[2] + lz],
            half,
            box.yaw,
            robot_obstacle=True,
        )

    def geom_instance_table(self, ngeom: int) -> np.ndarray:
        table = np.zeros(ngeom, dtype=np.int32)
        for geom, instance in self._geoms:
            table[geom.id] = instance
        return table


def _add_table(builder: _Builder, furniture: Furniture, instance: int) -> None:
    cfg = builder.config
    sx, sy, sz = furniture.box.size
    top = min(cfg.table_top_thickness, sz / 2.0)
    leg = min(cfg.table_leg_width, sx / 4.0, sy / 4.0)
    builder.add_local_box(
        furniture, instance, [0.0, 0.0, sz / 2.0 - top / 2.0], [sx / 2, sy / 2, top / 2]
    )
    leg_half_height = (sz - top) / 2.0
    for ix in (-1, 1):
        for iy in (-1, 1):
            center = [ix * (sx - leg) / 2.0, iy * (sy - leg) / 2.0, -sz / 2.0 + leg_half_height]
            builder.add_local_box(furniture, instance, center, [leg / 2, leg / 2, leg_half_height])


def _shelf_back_sign(furniture: Furniture, walls: list[Wall], depth_axis: int) -> float:
    """+1 or -1: which end of the depth axis carries the back panel (the end nearer a wall;
    +1 if the scene has no walls or both ends are equally near)."""
    box = furniture.box
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    axis = np.array([c, s]) if depth_axis == 0 else np.array([-s, c])
    half_depth = box.size[depth_axis] / 2.0
    if not walls:
        return 1.0
    segments = shapely.MultiLineString([[w.a, w.b] for w in walls])
    ends = [np.asarray(box.center[:2]) + sign * half_depth * axis for sign in (1.0, -1.0)]
    near_plus, near_minus = (segments.distance(shapely.Point(end)) for end in ends)
    return 1.0 if near_plus <= near_minus else -1.0


def _add_shelf(builder: _Builder, furniture: Furniture, instance: int, walls: list[Wall]) -> None:
    """Open-front shelving. Its depth is the shorter horizontal side of the box; the back
    panel stands at the end of that axis nearer a wall, the front opposite it is open."""
    size = furniture.box.size
    depth_axis = 0 if size[0] < size[1] else 1
    width, depth, height = size[1 - depth_axis], size[depth_axis], size[2]
    back = _shelf_back_sign(furniture, walls, depth_axis)
    t = min(builder.config.panel_thickness, width / 4.0, depth / 4.0, height / 4.0)

    def add(along_width: float, along_depth: float, z: float, half: list[float]) -> None:
        """A panel given along (width, depth, z) of the unit, centred on its box centre."""
        center, half_size = [0.0, 0.0, z], [0.0, 0.0, half[2]]
        center[1 - depth_axis], center[depth_axis] = along_width, back * along_depth
        half_size[1 - depth_axis], half_size[depth_axis] = half[0], half[1]
        builder.add_local_box(furniture, instance, center, half_size)

    for side in (-1, 1):
        add(side * (width - t) / 2.0, 0.0, 0.0, [t / 2, depth / 2, height / 2])
    add(0.0, (depth - t) / 2.0, 0.0, [width / 2 - t, t / 2, height / 2])
    # A board's top is its surface; a surface at the unit's bottom is the floor itself.
    bottom = furniture.box.center[2] - height / 2.0
    board_tops = {min(s.z - bottom, height) for s in furniture.surfaces if s.relation == "in"}
    for board_top in sorted(board_tops | {height}):
        thickness = min(t, board_top)
        if thickness <= 1e-6:
            continue
        z = board_top - thickness / 2.0 - height / 2.0
        add(0.0, -t / 2.0, z, [width / 2 - t, (depth - t) / 2, thickness / 2])


def _add_furniture(builder: _Builder, furniture: Furniture, walls: list[Wall]) -> None:
    instance = builder.new_instance("furniture", furniture.id)
    if furniture.shape == "table":
        _add_table(builder, furniture, instance)
    elif furniture.shape == "shelf":
        _add_shelf(builder, furniture, instance, walls)
    else:
        half = [v / 2.0 for v in furniture.box.size]
        builder.add_local_box(furniture, instance, [0.0, 0.0, 0.0], half)


def _add_robot(builder: _Builder, robot: RobotBodyConfig) -> mujoco.MjsGeom:
    body = builder.spec.worldbody.add_body(name="robot")
    for axis in ([1, 0, 0], [0, 1, 0]):
        body.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
    body.add_joint(type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    half_height = (robot.top - robot.floor_clearance) / 2.0
    geom = body.add_geom(
        name="robot",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[robot.radius, half_height, 0.0],
        pos=[0.0, 0.0, robot.floor_clearance + half_height],
        rgba=[0.9, 0.4, 0.1, 1.0],
    )
    geom.contype, geom.conaffinity, geom.group = ROBOT_BIT, 0, ROBOT_GEOM_GROUP
    return geom


def build_world_model(
    scene: Scene,
    config: ModelConfig | None = None,
    *,
    robot: RobotBodyConfig | None = None,
    free_objects: Collection[str] = (),
) -> WorldModel:
    """Compile `scene` into a MuJoCo model.

    robot: add the robot body (qpos = x, y, yaw) if given.
    free_objects: ids of small objects to build as free bodies (the others are static).
    """
    config = config or ModelConfig()
    known = {obj.id for obj in scene.objects}
    unknown = sorted(set(free_objects) - known)
    if unknown:
        raise InputError(f"scene {scene.id!r} has no object {unknown[0]!r}")
    builder = _Builder(config)
    world = builder.spec.worldbody

    low, high = scene_extent(scene)
    builder.add_floor((low + high) / 2.0, (high - low) / 2.0 + config.floor_margin)

    for wall in scene.walls:
        a, b = np.asarray(wall.a, dtype=float), np.asarray(wall.b, dtype=float)
        length = float(np.linalg.norm(b - a))
        if length == 0.0:
            raise InputError(f"wall {wall.id!r} has zero length")
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        mid = (a + b) / 2.0
        half_size = [length / 2.0, wall.thickness / 2.0, wall.height / 2.0]
        instance = builder.new_instance("wall", wall.id)
        builder.add_box(world, instance, [*mid, wall.height / 2.0], half_size, yaw, True)

    for piece in scene.furniture:
        _add_furniture(builder, piece, scene.walls)

    furniture = scene.furniture_by_id()
    free_bodies: dict[str, mujoco.MjsBody] = {}
    for obj in scene.objects:
        instance = builder.new_instance("object", obj.id)
        half_size = [v / 2.0 for v in obj.box.size]
        if obj.id in free_objects:
            body = world.add_body(pos=list(obj.box.center), quat=yaw_quat(obj.box.yaw))
            body.add_freejoint()
            geom = builder.add_box(body, instance, [0.0, 0.0, 0.0], half_size)
            geom.density = config.object_density
            free_bodies[obj.id] = body
        else:
            holder = world
            if obj.support is not None and obj.support.furniture in furniture:
                holder = builder.furniture_body(furniture[obj.support.furniture])
            builder.add_box(holder, instance, list(obj.box.center), half_size, obj.box.yaw)

    robot_geom = _add_robot(builder, robot) if robot is not None else None
    model = builder.spec.compile()
    return WorldModel(
        model=model,
        geom_instance=builder.geom_instance_table(model.ngeom),
        elements=tuple(builder.elements),
        robot_body=int(model.body("robot").id) if robot is not None else None,
        robot_geom=robot_geom.id if robot_geom is not None else None,
        object_bodies={oid: body.id for oid, body in free_bodies.items()},
    )
