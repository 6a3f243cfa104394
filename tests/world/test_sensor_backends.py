"""The numba face caster against MuJoCo's own ray casting.

On generated homes the reference is the mj_multiRay backend (itself checked against one
mj_ray per pixel in test_sensor.py); in the corner cases (camera inside a box, below the
floor plane, beside a wall that reaches behind it, invisible geoms) it is one `mj_ray` per
pixel on the original model, which culls nothing.
"""

import math

import mujoco
import numpy as np
import pytest
from sim_scenes import solid, walled_room

from heven.core import InputError, Pose2D
from heven.world.mjcf import SceneElement, WorldModel, build_world_model
from heven.world.robot import SimRobot, sample_free_pose
from heven.world.sensor import CameraConfig, DepthCamera

pytest.importorskip("numba", reason="the numba camera backend needs numba")

AGREEMENT = 0.995  # least fraction of pixels on which the two backends must agree
DEPTH_TOLERANCE = 1e-4  # m


def mj_ray_reference(world: WorldModel, config: CameraConfig, frame) -> tuple:
    """(H, W) depth (NaN: no measurement) and instance ids from one mj_ray per pixel."""
    data = mujoco.MjData(world.model)
    mujoco.mj_kinematics(world.model, data)
    rays = config.intrinsics.ray_directions() @ frame.world_from_camera[:3, :3].T
    origin = frame.world_from_camera[:3, 3].copy()
    exclude = -1 if world.robot_body is None else world.robot_body
    depth = np.full(rays.shape[:2], np.nan)
    ids = np.zeros(rays.shape[:2], dtype=np.int32)
    geom = np.array([-1], dtype=np.int32)
    for row, col in np.ndindex(*rays.shape[:2]):
        ray = rays[row, col].copy()
        hit = mujoco.mj_ray(world.model, data, origin, ray, None, 1, exclude, geom)
        if geom[0] >= 0 and config.min_depth <= hit <= config.max_depth:
            depth[row, col], ids[row, col] = hit, world.geom_instance[geom[0]]
    return depth, ids


def assert_same_pixels(frame, ids, depth_ref, ids_ref, tolerance=1e-6):
    assert np.array_equal(np.isnan(frame.depth), np.isnan(depth_ref))
    measured = ~np.isnan(depth_ref)
    assert np.allclose(frame.depth[measured], depth_ref[measured], atol=tolerance)
    assert np.array_equal(ids, ids_ref)


@pytest.mark.parametrize("seed", [0, 1])
def test_numba_matches_mj_multiray_on_generated_homes(seed):
    from heven.world.generation import generate_scene

    robot = SimRobot(generate_scene("multi-room", seed))  # its cylinder is excluded from rays
    fast = DepthCamera(robot.world, CameraConfig(backend="auto"))
    slow = DepthCamera(robot.world, CameraConfig(backend="mujoco"))
    assert (fast.backend, slow.backend) == ("numba", "mujoco")
    rng = np.random.default_rng(seed)
    total = nan_agree = depth_agree = id_agree = measured = 0
    seen: set[SceneElement] = set()
    for _ in range(12):
        pose = sample_free_pose(robot, rng)
        (frame, instances), (ref, ref_instances) = fast.capture(pose, 0.0), slow.capture(pose, 0.0)
        both = ~np.isnan(frame.depth) & ~np.isnan(ref.depth)
        nan_agree += int((np.isnan(frame.depth) == np.isnan(ref.depth)).sum())
        depth_agree += int((np.abs(frame.depth - ref.depth)[both] <= DEPTH_TOLERANCE).sum())
        depth_agree += int((~both).sum())  # NaN pixels are judged by the NaN pattern
        id_agree += int((instances.ids == ref_instances.ids).sum())
        measured += int(both.sum())
        total += frame.depth.size
        seen |= set(ref_instances.pixel_counts())
    assert nan_agree >= AGREEMENT * total
    assert depth_agree >= AGREEMENT * total
    assert id_agree >= AGREEMENT * total
    # the views are not trivial: mostly measured, walls, furniture and the floor among them
    assert measured >= 0.5 * total
    assert {e.kind for e in seen} >= {"floor", "wall", "furniture"}


CORNER_CASES = {
    # the camera (x 2.15, z 1.1) inside a 1 x 1 x 2 m cabinet: MuJoCo reports its inner faces
    "inside a box": (
        walled_room(6.0, 4.0, [solid("cabinet", (2.1, 2.0, 1.0), (1.0, 1.0, 2.0))]),
        Pose2D(2.0, 2.0, 0.4),
        CameraConfig(width=24, height=18),
    ),
    # below the floor plane, looking up: the plane is one-sided and not hit from behind
    "below the floor": (
        walled_room(6.0, 4.0, [solid("cabinet", (4.0, 2.0, 0.5), (0.6, 0.6, 1.0))]),
        Pose2D(2.0, 2.0, 0.2),
        CameraConfig(width=24, height=18, mount_height=-0.3, tilt_deg=-30.0),
    ),
    # along the south wall, 0.15 m from its face: the wall reaches behind the camera's plane
    "beside a wall": (
        walled_room(6.0, 4.0, [solid("cabinet", (4.5, 0.6, 0.4), (0.6, 0.6, 0.8), yaw=0.3)]),
        Pose2D(1.0, 0.2, 0.25),
        CameraConfig(width=24, height=18),
    ),
}


@pytest.mark.parametrize("case", list(CORNER_CASES))
def test_numba_matches_one_mj_ray_per_pixel_in_corner_cases(case):
    scene, pose, config = CORNER_CASES[case]
    world = build_world_model(scene)
    camera = DepthCamera(world, config)
    assert camera.backend == "numba"
    frame, instances = camera.capture(pose, 0.0)
    assert_same_pixels(frame, instances.ids, *mj_ray_reference(world, config, frame))
    if case == "inside a box":
        assert (instances.ids == world.instance_id("furniture", "cabinet")).all()
    if case == "below the floor":
        assert not instances.mask(SceneElement("floor", "floor")).any()


def xml_world(extra_geom: str) -> WorldModel:
    """A floor, a red box 3 m ahead of the origin and `extra_geom`, one element per geom."""
    xml = f"""<mujoco><worldbody>
      <geom type="plane" size="10 10 1"/>
      <geom type="box" pos="3 0 0.5" size="0.5 2 0.5" rgba="1 0 0 1"/>
      {extra_geom}
    </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    elements = tuple(SceneElement("furniture", f"g{g}") for g in range(model.ngeom))
    return WorldModel(model, np.arange(1, model.ngeom + 1, dtype=np.int32), elements)


def test_invisible_geoms_are_ignored_like_mj_ray():
    world = xml_world('<geom type="box" pos="1.5 0 0.8" size="0.2 0.5 0.5" rgba="0 1 0 0"/>')
    config = CameraConfig(width=24, height=18, mount_forward=0.0)
    camera = DepthCamera(world, config)
    frame, instances = camera.capture(Pose2D(0.0, 0.0, 0.0), 0.0)
    assert_same_pixels(frame, instances.ids, *mj_ray_reference(world, config, frame))
    assert 3 not in instances.ids and 2 in instances.ids  # the red box shows, the ghost not


def test_other_geom_types_fall_back_to_mj_multiray_or_are_refused():
    world = xml_world('<geom type="sphere" pos="1.5 0 0.8" size="0.3"/>')
    auto = DepthCamera(world, CameraConfig(width=24, height=18))
    assert auto.backend == "mujoco"
    _, instances = auto.capture(Pose2D(0.0, 0.0, 0.0), 0.0)
    assert 3 in instances.ids  # the sphere is seen
    with pytest.raises(InputError, match="sphere"):
        DepthCamera(world, CameraConfig(width=24, height=18, backend="numba"))
    with pytest.raises(InputError, match="backend"):
        CameraConfig(backend="embree")


def test_faces_beyond_the_depth_range_are_not_measured_but_still_occlude_nothing():
    # the east wall's inner face 5.8 m ahead; a 4 m range sees nothing of it, and the floor
    # beyond 4 m is unmeasured too, while nearer floor is: the same in both backends
    scene = walled_room(8.0, 4.0)
    config = CameraConfig(width=24, height=18, max_depth=4.0, backend="numba")
    world = build_world_model(scene)
    frame, instances = DepthCamera(world, config).capture(Pose2D(2.0, 2.0, 0.0), 0.0)
    assert_same_pixels(frame, instances.ids, *mj_ray_reference(world, config, frame))
    assert not instances.mask(SceneElement("wall", "east")).any()
    assert np.nanmax(frame.depth) <= 4.0 and instances.mask(SceneElement("floor", "floor")).any()
    assert math.isnan(frame.depth[0, 12])  # top row: the wall beyond range


def test_without_numba_auto_runs_mj_multiray_and_numba_is_refused(monkeypatch):
    from heven.world import raycast

    monkeypatch.setattr(raycast, "available", lambda: False)
    world = build_world_model(walled_room(6.0, 4.0))
    camera = DepthCamera(world, CameraConfig(width=33, height=25, tilt_deg=0.0))
    assert camera.backend == "mujoco"
    frame, _ = camera.capture(Pose2D(2.0, 2.0, 0.0), 0.0)
    assert frame.depth[12, 16] == pytest.approx(3.8, abs=1e-6)  # east wall's face at x 5.95
    with pytest.raises(InputError, match="numba"):
        DepthCamera(world, CameraConfig(backend="numba"))
