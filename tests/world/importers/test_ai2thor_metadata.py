import importlib.resources
import json

import pytest
import shapely

from heven.core import InputError
from heven.world.importers import AI2THOR_KINDS, import_ai2thor_metadata


@pytest.fixture(scope="module")
def metadata() -> dict:
    path = importlib.resources.files("procthor").joinpath(
        "databases", "ai2thor-object-metadata.json"
    )
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def all_scenes():
    return list(import_ai2thor_metadata())


def _footprint(box_spec) -> shapely.Polygon:
    return shapely.Polygon(box_spec.to_box().footprint())


def test_one_kitchen_is_one_walled_room_with_its_objects_supported(metadata):
    ((scene, report),) = list(import_ai2thor_metadata(limit=1, kinds=["kitchens"]))
    assert [room.type for room in scene.rooms] == ["kitchen"]
    assert len(scene.walls) == 4
    assert scene.meta == {
        "source": "procthor",
        "dataset": "ai2thor-object-metadata",
        "kind": "kitchens",
        "index": 0,
    }
    # The Floor object's box is the room: 5.4 m x 4.83 m.
    assert shapely.Polygon(scene.rooms[0].polygon).area == pytest.approx(5.4 * 4.83, rel=1e-3)
    # The book lies on the kitchen island, whose top is the surface it rests on.
    (book,) = [o for o in scene.objects if o.category == "book"]
    source = {o["objectId"]: o for o in metadata["kitchens"][0]}
    assert book.support.furniture == source[book.id]["parentReceptacles"][0]
    top = scene.furniture_by_id()[book.support.furniture].surface(book.support.surface)
    assert book.box.to_box().bottom_z == pytest.approx(top.z, abs=1e-5)
    assert report.counts()["source_elements"] == len(metadata["kitchens"][0])


@pytest.mark.slow
def test_every_shipped_scene_imports_and_supports_overlap(all_scenes, metadata):
    assert len(all_scenes) == sum(len(metadata[kind]) for kind in AI2THOR_KINDS) == 195
    supported = passing = 0
    for scene, _ in all_scenes:
        furniture = scene.furniture_by_id()
        for obj in scene.objects:
            if obj.support is None:
                continue
            supported += 1
            holder = furniture[obj.support.furniture]
            passing += _footprint(obj.box).intersects(_footprint(holder.box))
            surface = holder.surface(obj.support.surface)
            assert obj.box.to_box().bottom_z == pytest.approx(surface.z, abs=1e-4)
    # Measured: 3233 of 3234 (one spray bottle stands beside the cabinet door it is "in").
    assert supported > 3000
    assert passing >= 0.999 * supported, f"{passing} of {supported} overlap their support"


@pytest.mark.slow
def test_no_shipped_object_is_dropped_silently(all_scenes, metadata):
    for (scene, report), kind_index in zip(
        all_scenes, [(k, i) for k in AI2THOR_KINDS for i in range(len(metadata[k]))], strict=True
    ):
        kind, index = kind_index
        source = {o["objectId"] for o in metadata[kind][index] if o["objectType"] != "Floor"}
        kept = {f.id for f in scene.furniture} | {o.id for o in scene.objects}
        skipped = {issue.element for issue in report.of_kind("skipped")}
        assert source == kept | skipped, scene.id
        assert not kept & skipped


def test_unknown_kind_is_an_input_error():
    with pytest.raises(InputError, match="kitchen"):
        list(import_ai2thor_metadata(kinds=["kitchen"]))
