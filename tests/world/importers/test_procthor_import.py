import copy
import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

from heven.core import SceneFormatError
from heven.world.importers import ImportConfig, import_procthor
from heven.world.scene import load_scene, save_scene
from heven.world.validate import validate_scene

HOUSE_PATH = Path(__file__).parents[2] / "data" / "procthor_house.json"


@pytest.fixture(scope="module")
def house() -> dict:
    return json.loads(HOUSE_PATH.read_text())


@pytest.fixture(scope="module")
def imported():
    ((scene, report),) = list(import_procthor(HOUSE_PATH))
    return scene, report


def _source_ids(house: dict) -> set[str]:
    ids, stack = set(), list(house["objects"])
    while stack:
        obj = stack.pop()
        ids.add(obj["id"])
        stack.extend(obj.get("children", []))
    return ids


def _corner_set(points) -> set[tuple[float, float]]:
    return {(round(float(x), 4), round(float(y), 4)) for x, y in np.asarray(points)}


def test_rooms_keep_their_types_and_outlines(imported):
    scene, _ = imported
    rooms = {room.id: room for room in scene.rooms}
    assert {r: rooms[r].type for r in rooms} == {
        "room|2": "kitchen",
        "room|3": "living_room",
        "room|4": "bedroom",
    }
    assert _corner_set(rooms["room|3"].polygon) == {(4, 0), (9, 0), (9, 6), (4, 6)}
    assert scene.meta["source"] == "procthor" and scene.meta["house_index"] == 0


def test_unknown_room_type_is_kept_in_snake_case(house):
    altered = copy.deepcopy(house)
    altered["rooms"][2]["roomType"] = "LaundryRoom"
    ((scene, _),) = list(import_procthor(altered))
    assert scene.room_by_id()["room|4"].type == "laundry_room"


def test_fridge_footprint_lands_where_the_house_puts_it(imported):
    # Fridge_1 is 1.013 m wide and 0.724 m deep, centred at x = 0.40, z = 0.6 and turned
    # 90 degrees: its depth runs along x and its width along z.
    scene, _ = imported
    fridge = scene.furniture_by_id()["Fridge|2|0"].box.to_box()
    half_w, half_d = 1.013 / 2, 0.7242 / 2
    expected = {
        (round(0.40 + sx * half_d, 4), round(0.6 + sz * half_w, 4))
        for sx in (-1, 1)
        for sz in (-1, 1)
    }
    got = _corner_set(fridge.footprint())
    assert max(min(math.dist(g, e) for e in expected) for g in got) < 1e-3
    assert fridge.bottom_z == pytest.approx(0.0, abs=1e-3)


def test_doors_come_from_the_holes_along_their_walls(imported):
    scene, _ = imported
    doors = {door.id: door for door in scene.doors}
    # Measured from the first point of wall0, which runs from x = 4 to x = 0 along z = 3.
    assert doors["door|2|4"].center == pytest.approx([2.95, 3.0])
    assert doors["door|2|4"].width == pytest.approx(0.9)
    assert doors["door|0|3"].rooms == ["room|3", "outside"]
    assert doors["door|0|3"].center == pytest.approx([9.0, 3.5])


def test_walls_are_deduplicated_and_open_at_every_door(imported):
    scene, _ = imported
    segments = [frozenset({tuple(w.a), tuple(w.b)}) for w in scene.walls]
    assert len(segments) == len(set(segments))
    for door in scene.doors:
        for wall in scene.walls:
            a, b, c = np.array(wall.a), np.array(wall.b), np.array(door.center)
            t = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0, 1)
            assert np.linalg.norm(a + t * (b - a) - c) > door.width / 2 - 1e-6


def test_children_become_objects_supported_on_or_in_their_parent(imported):
    scene, _ = imported
    furniture = scene.furniture_by_id()
    keys = scene.object_by_id("KeyChain|2|1|0")
    assert (keys.category, keys.support.furniture, keys.support.relation) == (
        "keys",
        "DiningTable|2|1",
        "on",
    )
    table_top = furniture["DiningTable|2|1"].surface(keys.support.surface).z
    assert keys.box.to_box().bottom_z == pytest.approx(table_top, abs=1e-5)
    book = scene.object_by_id("Book|4|1|1")  # in the dresser's drawer
    assert (book.support.furniture, book.support.relation) == ("Dresser|4|1", "in")
    vase = scene.object_by_id("Vase|2|2|1")  # on a shelf board of the shelving unit
    assert (vase.support.furniture, vase.support.relation) == ("ShelvingUnit|2|2", "in")
    plant = scene.object_by_id("HousePlant|3|3")
    assert plant.support is None and plant.room == "room|3"


def test_snaps_are_reported_and_only_within_the_tolerance(house, imported):
    _, report = imported
    snapped = {issue.element: issue.reason for issue in report.of_kind("snapped")}
    assert "-0.010 m" in snapped["RemoteControl|3|0|0"]  # 1 cm above the sofa's seat
    assert "KeyChain|2|1|0" in snapped
    strict = ImportConfig(snap_tolerance=0.005)
    ((_, strict_report),) = list(import_procthor(house, config=strict))
    strict_snaps = {issue.element for issue in strict_report.of_kind("snapped")}
    assert "KeyChain|2|1|0" in strict_snaps  # 1.5 mm off: still within 5 mm
    assert "RemoteControl|3|0|0" not in strict_snaps  # 1 cm off: no longer a snap...
    moved = {i.element: i.reason for i in strict_report.of_kind("approximated")}
    assert "lowered 0.010 m" in moved["RemoteControl|3|0|0"]  # ...but a reported approximation


def test_an_object_between_known_surfaces_keeps_its_height(imported):
    scene, _ = imported
    book = scene.object_by_id("Book|4|1|1")  # 0.35 m up in a 0.70 m dresser: a drawer floor
    dresser = scene.furniture_by_id()["Dresser|4|1"]
    assert book.box.to_box().bottom_z == pytest.approx(0.35, abs=1e-4)
    assert dresser.surface(book.support.surface).z == pytest.approx(0.35, abs=1e-4)


def test_unknown_assets_are_reported_and_nothing_is_dropped_silently(house, imported):
    scene, report = imported
    unknown = {issue.element: issue.kind for issue in report.unknown_assets}
    assert unknown == {"Watch|3|1|1": "approximated", "Gizmo|3|1|2": "skipped"}
    imported_ids = {f.id for f in scene.furniture} | {o.id for o in scene.objects}
    skipped = {issue.element for issue in report.of_kind("skipped")}
    assert imported_ids | skipped >= _source_ids(house)
    assert not imported_ids & skipped
    assert report.counts()["source_elements"] == len(_source_ids(house))


def test_gzipped_jsonl_and_json_lists_read_house_by_house(house, tmp_path):
    houses = [house, house, house]
    jsonl = tmp_path / "train.jsonl.gz"
    with gzip.open(jsonl, "wt", encoding="utf-8") as handle:
        handle.writelines(json.dumps(h) + "\n" for h in houses)
    listed = tmp_path / "houses.json"
    listed.write_text(json.dumps(houses))
    from_jsonl = [scene for scene, _ in import_procthor(jsonl, limit=2)]
    from_list = [scene for scene, _ in import_procthor(listed)]
    assert [s.id for s in from_jsonl] == ["train-00000", "train-00001"]
    assert len(from_list) == 3
    assert from_jsonl[1].objects == from_list[1].objects
    assert from_jsonl[1].meta["house_index"] == 1


def test_imported_house_is_a_valid_scene_that_survives_a_save_and_load(imported, tmp_path):
    scene, _ = imported
    errors = [p for p in validate_scene(scene) if p.is_error]
    assert errors == []  # supports, overlaps, reachability through the imported doors
    save_scene(scene, tmp_path / "scene.json")
    assert load_scene(tmp_path / "scene.json") == scene


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda h: h["rooms"][0].pop("floorPolygon"), "rooms.0.floorPolygon"),
        (lambda h: h["doors"][0].update(wall0="wall|9|nowhere"), "doors.0.wall0"),
        (lambda h: h["objects"][1]["children"][0]["position"].update(x="left"), "position.x"),
        (lambda h: h.update(objects={}), "objects"),
    ],
)
def test_malformed_house_names_the_house_and_field(house, edit, field):
    broken = copy.deepcopy(house)
    edit(broken)
    with pytest.raises(SceneFormatError) as err:
        list(import_procthor([house, broken]))
    assert "house 1" in str(err.value)
    assert field in err.value.field


def test_bad_json_line_is_a_scene_format_error(tmp_path):
    path = tmp_path / "houses.jsonl"
    path.write_text("{not json}\n")
    with pytest.raises(SceneFormatError, match="line 1"):
        list(import_procthor(path))


def test_report_dict_groups_every_issue_under_its_kind(imported):
    _, report = imported
    data = json.loads(json.dumps(report.to_dict()))
    for kind in ("skipped", "approximated", "snapped"):
        assert len(data[kind]) == data["counts"][kind] == len(report.of_kind(kind))
    assert sum(e["unknown_asset"] for k in ("skipped", "approximated") for e in data[k]) == 2


def test_a_repeated_id_is_reported_not_built_twice(house):
    altered = copy.deepcopy(house)
    altered["objects"].append(copy.deepcopy(altered["objects"][-1]))  # the chair again
    ((scene, report),) = list(import_procthor(altered))
    assert [f.id for f in scene.furniture].count("Chair|4|3") == 1
    assert "same id" in {i.element: i.reason for i in report.of_kind("skipped")}["Chair|4|3"]
