"""The asset catalogue: names, roles, sizes in HEVEN axes, priors, and the data file's gaps."""

from __future__ import annotations

import importlib.resources
import json

import pytest

from heven.core import TARGET_CATEGORIES, InputError
from heven.world.assets import asset_size, catalogue, category_of, placement_prior, snake_case
from heven.world.scene import ROOM_TYPES


@pytest.fixture(scope="module")
def raw_assets():
    path = importlib.resources.files("procthor").joinpath("databases", "asset-database.json")
    return json.loads(path.read_text(encoding="utf-8"))


def test_catalogue_is_loaded_once():
    assert catalogue() is catalogue()


@pytest.mark.parametrize(
    ("thor", "ours"),
    [
        ("CellPhone", "cellphone"),
        ("KeyChain", "keys"),
        ("DiningTable", "dining_table"),
        ("SideTable", "side_table"),
        ("TVStand", "tv_stand"),
        ("CounterTop", "counter"),
        ("Laptop", "laptop"),
        ("ShelvingUnit", "shelving_unit"),
    ],
)
def test_category_names(thor, ours):
    assert category_of(thor) == ours


def test_snake_case():
    assert snake_case("AlarmClock") == "alarm_clock"
    assert snake_case("TVStand") == "tv_stand"
    assert snake_case("Book") == "book"


def test_roles():
    cat = catalogue()
    assert cat.info("dining_table").role == "furniture"
    assert cat.info("laptop").role == "object"
    assert cat.info("mug").role == "object"
    for structure in ("doorway", "window", "painting", "light_switch", "floor_lamp"):
        assert cat.info(structure).role == "structure", structure
    assert cat.role_of_type("SomethingNobodyKnows") == "structure"


def test_every_target_category_is_an_object_with_a_size():
    cat = catalogue()
    for category in TARGET_CATEGORIES:
        info = cat.info(category)
        assert info.role == "object"
        assert info.size is not None and all(0 < v < 1.0 for v in info.size), category
        vocab = cat.attribute_vocabulary(category)
        assert len(set(vocab["color"])) >= 5, category
        assert vocab["material"] and vocab["detail"]
    # the five AI2-THOR lacks come from our data file
    for category in ("backpack", "bag", "hat", "wallet", "camera"):
        assert cat.info(category).source == "heven"
    assert cat.info("laptop").source == "procthor"


def test_asset_size_swaps_thor_axes_into_heven_axes(raw_assets):
    asset = raw_assets["Laptop"][0]
    box = asset["boundingBox"]
    assert asset_size(asset["assetId"]) == pytest.approx((box["x"], box["z"], box["y"]))
    assert asset_size("no-such-asset") is None


def test_median_sizes_and_furniture_overrides():
    cat = catalogue()
    sx, sy, sz = cat.median_size("book")
    assert sz < 0.06 < min(sx, sy)  # a book lies flat: thin along z
    assert cat.median_size("counter")[1:] == (0.62, 0.92)  # the data file's depth and height
    sofa_asset = cat.info("sofa").asset_ids[0]
    assert cat.furniture_size("sofa", sofa_asset)[2] == 0.45  # built up to its seat
    with pytest.raises(InputError):
        cat.median_size("no_such_category")


def test_furniture_has_shape_container_and_surfaces():
    cat = catalogue()
    shelf = cat.info("shelving_unit")
    assert shelf.shape == "shelf" and shelf.container == "shelves"
    assert {s.relation for s in shelf.surfaces} == {"on", "in"}
    for s in shelf.surfaces:
        assert 0.0 <= s.height <= 1.0
        if s.relation == "in":
            assert s.clearance is not None and s.height + s.clearance <= 1.0 + 1e-9
    assert cat.info("dining_table").shape == "table"
    assert cat.info("dresser").container == "drawers"
    assert cat.info("fridge").surfaces == ()
    assert cat.info("vanity").source == "heven"


def test_placement_prior_is_a_distribution():
    for category in TARGET_CATEGORIES:
        prior = placement_prior(category)
        assert prior, category
        assert sum(prior.values()) == pytest.approx(1.0)
    laptop = placement_prior("laptop")
    assert max(laptop, key=laptop.get) == "desk"
    built = catalogue().categories("furniture")
    restricted = catalogue().placement_prior("book", built)
    assert set(restricted) <= set(built) and sum(restricted.values()) == pytest.approx(1.0)
    assert catalogue().placement_prior("no_such_category") == {}


def test_objects_given_receptacle_and_room_affinity():
    cat = catalogue()
    on_tv_stand = cat.objects_given_receptacle("tv_stand")
    assert max(on_tv_stand, key=on_tv_stand.get) == "television"
    assert sum(on_tv_stand.values()) == pytest.approx(1.0)
    assert cat.room_affinity("laptop", "bedroom") > cat.room_affinity("laptop", "kitchen")
    assert cat.room_affinity("backpack", "bathroom") < cat.room_affinity("backpack", "hallway")


def test_every_generated_room_type_has_a_furniture_list():
    cat = catalogue()
    built = set(cat.categories("furniture"))
    for room_type in ROOM_TYPES:
        spec = cat.room_spec(room_type)
        assert spec["furniture"]
        for entry in spec["furniture"]:
            assert entry["category"] in built, (room_type, entry)
    with pytest.raises(InputError):
        cat.room_spec("garage")
