import math

import mujoco
import numpy as np
import pytest
from sim_scenes import box, resting, solid, table, walled_room

from heven.core import InputError, Pose2D
from heven.world.mjcf import SceneElement, build_world_model
from heven.world.sensor import CameraConfig, DepthCamera, world_from_camera

# An odd resolution puts the principal point on a pixel centre: pixel (ROW, COL) is the axis.
LEVEL = CameraConfig(width=33, height=25, tilt_deg=0.0, mount_height=1.0, mount_forward=0.15)
ROW, COL = 12, 16


def capture(scene, pose, config=LEVEL):
    return DepthCamera(build_world_model(scene), config).capture(pose, time=1.5)


def test_a_wall_ahead_reads_its_distance_as_z_depth_in_every_pixel():
    # robot at x = 2 facing east: camera at x = 2.15, east wall's inner face at x = 5.95; the
    # wall is 10 m wide, so the whole image row through the axis sees it
    frame, instances = capture(walled_room(6.0, 10.0), Pose2D(2.0, 5.0, 0.0))
    assert frame.depth[ROW, COL] == pytest.approx(3.8, abs=0.01)
    assert instances.element_at(ROW, COL) == SceneElement("wall", "east")
    on_wall = instances.mask(SceneElement("wall", "east"))
    assert on_wall[ROW].all()
    # and from the floor (1 m below the camera) up to the wall's top (1.5 m above): 2.5 m of
    # wall at 3.8 m is 2 * atan(...) of the view, counted in rows of fy = 16.5 px
    rows = on_wall[:, COL].sum()
    expected_rows = 16.5 * (1.5 / 3.8) + 16.5 * (1.0 / 3.8)
    assert abs(rows - expected_rows) <= 1.5
    # z-depth, not ray length: a plane facing the camera has one depth across the image
    assert np.allclose(frame.depth[on_wall], 3.8, atol=1e-6)
    assert frame.time == 1.5 and frame.depth.dtype == np.float32


def test_a_box_at_the_image_centre_maps_to_its_furniture_id():
    scene = walled_room(6.0, 6.0, furniture=[solid("dresser", (4.0, 4.0, 0.5), (0.6, 0.6, 1.2))])
    # look at the dresser diagonally from (1, 1): the axis meets the corner nearest the camera
    pose = Pose2D(1.0, 1.0, math.pi / 4)
    frame, instances = capture(scene, pose)
    assert instances.element_at(ROW, COL) == SceneElement("furniture", "dresser")
    camera_xy = np.array([1.0, 1.0]) + 0.15 * np.array([math.cos(pose.yaw), math.sin(pose.yaw)])
    corner = np.array([3.7, 3.7])
    assert frame.depth[ROW, COL] == pytest.approx(np.linalg.norm(corner - camera_xy), abs=0.01)
    assert instances.pixel_counts()[SceneElement("furniture", "dresser")] > 10


def test_beyond_the_depth_range_and_too_near_read_nan_and_no_instance():
    far, far_ids = capture(walled_room(10.0, 4.0), Pose2D(1.0, 2.0, 0.0))  # wall 8.8 m away
    assert np.isnan(far.depth[ROW, COL]) and far_ids.ids[ROW, COL] == 0
    near, near_ids = capture(walled_room(10.0, 4.0), Pose2D(9.75, 2.0, 0.0))  # wall 0.05 m away
    assert np.isnan(near.depth).all() and (near_ids.ids == 0).all()
    measured = ~np.isnan(far.depth)
    assert (far_ids.ids[measured] > 0).all() and (far.depth[measured] <= 6.0).all()


def test_tilted_axis_meets_the_floor_where_trigonometry_says():
    config = CameraConfig(width=33, height=25, tilt_deg=15.0, mount_height=1.1)
    frame, instances = capture(walled_room(20.0, 20.0), Pose2D(3.0, 10.0, 0.0), config)
    assert frame.depth[ROW, COL] == pytest.approx(1.1 / math.sin(math.radians(15.0)), abs=1e-3)
    assert instances.element_at(ROW, COL) == SceneElement("floor", "floor")
    # back-projected floor pixels lie on z = 0
    rays = config.intrinsics.ray_directions()
    floor = instances.ids == instances.world.instance_id("floor", "floor")
    points = (rays * frame.depth[..., None])[floor] @ frame.world_from_camera[:3, :3].T
    points += frame.world_from_camera[:3, 3]
    assert np.allclose(points[:, 2], 0.0, atol=1e-6)


def test_world_from_camera_is_a_rigid_transform_with_the_mount_offsets():
    config = CameraConfig(tilt_deg=30.0, mount_height=1.2, mount_forward=0.2)
    transform = world_from_camera(Pose2D(1.0, 2.0, math.pi / 2), config)
    rotation = transform[:3, :3]
    assert np.allclose(rotation.T @ rotation, np.eye(3)) and np.linalg.det(
        rotation
    ) == pytest.approx(1)
    assert np.allclose(transform[:3, 3], [1.0, 2.2, 1.2])
    assert np.allclose(transform[:3, 2], [0.0, math.cos(math.pi / 6), -0.5])  # optical axis
    assert np.allclose(transform[:3, 0], [1.0, 0.0, 0.0])  # image right = world +x facing +y


def test_default_view_sees_table_height_from_one_to_three_metres():
    config = CameraConfig()
    half_vfov = config.vfov_deg / 2.0
    for distance in (1.0, 3.0):
        below = math.degrees(math.atan2(config.mount_height - 0.75, distance))
        assert config.tilt_deg - half_vfov < below < config.tilt_deg + half_vfov


def test_bad_camera_config_is_refused():
    with pytest.raises(InputError):
        CameraConfig(min_depth=3.0, max_depth=2.0)
    with pytest.raises(InputError):
        CameraConfig(width=0)


ROTATED = [
    solid("crate", (2.0, 3.0, 0.4), (1.0, 0.4, 0.8), yaw=0.7),
    {
        **table("desk", (4.0, 1.5), (1.4, 0.7, 0.75)),
        "box": box((4.0, 1.5, 0.375), (1.4, 0.7, 0.75), -0.4),
    },
]
ROTATED_OBJECTS = [resting("book", (4.1, 1.5), (0.2, 0.15, 0.05), "desk", 0.75, yaw=1.0)]


@pytest.mark.parametrize(
    "pose",
    [Pose2D(1.0, 0.6, 0.3), Pose2D(3.5, 2.5, -2.5), Pose2D(7.9, 1.4, 0.1), Pose2D(0.6, 0.6, 0.6)],
)
@pytest.mark.parametrize("rotated", [False, True])
@pytest.mark.parametrize("backend", ["mujoco", "numba"])
def test_depth_and_ids_match_one_mj_ray_per_pixel(two_rooms, pose, rotated, backend):
    """Reference: mj_ray tests every geom for every pixel (no culling), on the original model."""
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba camera backend needs numba")
    scene = walled_room(6.0, 4.0, ROTATED, ROTATED_OBJECTS) if rotated else two_rooms
    world = build_world_model(scene)
    config = CameraConfig(width=20, height=15, backend=backend)
    camera = DepthCamera(world, config)
    assert camera.backend == backend
    frame, instances = camera.capture(pose, time=0.0)
    data = mujoco.MjData(world.model)
    mujoco.mj_kinematics(world.model, data)
    rays = config.intrinsics.ray_directions() @ frame.world_from_camera[:3, :3].T
    origin = frame.world_from_camera[:3, 3].copy()
    geom = np.array([-1], dtype=np.int32)
    for row, col in np.ndindex(*rays.shape[:2]):
        depth = mujoco.mj_ray(world.model, data, origin, rays[row, col].copy(), None, 1, -1, geom)
        in_range = geom[0] >= 0 and config.min_depth <= depth <= config.max_depth
        if in_range:
            assert frame.depth[row, col] == pytest.approx(depth, abs=1e-6)
            assert instances.ids[row, col] == world.geom_instance[geom[0]]
        else:
            assert np.isnan(frame.depth[row, col]) and instances.ids[row, col] == 0


def test_without_an_opengl_backend_rgb_is_skipped_with_a_warning(caplog, monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    config = CameraConfig(width=32, height=24, rgb=True)
    camera = DepthCamera(build_world_model(walled_room(6.0, 4.0)), config)
    frame, _ = camera.capture(Pose2D(2.0, 2.0, 0.0), time=0.0)
    camera.close()
    assert frame.rgb is None and "RGB disabled" in caplog.text
    assert frame.depth[12, 16] == pytest.approx(3.8, abs=0.01)  # depth needs no OpenGL
