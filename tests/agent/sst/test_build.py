"""Bottom-up construction on the hand-made two-room map: areas, rooms, captions, reach, depths."""

import dataclasses
import math
import random

import pytest
from tests.agent.sst.conftest import CAPTION_USAGE, EchoVLM, bedroom_and_office, entity

from heven.agent.sst.build import SSTBuilder, SSTConfig, build_sst, make_pillar
from heven.agent.sst.support import SupportConfig
from heven.core import ConfigError, InputError


def children_ids(sst, node_id):
    return [c.id for c in sst.children(node_id)]


def test_full_tree_has_rooms_areas_and_pillars(grid, rooms):
    vlm = EchoVLM()
    sst = build_sst(bedroom_and_office(), grid, rooms, vlm)
    assert sst.depth == 3
    assert children_ids(sst, "root") == ["room:1", "room:2"]
    # two obvious groups in the west room: sleeping (bed, night stand) and work (desk, shelf)
    assert children_ids(sst, "room:1") == ["area:1.1", "area:1.2"]
    assert children_ids(sst, "area:1.1") == ["pillar:1", "pillar:4"]
    assert children_ids(sst, "area:1.2") == ["pillar:6", "pillar:8"]
    assert [p.id for p in sst.leaves("room:2")] == ["pillar:10", "pillar:12"]
    assert all(leaf.key is not None for leaf in sst.leaves())
    # captions bottom-up: areas from their furniture, rooms from area captions; the text the
    # VLM is shown adds the objects on that furniture
    assert sst.node("area:1.1").caption == "bed | nightstand"
    assert sst.node("room:1").caption == (
        sst.node("area:1.1").caption + " | " + sst.node("area:1.2").caption
    )
    assert sst.describe("area:1.1") == "bed | nightstand with book, pillow, phone, lamp"
    areas, rooms_count = len(sst.of_kind("area")), len(sst.of_kind("room"))
    assert vlm.captions == areas + rooms_count
    assert sst.usage.input_tokens == CAPTION_USAGE.input_tokens * vlm.captions
    assert sst.usage.latency_s == pytest.approx(CAPTION_USAGE.latency_s * vlm.captions)


def test_reachability_edges_join_siblings_only_with_geodesic_weights(grid, rooms):
    sst = build_sst(bedroom_and_office(), grid, rooms, EchoVLM())
    # room anchors at their centroids (2.06, 2.0) and (5.99, 2.0): straight through the door
    assert sst.reach_distance("room:1", "room:2") == pytest.approx(3.94, abs=0.15)
    assert math.isfinite(sst.reach_distance("area:1.1", "area:1.2"))
    assert sst.reach_distance("area:1.1", "area:2.1") == math.inf  # not siblings
    assert sst.reach_distance("pillar:1", "pillar:4") == math.inf  # no pillar edges
    assert set(sst.reach) == {
        ("room:1", "room:2"),
        ("area:1.1", "area:1.2"),
        ("area:2.1", "area:2.2"),
    }


def test_a_wall_makes_the_geodesic_longer_than_the_straight_line(grid, rooms):
    builder = SSTBuilder(grid, rooms, EchoVLM(), SSTConfig(approach_radius=0.3))
    west = make_pillar(entity(1, "table", (3.0, 3.5, 0.4), (0.6, 0.6, 0.8)), [])
    east = make_pillar(entity(2, "table", (5.0, 3.5, 0.4), (0.6, 0.6, 0.8)), [])
    distance = builder.pillar_geodesics([west, east])[0, 1]
    # the regions face each other 0.8 m apart across the wall (x 3.6 and 4.4); the way runs
    # from the west region's corner (3.3, 3.2) + 0.3 m round the wall's end (4.0-4.1, 2.5) to
    # the east one's corner (4.7, 3.2): (0.99 - 0.3) + 0.1 + (0.92 - 0.3) = 1.41 m
    assert distance == pytest.approx(1.41, abs=0.15)


@pytest.mark.parametrize(
    ("depth", "top_kind", "kinds"),
    [
        (0, "object", {"object"}),
        (1, "pillar", {"pillar"}),
        (2, "area", {"area", "pillar"}),
        (3, "room", {"room", "area", "pillar"}),
    ],
)
def test_depth_option_selects_the_levels(grid, rooms, depth, top_kind, kinds):
    sst = build_sst(bedroom_and_office(), grid, rooms, EchoVLM(), SSTConfig(depth=depth))
    assert {c.kind for c in sst.children("root")} == {top_kind}
    assert {n.kind for n in sst.nodes.values()} - {"root"} == kinds
    assert len(sst.entities()) == 13  # every object kept, whatever the depth
    leaf_kind = "object" if depth == 0 else "pillar"
    assert {leaf.kind for leaf in sst.leaves()} == {leaf_kind}
    if depth == 0:
        assert sst.describe("object:9") == "mug (red)"


def test_ids_do_not_depend_on_the_order_of_the_objects(grid, rooms):
    objects = bedroom_and_office()
    shuffled = objects[:]
    random.Random(3).shuffle(shuffled)
    a = build_sst(objects, grid, rooms, EchoVLM())
    b = build_sst(shuffled, grid, rooms, EchoVLM())
    assert {k: v.children for k, v in a.nodes.items()} == {
        k: v.children for k, v in b.nodes.items()
    }


@pytest.mark.parametrize(
    ("alpha", "areas"),
    [
        # geodesic only: bed and night stand touch (0 m); desk 0.8 m from the bed, shelf 1.3 m
        # from the desk: both beyond the cut (0.5 m)
        (1.0, [["pillar:1", "pillar:4"], ["pillar:6"], ["pillar:8"]]),
        # meaning only: sleeping and work furniture
        (0.0, [["pillar:1", "pillar:4"], ["pillar:6", "pillar:8"]]),
    ],
)
def test_alpha_weighs_distance_against_meaning(grid, rooms, alpha, areas):
    cut = 0.5 / 3.0 if alpha == 1.0 else 0.1
    config = SSTConfig(alpha=alpha, cut=cut, approach_radius=0.2)
    sst = build_sst(bedroom_and_office(), grid, rooms, EchoVLM(), config)
    assert [a.children for a in sst.children("room:1")] == areas


def test_without_a_room_map_areas_cover_all_pillars(grid):
    sst = build_sst(bedroom_and_office(), grid, None, EchoVLM(), SSTConfig(depth=2))
    assert all(a.id.startswith("area:0.") for a in sst.children("root"))
    assert len(sst.leaves()) == 6


def test_config_from_a_table_round_trips_and_names_unknown_fields():
    config = SSTConfig(depth=2, cut=0.4, support=SupportConfig(sink=0.03))
    assert SSTConfig.from_dict(dataclasses.asdict(config)) == config
    assert SSTConfig.from_dict({"alpha": 0.5}).alpha == 0.5
    with pytest.raises(ConfigError, match=r"'support\.snk'"):
        SSTConfig.from_dict({"support": {"snk": 0.1}})
    with pytest.raises(ConfigError, match="'alpah'"):
        SSTConfig.from_dict({"alpah": 0.1})


def test_bad_config_is_an_input_error():
    with pytest.raises(InputError, match="depth"):
        SSTConfig(depth=4)
    with pytest.raises(InputError, match="alpha"):
        SSTConfig(alpha=1.5)
