"""Captions: an area's is made from its furniture, a room's from its areas' captions, so small
objects that move cost no call; an area or room whose caption input is unchanged keeps its
caption without a VLM call (the cache); a changed one is asked again; a full build captions
everything."""

import numpy as np
from tests.agent.sst.conftest import SLEEP, EchoVLM, bedroom_and_office, camera_frame

from heven.agent.sst.build import SSTBuilder, SSTConfig
from heven.agent.sst.model import SST
from heven.agent.sst.update import Sighting, SSTUpdater, UpdateConfig
from heven.core import Box3D, Caption

AWAY = camera_frame((0.2, 1.0, 1.0), np.pi)  # facing west: nothing of the map in view


def built(grid, rooms, vlm=None):
    builder = SSTBuilder(grid, rooms, vlm or EchoVLM(), SSTConfig())
    return builder, builder.build(bedroom_and_office())


def mug_seen_at(sst, xyz):
    mug = next(e for e in sst.entities() if e.id == "object:9")
    return Sighting("mug", {}, Box3D(xyz, (0.08, 0.08, 0.1)), mug.embedding, 0.8)


class FailingOnceVLM(EchoVLM):
    """Fails its first caption call, then echoes."""

    def caption(self, children):
        self.captions += 1
        if self.captions == 1:
            return Caption("", error="timeout")
        return Caption(" | ".join(children))


def test_the_same_input_is_captioned_once(grid, rooms):
    vlm = EchoVLM()
    builder = SSTBuilder(grid, rooms, vlm)
    first = builder.caption(["bed: pillow", "nightstand: lamp"])
    again = builder.caption(["bed: pillow", "nightstand: lamp"])
    other = builder.caption(["nightstand: lamp", "bed: pillow"])  # another input: the order
    assert first == again == "bed: pillow | nightstand: lamp"
    assert other == "nightstand: lamp | bed: pillow"
    assert (vlm.captions, builder.caption_calls, builder.caption_hits) == (2, 2, 1)


def test_a_failed_caption_is_not_cached(grid, rooms):
    vlm = FailingOnceVLM()
    builder = SSTBuilder(grid, rooms, vlm)
    assert builder.caption(["a", "b"]) == "a; b"  # the fallback join
    assert builder.caption(["a", "b"]) == "a | b"  # asked again, and answered
    assert builder.caption(["a", "b"]) == "a | b" and vlm.captions == 2


def test_a_full_build_captions_every_area_and_room_afresh(grid, rooms):
    vlm = EchoVLM()
    builder, sst = built(grid, rooms, vlm)
    nodes = len(sst.of_kind("area")) + len(sst.of_kind("room"))
    assert vlm.captions == nodes  # every input differs in this home
    builder.build(bedroom_and_office())  # the same entities again: no cache across builds
    assert vlm.captions == 2 * nodes


def test_an_object_moved_on_the_same_pillar_costs_no_call(grid, rooms):
    vlm = EchoVLM()
    builder, sst = built(grid, rooms, vlm)
    up = SSTUpdater(sst, builder)
    captions = {n.id: n.caption for n in sst.nodes.values()}
    calls = vlm.captions
    # the red mug slid 0.35 m along its shelf (beyond the 0.3 m match radius): a move
    report = up.apply([mug_seen_at(sst, (4.05, 3.6, 0.95))], AWAY)
    assert report.moved == ["object:9"] and report.rebuilt_rooms == []
    assert [m.id for m in up.sst.node("pillar:8").members] == ["object:9"]
    # its area and room were touched, their inputs are unchanged: the cache answers
    assert vlm.captions == calls
    assert {n.id: n.caption for n in up.sst.nodes.values()} == captions


def test_an_object_moved_to_another_area_costs_no_call_and_is_listed_where_it_is(grid, rooms):
    vlm = EchoVLM()
    builder, sst = built(grid, rooms, vlm)
    up = SSTUpdater(sst, builder)
    captions = {n.id: n.caption for n in sst.nodes.values()}
    calls = vlm.captions
    report = up.apply([mug_seen_at(sst, (1.6, 0.9, 0.55))], AWAY)  # off the shelf, onto the bed
    assert report.moved == ["object:9"]
    # captions name furniture only: none changed, none was asked for
    assert vlm.captions == calls
    assert {n.id: n.caption for n in up.sst.nodes.values()} == captions
    # the texts the search shows list the mug where it is now
    assert up.sst.describe("area:1.1") == "bed | nightstand with book, pillow, red mug, phone, lamp"
    assert up.sst.describe("area:1.2") == "desk | shelving unit with bag"
    assert "red mug" in up.sst.describe("room:1")


def test_new_furniture_recaptions_its_area_and_room_only(grid, rooms):
    vlm = EchoVLM()
    builder, sst = built(grid, rooms, vlm)
    up = SSTUpdater(sst, builder, UpdateConfig(count_fraction=1.0))  # no room rebuilt
    before = {n.id: n.caption for n in sst.nodes.values() if n.kind in ("area", "room")}
    calls = vlm.captions
    armchair = Sighting("armchair", {}, Box3D((3.4, 2.0, 0.45), (0.8, 0.8, 0.9)), SLEEP, 0.9)
    up.apply([armchair], AWAY)
    assert vlm.captions == calls  # seen once: pending
    report = up.apply([armchair], AWAY)
    assert len(report.added) == 1 and report.rebuilt_rooms == []
    after = {n.id: n.caption for n in up.sst.nodes.values() if n.kind in ("area", "room")}
    changed = sorted(k for k in after if after[k] != before[k])
    area = up.sst.node(f"pillar:{report.added[0].split(':')[1]}").parent
    assert changed == sorted([area, "room:1"]) and vlm.captions == calls + 2
    assert "armchair" in after[area]


def test_a_loaded_tree_keeps_its_captions_while_their_input_is_unchanged(grid, rooms, tmp_path):
    _, sst = built(grid, rooms)
    sst.save(tmp_path / "home.sst")
    vlm = EchoVLM()
    loaded = SST.load(tmp_path / "home.sst")
    up = SSTUpdater(loaded, SSTBuilder(grid, rooms, vlm, SSTConfig()))  # an empty cache, seeded
    # (with every caption, the one-pillar areas of room 2 too)
    up.apply([mug_seen_at(loaded, (1.2, 3.4, 0.8))], AWAY)  # onto the desk
    assert vlm.captions == 0
    up.rebuild_room(1)  # re-clustered into the areas it had
    assert vlm.captions == 0
    up.rebuild()  # a full rebuild asks afresh
    assert vlm.captions == len(up.sst.of_kind("area")) + len(up.sst.of_kind("room"))


def test_a_room_rebuilt_into_the_areas_it_had_costs_no_call(grid, rooms):
    vlm = EchoVLM()
    builder, sst = built(grid, rooms, vlm)
    up = SSTUpdater(sst, builder)
    before = {a.id: (a.children, a.caption) for a in sst.children("room:2")}
    calls = vlm.captions
    sofa = next(e for e in sst.entities() if e.id == "object:10")
    pushed = Sighting("sofa", {}, Box3D((6.6, 3.4, 0.4), (2.0, 0.8, 0.8)), sofa.embedding, 0.9)
    report = up.apply([pushed], AWAY)  # pushed 0.6 m east: room 2 is re-clustered
    assert report.rebuilt_rooms == [2]
    assert {a.id: (a.children, a.caption) for a in up.sst.children("room:2")} == before
    assert vlm.captions == calls  # same pillars and descriptions per area: all from the cache
