"""The tree's navigation, texts and pruning (contract used by the search engine)."""

import math

import pytest
from tests.agent.sst.conftest import EchoVLM, bedroom_and_office

from heven.agent.sst.build import build_sst
from heven.agent.sst.render import render_png, render_text
from heven.core import InputError


@pytest.fixture
def sst(grid, rooms):
    return build_sst(bedroom_and_office(), grid, rooms, EchoVLM())


def test_navigation(sst):
    assert sst.parent("pillar:4").id == "area:1.1"
    assert sst.parent("root") is None
    assert [n.id for n in sst.siblings("area:1.1")] == ["area:1.2"]
    assert [n.id for n in sst.siblings("room:1")] == ["room:2"]
    assert sst.siblings("root") == []
    assert [n.id for n in sst.leaves("room:1")] == ["pillar:1", "pillar:4", "pillar:6", "pillar:8"]
    with pytest.raises(InputError, match="no node 'pillar:99'"):
        sst.node("pillar:99")


def test_describe_pillars_by_key_and_members(sst):
    assert sst.describe("pillar:8") == "shelving unit: red mug"
    assert sst.describe("pillar:12") == "shoe"
    assert sst.describe("area:2.2") == sst.node("area:2.2").caption


def test_remove_leaves_prunes_empty_parents_and_their_edges(sst):
    pruned = sst.remove_leaves(["pillar:12"])
    assert "area:2.2" not in pruned.nodes  # left without pillars
    assert pruned.children("room:2")[0].id == "area:2.1"
    assert pruned.reach_distance("area:2.1", "room:1") == math.inf
    assert ("area:2.1", "area:2.2") not in pruned.reach
    assert "pillar:12" in sst.nodes and "area:2.2" in sst.nodes  # the original is untouched
    emptied = sst.remove_leaves([p.id for p in sst.leaves("room:2")])
    assert [r.id for r in emptied.children("root")] == ["room:1"]
    with pytest.raises(InputError, match="not a pillar"):
        sst.remove_leaves(["area:1.1"])


def test_stats_count_every_level(sst):
    stats = sst.stats()
    assert {k: stats[k] for k in ("depth", "rooms", "areas", "pillars", "members")} == {
        "depth": 3,
        "rooms": 2,
        "areas": 4,
        "pillars": 6,
        "members": 7,
    }
    assert stats["entities"] == 13
    assert 0 < stats["size_mb"] < 0.1


def test_text_rendering_shows_the_tree(sst):
    lines = render_text(sst).splitlines()
    assert lines[0].startswith("SST depth 3: 2 rooms, 4 areas, 6 pillars, 7 members")
    assert lines[1].startswith("room:1 (")
    assert lines[1].endswith("[reach: room:2 3.8 m]")  # 3.94 m straight, less a cell (grid)
    assert lines[3] == "    pillar:1 (1.2, 1.2) bed: book, pillow, phone"
    assert len(lines) == 1 + 2 + 4 + 6


def test_png_overlay(sst, grid, tmp_path):
    path = tmp_path / "sst.png"
    render_png(sst, grid, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    image = matplotlib.image.imread(path)
    assert image.shape[0] > 100 and image.shape[1] > 100


def test_add_and_detach(sst):
    from tests.agent.sst.conftest import entity

    from heven.agent.sst.build import make_object

    node = make_object(entity(40, "cup", (1.0, 1.0, 0.6), (0.1, 0.1, 0.1)))
    assert sst.add(node, "area:1.1") == "object:40"
    assert sst.parent("object:40").id == "area:1.1"
    with pytest.raises(InputError, match="already has a node 'object:40'"):
        sst.add(node, "area:1.2")
    sst.detach("area:1.1")  # a subtree goes whole
    assert not {"area:1.1", "pillar:1", "pillar:4", "object:40"} & set(sst.nodes)
    assert ("area:1.1", "area:1.2") not in sst.reach
