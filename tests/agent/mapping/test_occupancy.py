import math
from dataclasses import replace

import numpy as np
import pytest

from heven.agent.mapping.occupancy import FORMAT_VERSION, OccupancyConfig, OccupancyMap
from heven.core import CameraIntrinsics, Frame, InputError, Observation, Pose2D
from heven.core.grid import FloorGrid
from mocks.box_world import Box, camera_pose, render_depth

RES = 0.05
INTRINSICS = CameraIntrinsics.from_fov(41, 31, math.radians(60.0))
LEVEL = 0.0  # camera tilt, rad
TILTED = math.radians(15.0)
ORIGIN = Pose2D(0.0, 0.0, 0.0)


def observe(boxes, pose=ORIGIN, height=1.0, tilt=LEVEL, time=0.0, intrinsics=INTRINSICS):
    """An observation from a camera at `pose`, `height` m up, right above the robot centre."""
    transform = camera_pose(pose, height, 0.0, tilt)
    depth = render_depth(boxes, transform, intrinsics, max_depth=6.0)
    return Observation(time, pose, Frame(time, depth, intrinsics, transform))


def cell(m: OccupancyMap, x: float, y: float) -> tuple[int, int]:
    col, row = np.floor((np.array([x, y]) - m.origin) / m.resolution).astype(int)
    return row, col


def state(m: OccupancyMap, x: float, y: float) -> str:
    row, col = cell(m, x, y)
    if m.occupied[row, col]:
        return "occupied"
    return "free" if m.free[row, col] else "unknown"


# Faces sit off cell boundaries (multiples of 0.05 m), so that the cell of a hit is certain.
WALL = Box((3.01, -3.0, 0.0), (3.11, 3.0, 2.5))  # its face 3.01 m ahead of the camera


def test_a_wall_ahead_is_occupied_after_two_looks_and_the_floor_before_it_free():
    m = OccupancyMap(OccupancyConfig())
    assert m.integrate(observe([WALL]))
    # one look adds 0.85 of log-odds: below the occupied threshold of 1.0
    assert state(m, 3.03, 0.0) == "free" or state(m, 3.03, 0.0) == "unknown"
    assert m.integrate(observe([WALL], time=0.1))
    assert state(m, 3.03, 0.0) == "occupied"
    # the level camera's 60 x 46 degree view meets the wall between y = -1.74 and 1.74
    # (0.085 m between pixels there, so one cell in three of the wall's row gets no hit)
    assert state(m, 3.03, 1.62) == "occupied" and state(m, 3.03, 1.9) == "unknown"
    # rays to the wall cross the floor cells before it (in the band: below 1.35 m)
    for x in (0.5, 1.5, 2.5, 2.9):
        assert state(m, x, 0.0) == "free", x
    assert state(m, 3.5, 0.0) == "unknown"  # behind the wall
    assert state(m, 0.0, 0.0) == "free"  # the robot's own footprint


def test_points_above_the_band_are_not_obstacles_but_mark_structure():
    # a wall cabinet from 1.5 m up: above the robot's 1.25 m + 0.1 m
    cabinet = Box((3.01, -3.0, 1.52), (3.11, 3.0, 2.5))
    m = OccupancyMap()
    for t in range(3):
        m.integrate(observe([cabinet], time=t))
    row, col = cell(m, 3.03, 0.0)
    assert not m.occupied[row, col]
    assert m.structure[row, col]
    assert not m.floor_plan[row, col]


def test_a_box_on_the_floor_is_occupied_and_hides_the_floor_behind_it():
    # camera 1.1 m up, tilted 15 degrees down; box 0.5 m tall from x = 2.01 to 2.41
    box = Box((2.01, -0.3, 0.0), (2.41, 0.3, 0.5))
    low = OccupancyMap(OccupancyConfig(floor_view_height=0.3))
    default = OccupancyMap()
    for t in range(3):
        obs = observe([box], height=1.1, tilt=TILTED, time=t)
        low.integrate(obs)
        default.integrate(obs)
    for m in (low, default):
        assert state(m, 2.02, 0.0) == "occupied"  # the front face
        assert state(m, 2.2, 0.0) == "occupied"  # the top, seen from above
        assert state(m, 1.5, 0.0) == "free"
    # Behind the box, rays graze its top edge (2.41, 0.5) and reach the floor at x = 4.4; they
    # are below 0.3 m only beyond x = 2.41 + 2.41 * 0.2 / 0.6 = 3.2. With floor_view_height 0.3
    # the shadowed cells are unknown; by default a ray crossing a cell in the band sees it.
    assert state(low, 2.8, 0.0) == "unknown"
    assert state(default, 2.8, 0.0) == "free"
    assert state(low, 3.6, 0.0) == "free"


def test_a_table_top_stays_occupied_though_rays_pass_under_and_over_it():
    top = Box((1.21, -0.5, 0.72), (2.01, 0.5, 0.77))  # no legs: the floor under it is visible
    fine = CameraIntrinsics.from_fov(161, 121, math.radians(60.0))  # 0.4 degrees a pixel
    m = OccupancyMap()
    for t in range(3):
        m.integrate(observe([top], height=1.1, tilt=TILTED, time=t, intrinsics=fine))
    xs = np.arange(1.25, 2.0, RES)
    # rays grazing the top clear the few cells that no pixel hit (the pixel spacing on the top
    # is about a cell); a hole of a cell is no opening for the robot
    assert np.mean([state(m, x, 0.0) == "occupied" for x in xs]) >= 0.8
    for x in xs:
        assert not m.traversable(0.25)[cell(m, x, 0.0)]
    # its cells are crossed by rays under and over the top, which mark them seen: counting
    # hits and misses per floor cell, instead of per height, would clear the table
    rows, cols = zip(*(cell(m, x, 0.0) for x in xs), strict=True)
    assert (m.floor_seen[rows, cols] > 0).all()


def test_a_ghost_in_a_doorway_is_carved_away_by_later_rays():
    # a wall 3 m ahead with a 1 m door (y in [-0.5, 0.5]); one frame sees a ghost in the door
    walls = [Box((3.01, -3.0, 0.0), (3.11, -0.5, 2.5)), Box((3.01, 0.5, 0.0), (3.11, 3.0, 2.5))]
    ghost = Box((3.01, -0.12, 0.32), (3.11, 0.12, 0.62))
    m = OccupancyMap()
    m.integrate(observe([*walls, ghost], height=1.1, tilt=TILTED))
    for t in range(1, 4):
        m.integrate(observe(walls, height=1.1, tilt=TILTED, time=t))
    assert state(m, 3.03, 0.0) == "free"
    assert m.traversable(0.25)[cell(m, 3.03, 0.0)]
    # the same ghost seen in every frame is an obstacle
    seen = OccupancyMap()
    for t in range(4):
        seen.integrate(observe([*walls, ghost], height=1.1, tilt=TILTED, time=t))
    assert state(seen, 3.03, 0.0) == "occupied"


def test_bad_frames_are_skipped_and_counted():
    m = OccupancyMap(OccupancyConfig(max_pose_jump=1.0))
    good = observe([WALL])
    nan = replace(good.frame, depth=np.full_like(good.frame.depth, np.nan))
    inf = replace(good.frame, depth=np.full_like(good.frame.depth, np.inf))
    assert not m.integrate(replace(good, frame=nan))
    assert not m.integrate(replace(good, frame=inf))
    assert m.floor_seen is None  # nothing integrated yet
    assert not m.integrate(replace(good, pose=Pose2D(math.nan, 0.0, 0.0)))
    broken = replace(good.frame, world_from_camera=np.full((4, 4), np.nan))
    assert not m.integrate(replace(good, frame=broken))
    assert m.integrate(good)
    jumped = observe([WALL], pose=Pose2D(-2.0, 0.0, 0.0))
    assert not m.integrate(jumped)  # 2 m from the last pose
    assert m.integrate(observe([WALL], pose=Pose2D(-2.0, 0.0, 0.0)))  # the new reference
    assert m.stats == {
        "frames": 7,
        "integrated": 2,
        "bad_pose": 2,
        "pose_jump": 1,
        "no_valid_depth": 2,
        "invalid_pixels": INTRINSICS.width * INTRINSICS.height,  # the inf frame
    }


def test_depth_that_does_not_match_the_intrinsics_is_an_input_error():
    good = observe([WALL])
    with pytest.raises(InputError, match="does not match"):
        OccupancyMap().integrate(replace(good, frame=replace(good.frame, depth=np.ones((3, 3)))))


def test_the_grid_grows_to_take_far_points_and_keeps_them_in_place():
    m = OccupancyMap(OccupancyConfig(initial_extent=1.0, growth_margin=0.5))
    for t in range(2):
        m.integrate(observe([WALL], time=t))
    assert m.shape[1] * RES > 3.0  # grew from 1 m to beyond the wall
    assert state(m, 3.03, 0.0) == "occupied" and state(m, 2.95, 0.0) == "free"
    # the origin stays on the initial cell lattice
    assert np.allclose(np.round(m.origin / RES) * RES, m.origin)


def test_traversable_keeps_the_radius_from_occupied_and_the_clearance_from_unknown():
    size, config = 41, OccupancyConfig()
    log_odds = np.zeros((config.layers, size, size), dtype=np.float32)
    log_odds[5, 20, 20] = 2.0  # one occupied voxel at the centre cell
    floor_seen = np.ones((size, size), dtype=np.int32)
    floor_seen[:, :5] = 0  # a strip of unknown cells
    m = OccupancyMap(config, log_odds, floor_seen, np.zeros((size, size), np.int32), np.zeros(2))
    rows, cols = np.indices((size, size))
    to_centre = np.hypot(rows - 20, cols - 20) * RES
    expected = (to_centre > 0.3) & (cols >= 5)
    assert np.array_equal(m.traversable(0.3), expected)
    away_from_unknown = (cols - 4) * RES > 0.2
    assert np.array_equal(m.traversable(0.3, unknown_clearance=0.2), expected & away_from_unknown)
    grid = m.to_floor_grid(0.3)
    assert isinstance(grid, FloorGrid) and np.array_equal(grid.free, expected)
    assert np.allclose(grid.origin, m.origin) and grid.resolution == RES


def test_explored_fraction_of_a_reference_mask_with_its_own_grid():
    config = OccupancyConfig(resolution=0.1)
    floor_seen = np.zeros((10, 10), np.int32)
    floor_seen[:, :5] = 1  # x in [0, 0.5) known
    empty = np.zeros((config.layers, 10, 10), np.float32)
    m = OccupancyMap(config, empty, floor_seen, np.zeros((10, 10), np.int32), np.zeros(2))
    # a 0.05 m reference covering x in [0.25, 1.25): known for x < 0.5 -> 5 of 20 columns
    reference = np.ones((4, 20), dtype=bool)
    assert m.explored_fraction(reference, np.array([0.25, 0.0]), 0.05) == pytest.approx(0.25)
    assert m.explored_fraction(np.zeros((4, 20), bool), np.zeros(2), 0.05) == 0.0


def test_save_and_load_round_trip(tmp_path):
    m = OccupancyMap()
    for t in range(2):
        m.integrate(observe([WALL], time=t))
    path = tmp_path / "maps" / "occupancy.npz"
    m.save(path)
    loaded = OccupancyMap.load(path)
    assert loaded.config == m.config and loaded.stats == m.stats
    assert np.array_equal(loaded.occupied, m.occupied) and np.array_equal(loaded.free, m.free)
    assert np.allclose(loaded.origin, m.origin)
    assert [p.name for p in path.parent.iterdir()] == ["occupancy.npz"]  # no temporary left


def test_load_rejects_foreign_and_newer_files(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not an occupancy map"):
        OccupancyMap.load(junk)
    with pytest.raises(InputError, match="not an occupancy map"):
        OccupancyMap.load(tmp_path / "missing.npz")
    m = OccupancyMap()
    m.integrate(observe([WALL]))
    m.save(tmp_path / "map.npz")
    with np.load(tmp_path / "map.npz") as data:
        arrays = dict(data)
    arrays["version"] = np.array(FORMAT_VERSION + 1)
    np.savez(tmp_path / "newer.npz", **arrays)
    with pytest.raises(InputError, match="newer"):
        OccupancyMap.load(tmp_path / "newer.npz")


def test_an_empty_map_has_no_masks_and_bad_configs_are_input_errors():
    from heven.core import HevenError

    with pytest.raises(HevenError, match="empty"):
        _ = OccupancyMap().occupied
    with pytest.raises(InputError):
        OccupancyConfig(resolution=0.0)
    with pytest.raises(InputError):
        OccupancyConfig(log_odds_hit=-1.0)
