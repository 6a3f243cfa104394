"""Physics-aware placement: drop small objects onto their supports in MuJoCo and let them settle.

Every object resting on a built surface (a furniture top, a shelf board, the floor) becomes a
free body, starts `drop_height` above its analytic resting pose (box bottom on the surface)
and is simulated, all at once, until every object is at rest or `max_time` has passed. An
object then must rest on its support: bottom within `z_tolerance` of the surface, tilted by
at most `max_tilt_deg`, footprint inside the support's, not sunk into anything. One that is
not (it fell, toppled or is wedged) is logged, returned as a `SettleIssue` and put back at its
analytic pose. Objects on a level MuJoCo does not build (inside drawers and cabinets, or any
level of a solid box below its top) are not simulated and keep their pose. MuJoCo is
deterministic, so the result is too.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from heven.core import Box3D
from heven.world.mjcf import ModelConfig, build_world_model
from heven.world.scene import BoxSpec, Furniture, Scene, SmallObject

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class SettleConfig:
    """Parameters of settling (metres, seconds, degrees)."""

    drop_height: float = 0.005
    max_time: float = 2.0
    rest_speed: float = 0.01  # m/s (and rad/s): below it an object counts as at rest
    rest_duration: float = 0.1  # all objects at rest this long ends the simulation
    z_tolerance: float = 0.02
    max_tilt_deg: float = 10.0
    max_penetration: float = 0.005
    model: ModelConfig = field(default_factory=ModelConfig)


@dataclass(frozen=True, slots=True)
class SettleIssue:
    """An object that did not settle on its support and was put back at its analytic pose."""

    object_id: str
    reason: str


@dataclass(frozen=True)
class SettleResult:
    """The settled scene, the objects that had to be put back, and the simulated seconds."""

    scene: Scene
    issues: list[SettleIssue]
    simulated_time: float


def support_height(scene: Scene, obj: SmallObject) -> float | None:
    """World z of the surface that holds `obj` (0 for the floor); None if the scene does not
    name it."""
    if obj.support is None:
        return 0.0
    furniture = scene.furniture_by_id().get(obj.support.furniture)
    if furniture is None:
        return None
    try:
        return furniture.surface(obj.support.surface).z
    except KeyError:
        return None


def _is_built_surface(
    furniture: Furniture | None, obj: SmallObject, surface_z: float, tolerance: float
) -> bool:
    """Whether MuJoCo builds the surface `obj` rests on: the floor, a furniture top, or a shelf
    board. Drawer and cabinet floors, and any other level inside a solid box, are not."""
    if obj.support is None:
        return True
    if furniture is None:
        return False
    at_top = abs(surface_z - furniture.box.to_box().top_z) <= tolerance
    return at_top or (furniture.shape == "shelf" and obj.support.relation == "in")


def _resting_box(obj: SmallObject, surface_z: float, lift: float = 0.0) -> BoxSpec:
    x, y, _ = obj.box.center
    z = surface_z + obj.box.size[2] / 2.0 + lift
    return obj.box.model_copy(update={"center": [x, y, z]})


def _check(
    obj: SmallObject,
    support: Furniture | None,
    surface_z: float,
    rotation: np.ndarray,
    box: Box3D,
    penetration: float,
    config: SettleConfig,
) -> str | None:
    """Why the settled `box` (rotation (3, 3)) does not rest on its support, or None."""
    tilt = math.degrees(math.acos(min(1.0, abs(rotation[2, 2]))))
    if tilt > config.max_tilt_deg:
        return f"tilted {tilt:.0f} degrees"
    if abs(box.bottom_z - surface_z) > config.z_tolerance:
        return f"bottom {box.bottom_z:.3f} m, its surface is at {surface_z:.3f} m"
    if support is not None and not support.box.to_box().contains_xy(box.footprint()).all():
        return f"footprint leaves {support.id!r}"
    if penetration > config.max_penetration:
        return f"sunk {penetration * 1000:.0f} mm into a neighbour"
    return None


def settle(scene: Scene, config: SettleConfig | None = None) -> SettleResult:
    """Drop the scene's supported objects and return their settled poses (see the module)."""
    config = config or SettleConfig()
    furniture = scene.furniture_by_id()
    heights: dict[str, float] = {}
    issues: list[SettleIssue] = []
    for obj in scene.objects:
        surface_z = support_height(scene, obj)
        support = furniture.get(obj.support.furniture) if obj.support else None
        if surface_z is None:
            issues.append(SettleIssue(obj.id, "its support is not in the scene; left as is"))
        elif _is_built_surface(support, obj, surface_z, config.z_tolerance):
            heights[obj.id] = surface_z
    dropped = scene.model_copy(
        update={
            "objects": [
                o.model_copy(update={"box": _resting_box(o, heights[o.id], config.drop_height)})
                if o.id in heights
                else o
                for o in scene.objects
            ]
        }
    )
    world = build_world_model(dropped, config.model, free_objects=heights.keys())
    model, data = world.model, mujoco.MjData(world.model)
    mujoco.mj_forward(model, data)
    rest_steps = max(1, round(config.rest_duration / model.opt.timestep))
    at_rest = 0
    while heights and data.time < config.max_time and at_rest < rest_steps:
        mujoco.mj_step(model, data)
        at_rest = 0 if np.abs(data.qvel).max() > config.rest_speed else at_rest + 1

    penetration = np.zeros(model.nbody)
    for contact in data.contact[: data.ncon]:
        for geom in contact.geom:
            body = model.geom_bodyid[geom]
            penetration[body] = max(penetration[body], -contact.dist)

    objects = []
    for obj in scene.objects:
        if obj.id not in world.object_bodies:
            objects.append(obj)
            continue
        body = world.object_bodies[obj.id]
        rotation = data.xmat[body].reshape(3, 3)
        yaw = math.atan2(rotation[1, 0], rotation[0, 0])
        settled = BoxSpec(center=data.xpos[body].tolist(), size=obj.box.size, yaw=yaw)
        support = furniture.get(obj.support.furniture) if obj.support else None
        reason = _check(
            obj, support, heights[obj.id], rotation, settled.to_box(), penetration[body], config
        )
        if reason is not None:
            log.warning(
                "object %r did not settle (%s); put back at its resting pose", obj.id, reason
            )
            issues.append(SettleIssue(obj.id, reason))
            settled = _resting_box(obj, heights[obj.id])
        objects.append(obj.model_copy(update={"box": settled}))
    log.info("settled %d objects in %.2f simulated s", len(heights), data.time)
    return SettleResult(scene.model_copy(update={"objects": objects}), issues, float(data.time))


def settle_objects(scene: Scene, config: SettleConfig | None = None) -> Scene:
    """`scene` with its supported small objects settled by simulation (see `settle`)."""
    return settle(scene, config).scene
