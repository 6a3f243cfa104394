import math

import mujoco
import numpy as np
import pytest
from sim_scenes import solid, table, walled_room

from heven.core import InputError, Pose2D
from heven.world.mjcf import SceneElement, build_world_model
from heven.world.robot import SimRobot


def cast(world, origin, direction) -> tuple[float, SceneElement | None]:
    """Distance along a unit ray and the element it hits (robot excluded)."""
    data = mujoco.MjData(world.model)
    mujoco.mj_kinematics(world.model, data)
    geom = np.array([-1], dtype=np.int32)
    exclude = -1 if world.robot_body is None else world.robot_body
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    dist = mujoco.mj_ray(
        world.model, data, np.asarray(origin, float), direction, None, 1, exclude, geom
    )
    return dist, world.element(int(world.geom_instance[geom[0]])) if geom[0] >= 0 else None


def test_every_scene_element_gets_one_instance_id(two_rooms):
    world = build_world_model(two_rooms)
    expected = (
        [SceneElement("floor", "floor")]
        + [SceneElement("wall", w.id) for w in two_rooms.walls]
        + [SceneElement("furniture", f.id) for f in two_rooms.furniture]
        + [SceneElement("object", o.id) for o in two_rooms.objects]
    )
    assert list(world.elements) == expected
    assert set(world.geom_instance.tolist()) == set(range(1, len(expected) + 1))
    # a table is a top and four legs; the shelf two sides, a back and a board per level and top
    table_id = world.instance_id("furniture", "table")
    shelf_id = world.instance_id("furniture", "shelf")
    assert (world.geom_instance == table_id).sum() == 5
    assert (world.geom_instance == shelf_id).sum() == 2 + 1 + 3
    assert world.element(0) is None


def test_wall_box_spans_its_segment_with_its_thickness_and_height(two_rooms):
    world = build_world_model(two_rooms)
    # inner wall "inner-south" from (4, 0) to (4, 1), 0.1 m thick, 2.5 m tall
    dist, element = cast(world, [3.0, 0.5, 1.0], [1, 0, 0])
    assert element == SceneElement("wall", "inner-south")
    assert dist == pytest.approx(0.95, abs=1e-9)
    dist, element = cast(world, [4.0, 0.5, 3.0], [0, 0, -1])
    assert element == SceneElement("wall", "inner-south")
    assert dist == pytest.approx(0.5, abs=1e-9)
    # through the door gap (y 1-2), above the shelf (1.8 m), a ray reaches the east wall (8.95)
    dist, element = cast(world, [3.0, 1.5, 2.0], [1, 0, 0])
    assert element == SceneElement("wall", "w1")
    assert dist == pytest.approx(8.95 - 3.0, abs=1e-9)


def test_table_is_open_under_its_top_and_solid_above(two_rooms):
    world = build_world_model(two_rooms)
    # the table spans x 1.4-2.6, y 1.1-1.9; at 0.4 m height a ray along y = 1.5 passes between
    # its legs and through the door to the shelf's back panel (x 8.88)
    dist, below = cast(world, [0.5, 1.5, 0.3], [1, 0, 0])
    assert below == SceneElement("furniture", "shelf")
    assert dist == pytest.approx(8.88 - 0.5, abs=1e-9)
    dist, top = cast(world, [0.5, 1.5, 0.73], [1, 0, 0])
    assert top == SceneElement("furniture", "table")
    assert dist == pytest.approx(1.4 - 0.5, abs=1e-9)
    dist, top = cast(world, [2.0, 1.2, 2.0], [0, 0, -1])  # beside the objects
    assert top == SceneElement("furniture", "table")
    assert dist == pytest.approx(2.0 - 0.75, abs=1e-9)


def test_shelf_is_open_towards_the_room_with_its_back_to_the_wall(two_rooms):
    world = build_world_model(two_rooms)
    # shelf box x 8.5-8.9 against the east wall (x = 9): the back panel (0.02 m) is at x 8.88-8.9
    dist, element = cast(world, [7.5, 1.5, 0.65], [1, 0, 0])
    assert element == SceneElement("furniture", "shelf")
    assert dist == pytest.approx(8.88 - 7.5, abs=1e-9)
    # a shelf board's top is its surface: level1 at z = 0.9
    dist, element = cast(world, [8.7, 1.7, 1.5], [0, 0, -1])
    assert element == SceneElement("furniture", "shelf")
    assert dist == pytest.approx(1.5 - 0.9, abs=1e-9)


def test_robot_collides_with_walls_and_furniture_but_not_objects_or_floor():
    scene = walled_room(
        6.0,
        4.0,
        furniture=[table("table", (3.0, 2.0), (1.2, 0.8, 0.75))],
        objects=[
            {
                "id": "bag",
                "category": "bag",
                "box": {"center": [1.0, 1.0, 0.15], "size": [0.4, 0.3, 0.3]},
            }
        ],
    )
    robot = SimRobot(scene)
    assert robot.is_free(Pose2D(1.0, 1.0))  # standing on the bag and the floor
    assert not robot.is_free(Pose2D(0.25, 2.0))  # 0.2 m from the west wall's face
    assert robot.is_free(Pose2D(0.31, 2.0))
    # 0.05 m under the table top's edge, between the legs: the body is taller than the table
    assert not robot.is_free(Pose2D(3.0, 2.0 - 0.4 - 0.2))
    assert robot.is_free(Pose2D(3.0, 2.0 - 0.4 - 0.26))


def test_rotated_furniture_is_built_in_its_own_frame():
    yaw = math.pi / 4
    scene = walled_room(6.0, 6.0, furniture=[solid("crate", (3.0, 3.0, 0.5), (2.0, 0.5, 1.0), yaw)])
    world = build_world_model(scene)
    # along its long axis the crate reaches 1 m from its centre, across only 0.25 m
    along, _ = cast(world, [3.0 + 2 * math.cos(yaw), 3.0 + 2 * math.sin(yaw), 0.5], [-1, -1, 0])
    across, _ = cast(world, [3.0 - 2 * math.sin(yaw), 3.0 + 2 * math.cos(yaw), 0.5], [1, -1, 0])
    assert along == pytest.approx(1.0, abs=1e-9)
    assert across == pytest.approx(1.75, abs=1e-9)


def test_unknown_free_object_is_refused(two_rooms):
    with pytest.raises(InputError, match="no object 'ghost'"):
        build_world_model(two_rooms, free_objects=["ghost"])
