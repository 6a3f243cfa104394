import json

import pytest

from heven.core import SceneFormatError
from heven.world.scene import SCENE_VERSION, load_scene, parse_scene, save_scene

MINIMAL = {
    "id": "tiny",
    "rooms": [{"id": "r0", "type": "kitchen", "polygon": [[0, 0], [4, 0], [4, 3], [0, 3]]}],
    "furniture": [
        {
            "id": "f0",
            "category": "dining_table",
            "room": "r0",
            "box": {"center": [2, 1.5, 0.375], "size": [1.2, 0.8, 0.75]},
            "shape": "table",
            "surfaces": [{"name": "top", "z": 0.75}],
        }
    ],
    "objects": [
        {
            "id": "o0",
            "category": "wallet",
            "attributes": {"color": "brown", "material": "leather", "detail": "with a zip"},
            "box": {"center": [2, 1.5, 0.765], "size": [0.11, 0.09, 0.03]},
            "support": {"furniture": "f0", "relation": "on", "surface": "top"},
        },
        {
            "id": "o1",
            "category": "cup",
            "box": {"center": [2.3, 1.5, 0.8], "size": [0.08, 0.08, 0.1]},
            "support": {"furniture": "f0"},
        },
    ],
}


def test_round_trip_is_lossless(tmp_path):
    scene = parse_scene(MINIMAL)
    path = tmp_path / "scene.json"
    save_scene(scene, path)
    assert load_scene(path) == scene
    assert json.loads(path.read_text())["version"] == SCENE_VERSION


def test_memory_view_removes_every_target_category_object():
    scene = parse_scene(MINIMAL)
    view = scene.memory_construction_view()
    assert [o.id for o in view.objects] == ["o1"]
    assert scene.object_by_id("o0").description == "brown leather wallet with a zip"


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["rooms"][0].update(polygon=[[0, 0], [1, 1]]), "rooms.0.polygon"),
        (lambda d: d["furniture"][0]["box"].update(size=[1, -1, 1]), "furniture.0.box.size.1"),
        (lambda d: d["objects"][0].update(colour="red"), "objects.0.colour"),
        (lambda d: d.update(version=99), "version"),
    ],
)
def test_errors_name_the_field(mutate, field):
    data = json.loads(json.dumps(MINIMAL))
    mutate(data)
    with pytest.raises(SceneFormatError) as err:
        parse_scene(data, "house.json")
    assert err.value.field == field
    assert str(err.value).startswith(f"house.json: {field}: ")


def test_unreadable_and_non_json_files(tmp_path):
    with pytest.raises(SceneFormatError, match=r"missing\.json"):
        load_scene(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"id": ')
    with pytest.raises(SceneFormatError, match="json line 1"):
        load_scene(bad)
