"""The robot's RGB-D camera: depth and ground-truth instance ids by ray casting.

One ray per pixel through the pinhole model of `CameraIntrinsics.from_fov`. Rays are cast in
unit-depth directions, so the hit distance is the z-depth along the optical axis directly.
Two backends compute the same thing (`CameraConfig.backend`, `DepthCamera.backend` names the
one that runs):
- "numba": `raycast.FaceCaster`, face by face over the model's boxes and floor plane, compiled
  with numba (optional dependency), about 20 times faster at 128 x 96;
- "mujoco": `mujoco.mj_multiRay`, any geom type;
- "auto" (default): numba when it imports and every ray-visible geom is a box or a plane,
  else mujoco.
A pixel whose z-depth falls outside [min_depth, max_depth] or whose ray hits nothing reads NaN
in depth and 0 in the instance image, as an RGB-D camera returns no measurement there. The
robot's own body is excluded from the rays.

Default mount (RealSense-like, 128 x 96 pixels, 90 degrees horizontal, so 73.7 degrees
vertical): 1.1 m above the floor, 0.15 m ahead of the robot centre, tilted 15 degrees down,
so the view spans 21.9 degrees above to 51.9 degrees below the horizon. Then
- a table top at 0.75 m is 0.35 m below the camera: 19 degrees down at 1 m, 7 degrees down
  at 3 m, inside the view and seen from above, so what lies on it is visible;
- shelf levels from the floor up to 1.5 m are in view from 1 m (1.5 m is 21.8 degrees up),
  and up to 1.9 m from 2 m;
- the floor is visible from 0.86 m ahead of the camera onwards.

RGB, optional, comes from `mujoco.Renderer` when an OpenGL backend exists (MUJOCO_GL=egl or
osmesa, or a display); without one, frames carry no RGB and a warning is logged once.
"""

from __future__ import annotations

import copy
import logging
import math
import os
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from heven.core import CameraIntrinsics, Frame, InputError, Pose2D
from heven.world import raycast
from heven.world.mjcf import ROBOT_GEOM_GROUP, SceneElement, WorldModel

log = logging.getLogger(__name__)

_UNBOUNDED_HALF_HEIGHT = 1e6  # m, see `_ray_model`

Backend = Literal["auto", "numba", "mujoco"]
BACKENDS: tuple[str, ...] = ("auto", "numba", "mujoco")


@dataclass(frozen=True, slots=True)
class CameraConfig:
    """Resolution (pixels), field of view (degrees), depth range (m) and mount of the camera.

    mount_height: m above the floor; mount_forward: m ahead of the robot centre along its
    heading; tilt_deg: downward pitch of the optical axis; rgb: also render colour (needs GL);
    backend: how rays are cast ("auto", "numba" or "mujoco", see the module docstring).
    """

    width: int = 128
    height: int = 96
    hfov_deg: float = 90.0
    min_depth: float = 0.2
    max_depth: float = 6.0
    mount_height: float = 1.1
    mount_forward: float = 0.15
    tilt_deg: float = 15.0
    rgb: bool = False
    backend: Backend = "auto"

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise InputError(f"camera backend must be one of {BACKENDS}, got {self.backend!r}")
        if self.width < 1 or self.height < 1:
            raise InputError(f"camera resolution must be positive, got {self.width}x{self.height}")
        if not 0.0 < self.hfov_deg < 180.0:
            raise InputError(f"camera hfov_deg must be in (0, 180), got {self.hfov_deg}")
        if not 0.0 <= self.min_depth < self.max_depth:
            raise InputError(f"camera needs 0 <= min_depth < max_depth, got {self}")

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.from_fov(self.width, self.height, math.radians(self.hfov_deg))

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view, degrees."""
        intr = self.intrinsics
        return math.degrees(2.0 * math.atan((self.height / 2.0) / intr.fy))


def world_from_camera(pose: Pose2D, config: CameraConfig) -> np.ndarray:
    """(4, 4) transform from the camera frame (x right, y down, z forward) to the world.

    Columns: right = (sin yaw, -cos yaw, 0), forward = (cos tilt cos yaw, cos tilt sin yaw,
    -sin tilt), down = forward x right, written out (np.cross costs more than the frame)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    ct, st = math.cos(math.radians(config.tilt_deg)), math.sin(math.radians(config.tilt_deg))
    fx, fy, fz = ct * c, ct * s, -st
    rx, ry = s, -c
    down = (-fz * ry, fz * rx, fx * ry - fy * rx)
    return np.array(
        [
            [rx, down[0], fx, pose.x + config.mount_forward * c],
            [ry, down[1], fy, pose.y + config.mount_forward * s],
            [0.0, down[2], fz, config.mount_height],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


@dataclass(frozen=True)
class InstanceImage:
    """Ground truth for one frame, world side only: which scene element each pixel sees.

    ids: (H, W) int32 instance ids, 0 where nothing was measured; `world.element(id)` names it.
    """

    ids: np.ndarray
    world: WorldModel

    def element_at(self, row: int, col: int) -> SceneElement | None:
        return self.world.element(int(self.ids[row, col]))

    def mask(self, element: SceneElement) -> np.ndarray:
        """(H, W) bool, the pixels that see `element`."""
        return self.ids == self.world.instance_id(element.kind, element.id)

    def pixel_counts(self) -> dict[SceneElement, int]:
        """Visible elements and how many pixels each covers."""
        ids, counts = np.unique(self.ids[self.ids > 0], return_counts=True)
        return {self.world.elements[i - 1]: int(n) for i, n in zip(ids, counts, strict=True)}


def _ray_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of `model` whose geoms' bounding boxes reach (practically) infinitely far up and
    down, for mj_multiRay.

    mj_multiRay skips a geom for a ray whose azimuth or elevation lies outside the range its
    bounding box's eight corners span as seen from the ray origin. For elevation that range is
    too narrow whenever the nearest point of a box is not a corner (facing a wall, the bottom
    and top strips of the wall were skipped and the floor behind it showed through). Azimuth
    extremes of an upright box do lie at its corners, so only the vertical extent is widened:
    elevation culling is off, azimuth and distance culling stay. Collisions keep the original
    model; every static geom here is upright (yaw only), so local z is world z. (A second
    mj_multiRay fault, with bodies' bounding spheres, is avoided in `mjcf`.)
    """
    ray_model = copy.deepcopy(model)
    ray_model.geom_aabb[:, 5] = _UNBOUNDED_HALF_HEIGHT
    return ray_model


class DepthCamera:
    """Casts the camera's rays into a world model. Holds its own MjData (the scene is static;
    only the robot moves, and its body is excluded), so geom poses are those of the model's
    initial configuration for the camera's whole life, whichever backend casts.

    backend: the backend that runs, "numba" or "mujoco" (never "auto").
    """

    def __init__(self, world: WorldModel, config: CameraConfig | None = None) -> None:
        self.world = world
        self.config = config or CameraConfig()
        self.intrinsics = self.config.intrinsics
        self._model = _ray_model(world.model)
        self._data = mujoco.MjData(self._model)
        mujoco.mj_kinematics(self._model, self._data)
        self._directions = self.intrinsics.ray_directions().reshape(-1, 3)  # (N, 3) unit depth
        self._cutoff = self.config.max_depth * float(np.linalg.norm(self._directions, axis=1).max())
        n = self._directions.shape[0]
        self._geom_ids = np.empty(n, dtype=np.int32)
        self._distances = np.empty(n, dtype=np.float64)
        self._exclude = -1 if world.robot_body is None else world.robot_body
        self._caster = self._make_caster()
        self.backend: str = "mujoco" if self._caster is None else "numba"
        self._renderer = self._make_renderer() if self.config.rgb else None

    def capture(self, pose: Pose2D, time: float) -> tuple[Frame, InstanceImage]:
        """A frame from the robot at `pose` and its instance image (both (H, W))."""
        transform = world_from_camera(pose, self.config)
        shape = (self.config.height, self.config.width)
        if self._caster is not None:
            depth, ids = (a.reshape(shape) for a in self._caster.cast(transform))
        else:
            depth, ids = self._multi_ray(transform, shape)
        frame = Frame(
            time=time,
            depth=depth,
            intrinsics=self.intrinsics,
            world_from_camera=transform,
            rgb=self._render(transform) if self._renderer is not None else None,
        )
        return frame, InstanceImage(ids, self.world)

    def _multi_ray(self, transform: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, ...]:
        """(H, W) float32 depth (NaN: no measurement) and int32 instance ids by mj_multiRay."""
        rays = self._directions @ transform[:3, :3].T
        mujoco.mj_multiRay(
            self._model,
            self._data,
            transform[:3, 3],
            rays.ravel(),
            None,
            1,
            self._exclude,
            self._geom_ids,
            self._distances,
            len(self._geom_ids),
            self._cutoff,
        )
        depth, geom_ids = self._distances.reshape(shape), self._geom_ids.reshape(shape)
        measured = (geom_ids >= 0) & (depth >= self.config.min_depth)
        measured &= depth <= self.config.max_depth
        ids = np.zeros(shape, dtype=np.int32)
        ids[measured] = self.world.geom_instance[geom_ids[measured]]
        return np.where(measured, depth, np.nan).astype(np.float32), ids

    def _make_caster(self) -> raycast.FaceCaster | None:
        """The numba face caster, or None for mj_multiRay (see `CameraConfig.backend`)."""
        backend = self.config.backend
        if backend == "mujoco":
            return None
        if not raycast.available():
            if backend == "numba":
                raise InputError(
                    "camera backend 'numba' needs the numba package (pip install numba)"
                )
            return None
        try:
            faces = raycast.scene_faces(self._model, self._data, self._exclude)
        except raycast.UnsupportedGeometry as err:
            if backend == "numba":
                raise InputError(f"camera backend 'numba': {err}") from None
            log.info("camera uses mj_multiRay: %s", err)
            return None
        config = self.config
        return raycast.FaceCaster(
            faces, self.intrinsics, config.min_depth, config.max_depth, self.world.geom_instance
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _make_renderer(self) -> mujoco.Renderer | None:
        if not (os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY")):
            log.warning("RGB disabled: no OpenGL backend (set MUJOCO_GL=egl or osmesa)")
            return None
        self._model.vis.global_.fovy = self.config.vfov_deg  # the free camera's vertical FOV
        try:
            return mujoco.Renderer(self._model, self.config.height, self.config.width)
        except Exception as err:  # the GL backend failed: MuJoCo raises several error types
            log.warning("RGB disabled: mujoco.Renderer could not start OpenGL (%s)", err)
            return None

    def _render(self, transform: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 from a free camera placed at the camera's pose."""
        forward = transform[:3, 2]
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.distance = 1.0
        camera.lookat[:] = transform[:3, 3] + forward
        camera.azimuth = math.degrees(math.atan2(forward[1], forward[0]))
        camera.elevation = math.degrees(math.asin(forward[2]))
        option = mujoco.MjvOption()
        option.geomgroup[ROBOT_GEOM_GROUP] = 0
        self._renderer.update_scene(self._data, camera, option)
        return self._renderer.render()
