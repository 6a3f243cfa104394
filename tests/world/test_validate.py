import pytest

from heven.core import TARGET_CATEGORIES
from heven.world.scene import parse_scene
from heven.world.validate import Problem, validate_scene


def errors(scene) -> list[tuple[str, str]]:
    return [(p.check, p.element) for p in validate_scene(scene) if p.is_error]


def object_dict(data, object_id):
    return next(o for o in data["objects"] if o["id"] == object_id)


def test_hand_made_scene_is_valid_and_exempt_from_instance_counts(two_rooms):
    problems = validate_scene(two_rooms)
    assert [p for p in problems if p.is_error] == []
    assert problems == [
        Problem(
            "target_instances",
            "two-rooms",
            "not a generated suite scene: target instance counts not checked",
            "info",
        )
    ]


def test_duplicate_ids_are_reported(two_rooms_data):
    object_dict(two_rooms_data, "cup")["id"] = "table"
    assert ("unique_ids", "table") in errors(parse_scene(two_rooms_data))


def test_dangling_references_are_reported(two_rooms_data):
    object_dict(two_rooms_data, "cup")["support"]["furniture"] = "sofa"
    object_dict(two_rooms_data, "wallet-brown")["room"] = "attic"
    object_dict(two_rooms_data, "wallet-black")["support"]["surface"] = "level7"
    two_rooms_data["doors"][0]["rooms"] = ["kitchen", "garage"]
    found = errors(parse_scene(two_rooms_data))
    assert found.count(("references", "cup")) == 1
    assert ("references", "wallet-brown") in found
    assert ("references", "wallet-black") in found
    assert ("references", "door") in found
    assert not any(check == "support" for check, _ in found)  # no double report


def test_relation_must_match_the_surface(two_rooms_data):
    object_dict(two_rooms_data, "wallet-black")["support"]["relation"] = "on"
    assert ("references", "wallet-black") in errors(parse_scene(two_rooms_data))


@pytest.mark.parametrize(
    ("center", "ok"),
    [
        ((2.0, 1.5, 0.765 + 0.015), True),  # 1.5 cm above the table top: within 2 cm
        ((2.0, 1.5, 0.765 + 0.03), False),  # floating 3 cm
        ((2.0, 1.5, 0.765 - 0.03), False),  # sunk 3 cm into the table
        ((2.54, 1.5, 0.765), True),  # east face 0.5 cm inside the table's edge (x = 2.6)
        ((2.565, 1.5, 0.765), False),  # sticks out by 2 cm
    ],
)
def test_objects_rest_on_their_support(two_rooms_data, center, ok):
    object_dict(two_rooms_data, "wallet-brown")["box"]["center"] = list(center)
    found = ("support", "wallet-brown") in errors(parse_scene(two_rooms_data))
    assert found != ok


def test_objects_in_a_shelf_stay_under_the_next_level(two_rooms_data):
    wallet = object_dict(two_rooms_data, "wallet-black")
    wallet["box"]["size"] = [0.11, 0.09, 0.5]  # 0.5 m tall in a 0.45 m high level
    wallet["box"]["center"] = [8.7, 1.2, 0.65]
    assert ("support", "wallet-black") in errors(parse_scene(two_rooms_data))


def test_floor_objects_must_be_on_the_floor(make_room):
    bag = {"id": "bag", "category": "bag", "box": {"center": [3, 2, 0.5], "size": [0.4, 0.2, 0.3]}}
    assert ("support", "bag") in errors(make_room(objects=[bag]))
    bag["box"]["center"] = [3, 2, 0.15]
    assert errors(make_room(objects=[bag])) == []


def test_interpenetrating_objects_are_reported_touching_ones_are_not(two_rooms_data):
    cup = object_dict(two_rooms_data, "cup")
    cup["box"]["center"] = [2.0 + 0.055 + 0.04, 1.5, 0.8]  # touches the wallet's east face
    assert errors(parse_scene(two_rooms_data)) == []
    cup["box"]["center"] = [2.0 + 0.055 + 0.03, 1.5, 0.8]  # 1 cm into it
    assert ("object_overlap", "wallet-brown") in errors(parse_scene(two_rooms_data))


def test_overlapping_furniture_is_reported_stacked_is_not(two_rooms_data):
    lamp = {
        "id": "lamp",
        "category": "floor_lamp",
        "box": {"center": [2.7, 1.5, 0.8], "size": [0.3, 0.3, 1.6]},
    }
    two_rooms_data["furniture"].append(lamp)
    assert ("furniture_overlap", "table") in errors(parse_scene(two_rooms_data))
    lamp["box"] = {"center": [2.0, 1.5, 1.5], "size": [0.3, 0.3, 0.2], "yaw": 0.7}  # above it
    assert not any(c == "furniture_overlap" for c, _ in errors(parse_scene(two_rooms_data)))


def test_an_imported_house_keeps_its_own_geometry_as_warnings(two_rooms_data):
    lamp = {
        "id": "lamp",
        "category": "floor_lamp",
        "box": {"center": [2.7, 1.5, 0.8], "size": [0.3, 0.3, 1.6]},
    }
    two_rooms_data["furniture"].append(lamp)
    two_rooms_data["walls"].append({"id": "plug", "a": [4, 1], "b": [4, 2], "thickness": 0.1})
    two_rooms_data["meta"] = {"source": "procthor"}
    problems = validate_scene(parse_scene(two_rooms_data))
    severities = {(p.check, p.element): p.severity for p in problems}
    assert severities[("furniture_overlap", "table")] == "warning"
    assert severities[("reachability", "living")] == "error"  # structure stays strict


def test_a_room_cut_off_by_a_wall_is_unreachable(two_rooms_data):
    two_rooms_data["walls"].append({"id": "plug", "a": [4, 1], "b": [4, 2], "thickness": 0.1})
    assert errors(parse_scene(two_rooms_data)) == [("reachability", "living")]


def test_a_too_narrow_room_has_no_floor(two_rooms_data):
    two_rooms_data["rooms"].append(
        {"id": "closet", "type": "hallway", "polygon": [[9, 0], [9.4, 0], [9.4, 3], [9, 3]]}
    )
    assert ("reachability", "closet") in errors(parse_scene(two_rooms_data))


def generated_like(make_room, instances):
    objects = [
        {
            "id": f"{category}-{i}",
            "category": category,
            "attributes": attributes,
            "box": {"center": [0.5 + 0.4 * i, 0.3 + 0.35 * k, 0.02], "size": [0.1, 0.1, 0.04]},
        }
        for k, category in enumerate(TARGET_CATEGORIES)
        for i, attributes in enumerate(instances(category))
    ]
    return make_room(objects=objects, meta={"suite": "multi-room", "seed": 0})


def test_generated_scenes_need_five_distinct_instances_per_target(make_room):
    def five_distinct(category):
        return [{"color": c} for c in ("red", "blue", "green", "black", "white")]

    assert errors(generated_like(make_room, five_distinct)) == []

    def keys_short_and_twins(category):
        if category == "keys":
            return five_distinct(category)[:4]
        if category == "hat":
            return [{"color": "red"}, {"color": "red"}, *five_distinct(category)[2:]]
        return five_distinct(category)

    found = [p for p in validate_scene(generated_like(make_room, keys_short_and_twins))]
    assert [(p.check, p.element) for p in found] == [
        ("target_instances", "hat"),
        ("target_instances", "keys"),
    ]
    assert "2 instances share the attributes (color=red)" in found[0].message
    assert "4 instances, expected 5" in found[1].message


@pytest.mark.parametrize("suite", ["multi-room", "single-room"])
def test_generated_scenes_pass_validation(suite):
    from heven.world.generation import generate_scene

    for seed in (0, 1):
        scene = generate_scene(suite, seed)
        problems = validate_scene(scene)
        assert problems == [], (scene.id, problems[:5])
