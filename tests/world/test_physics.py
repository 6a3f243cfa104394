import pytest
from sim_scenes import resting, solid, table, walled_room

from heven.world.physics import SettleConfig, settle, settle_objects

TOP = 0.75


def furniture():
    return [
        table("table", (2.0, 2.0), (1.2, 0.8, TOP)),
        {**solid("dresser", (4.5, 2.0, 0.4), (0.8, 0.5, 0.8)), "container": "drawers"},
    ]


def in_drawer():
    return {
        "id": "socks",
        "category": "socks",
        "box": {"center": [4.5, 2.0, 0.3], "size": [0.2, 0.2, 0.05]},
        "support": {"furniture": "dresser", "relation": "in", "surface": "drawer"},
    }


def scene_with(objects):
    pieces = furniture()
    pieces[1]["surfaces"].append({"name": "drawer", "z": 0.275, "relation": "in"})
    return walled_room(6.0, 4.0, furniture=pieces, objects=objects)


def test_settled_objects_rest_on_their_support_with_footprint_inside(two_rooms):
    result = settle(two_rooms)
    assert result.issues == [] and 0.0 < result.simulated_time <= SettleConfig().max_time
    supports = two_rooms.furniture_by_id()
    for before, after in zip(two_rooms.objects, result.scene.objects, strict=True):
        support = supports[after.support.furniture]
        surface_z = support.surface(after.support.surface).z
        box = after.box.to_box()
        assert abs(box.bottom_z - surface_z) <= 0.02
        assert support.box.to_box().contains_xy(box.footprint()).all()
        assert after.box.center[:2] == pytest.approx(before.box.center[:2], abs=0.01)


def test_objects_dropped_from_above_or_sunk_in_land_on_the_surface():
    floating = resting("floating", (1.8, 2.0), (0.2, 0.15, 0.05), "table", TOP + 0.3)
    sunk = resting("sunk", (2.2, 2.0), (0.2, 0.15, 0.05), "table", TOP - 0.01, yaw=0.5)
    on_floor = {**resting("ball", (1.0, 1.0), (0.2, 0.2, 0.2), None, 0.4)}
    settled = settle_objects(scene_with([floating, sunk, on_floor]))
    by_id = {o.id: o.box for o in settled.objects}
    assert by_id["floating"].to_box().bottom_z == pytest.approx(TOP, abs=0.005)
    assert by_id["sunk"].to_box().bottom_z == pytest.approx(TOP, abs=0.005)
    assert by_id["sunk"].yaw == pytest.approx(0.5, abs=0.01)
    assert by_id["ball"].to_box().bottom_z == pytest.approx(0.0, abs=0.005)


def test_an_object_over_the_edge_falls_and_is_put_back_and_reported():
    # centre 5 cm beyond the table's edge (x 1.4-2.6): it tips over and falls
    overhang = resting("overhang", (2.65, 2.0), (0.2, 0.15, 0.05), "table", TOP)
    safe = resting("safe", (2.0, 2.0), (0.2, 0.15, 0.05), "table", TOP)
    result = settle(scene_with([overhang, safe]))
    assert [issue.object_id for issue in result.issues] == ["overhang"]
    put_back = result.scene.object_by_id("overhang").box
    assert put_back.center == pytest.approx([2.65, 2.0, TOP + 0.025])
    assert result.scene.object_by_id("safe").box.to_box().bottom_z == pytest.approx(TOP, abs=0.005)


def test_objects_inside_closed_furniture_are_left_alone():
    # a drawer ("in" a solid box), and a level of a solid box below its top, are not built
    inner_level = {
        **in_drawer(),
        "id": "inner",
        "support": {"furniture": "dresser", "surface": "drawer"},
    }
    scene = scene_with([in_drawer(), inner_level])
    result = settle(scene)
    assert result.scene.objects == scene.objects and result.issues == []


def test_settling_is_deterministic(two_rooms):
    assert settle_objects(two_rooms) == settle_objects(two_rooms)


def test_an_object_whose_support_is_missing_is_reported_and_left_as_is():
    orphan = resting("orphan", (1.0, 1.0), (0.2, 0.15, 0.05), "no-such-table", 0.5)
    result = settle(scene_with([orphan]))
    assert [issue.object_id for issue in result.issues] == ["orphan"]
    assert result.scene.objects == scene_with([orphan]).objects
