"""Continuous update on the hand-made two-room map: decay vs occlusion, new and moved objects,
event-driven local reconstruction against a full rebuild."""

import numpy as np
import pytest
from tests.agent.sst.conftest import (
    SMALL,
    WORK,
    EchoVLM,
    bedroom_and_office,
    camera_frame,
    unit,
)

from heven.agent.sst.build import SSTBuilder, SSTConfig
from heven.agent.sst.update import Sighting, SSTUpdater, UpdateConfig, view_state
from heven.core import Box3D, Detection, InputError, Observation, Pose2D

# From (0.2, 1.0) at 1 m height facing +x the camera sees the bed's objects and the lamp; the
# desk's bag at (0.9, 3.5) is 74 degrees off axis, outside the 90 degree field of view.
EYE = (0.2, 1.0, 1.0)


def updater(grid, rooms, depth=3, config=None):
    builder = SSTBuilder(grid, rooms, EchoVLM(), SSTConfig(depth=depth))
    return SSTUpdater(builder.build(bedroom_and_office()), builder, config)


def sighting(label, center, size, embedding=SMALL, score=0.8):
    return Sighting(label, {}, Box3D(center, size), embedding, score)


def confidence(sst, entity_id):
    found = [e for e in sst.entities() if e.id == entity_id]
    return found[0].confidence if found else None


def test_view_state_uses_the_camera_model_and_the_depth():
    config = UpdateConfig()
    open_view = camera_frame(EYE, 0.0)
    assert view_state(np.array([2.0, 1.0, 1.0]), open_view, config) == "visible"
    assert view_state(np.array([-1.0, 1.0, 1.0]), open_view, config) == "out_of_view"  # behind
    assert view_state(np.array([9.0, 1.0, 1.0]), open_view, config) == "out_of_view"  # range
    assert view_state(np.array([0.5, 5.0, 1.0]), open_view, config) == "out_of_view"  # aside
    wall = camera_frame(EYE, 0.0, depth=0.5)  # something 0.5 m in front hides the rest
    assert view_state(np.array([2.0, 1.0, 1.0]), wall, config) == "occluded"
    assert view_state(np.array([0.6, 1.0, 1.0]), wall, config) == "visible"  # within margin
    blind = camera_frame(EYE, 0.0, depth=np.nan)
    assert view_state(np.array([2.0, 1.0, 1.0]), blind, config) == "occluded"


def test_decay_removes_what_is_in_view_and_unseen_only(grid, rooms):
    up = updater(grid, rooms)
    frame = camera_frame(EYE, 0.0)
    pillow = sighting("pillow", (1.6, 1.4, 0.56), (0.4, 0.3, 0.12))
    report = up.apply([pillow], frame)
    assert report.seen == ["object:3"]
    assert confidence(up.sst, "object:3") == pytest.approx(0.9 + 0.5 * 0.1)
    assert confidence(up.sst, "object:2") == pytest.approx(0.9 * 0.6)  # book: in view, unseen
    assert confidence(up.sst, "object:7") == 0.9  # bag: out of view
    assert confidence(up.sst, "object:1") == 0.9  # furniture does not decay
    up.apply([pillow], frame)
    report = up.apply([pillow], frame)  # 0.9 * 0.6^3 = 0.19 < 0.25
    assert {"object:2", "object:13", "object:5"} <= set(report.removed)
    assert [m.id for m in up.sst.node("pillar:1").members] == ["object:3"]
    assert confidence(up.sst, "object:7") == 0.9
    # the bed's area lists the objects left
    assert up.sst.describe("area:1.1") == "bed | nightstand with pillow"


@pytest.mark.parametrize(
    "frame",
    [camera_frame(EYE, 0.0, depth=0.3), camera_frame(EYE, np.pi)],
    ids=["occluded", "facing-away"],
)
def test_occluded_or_out_of_view_objects_keep_their_confidence(grid, rooms, frame):
    up = updater(grid, rooms)
    for _ in range(6):
        report = up.apply([], frame)
        assert report.decayed == [] and report.removed == []
    assert all(e.confidence == 0.9 for e in up.sst.entities())


def test_a_moved_object_keeps_its_id_and_joins_the_pillar_that_now_supports_it(grid, rooms):
    up = updater(grid, rooms)
    mug = next(e for e in up.sst.entities() if e.id == "object:9")
    seen = Sighting("mug", {}, Box3D((1.2, 3.4, 0.8), (0.08, 0.08, 0.1)), mug.embedding, 0.8)
    report = up.apply([seen], camera_frame(EYE, np.pi))
    assert report.moved == ["object:9"]
    assert [m.id for m in up.sst.node("pillar:6").members] == ["object:7", "object:9"]
    assert up.sst.node("pillar:8").members == []
    assert up.sst.describe("pillar:6") == "desk: bag, red mug"
    assert up.sst.describe("area:1.2") == "desk | shelving unit with bag, red mug"
    assert report.rebuilt_rooms == []  # a small object moving does not restructure


def test_new_objects_are_confirmed_then_attached(grid, rooms):
    up = updater(grid, rooms)
    away = camera_frame(EYE, np.pi)
    cup = sighting("cup", (2.65, 0.45, 0.65), (0.08, 0.08, 0.1), unit(0, 0, 0, 1))
    assert up.apply([cup], away).added == []  # seen once: pending
    assert up.apply([cup], away).added == ["object:14"]
    assert [m.id for m in up.sst.node("pillar:4").members] == ["object:5", "object:14"]
    chair = sighting("chair", (7.0, 1.0, 0.45), (0.5, 0.5, 0.9), unit(0, 1, 0, 0, 1))
    up.apply([chair], away)
    report = up.apply([chair], away)
    assert report.added == ["object:15"]
    assert up.sst.node("pillar:15").key.label == "chair"  # furniture: a pillar of its own
    # room 2 went from 2 to 3 pillars (50 % >= 25 %): rebuilt locally
    assert report.rebuilt_rooms == [2]
    assert up.sst.parent("pillar:15").id.startswith("area:2.")


def _areas(sst, room):
    return {
        a.id: (a.children, a.caption, {k: v for k, v in sst.reach.items() if a.id in k})
        for a in sst.children(room)
    }


def test_local_reconstruction_equals_a_full_rebuild(grid, rooms):
    up = updater(grid, rooms)
    before = _areas(up.sst, "room:1")
    # the sofa was pushed 0.6 m east: more than the 0.5 m displacement threshold
    sofa = next(e for e in up.sst.entities() if e.id == "object:10")
    pushed = Sighting("sofa", {}, Box3D((6.6, 3.4, 0.4), (2.0, 0.8, 0.8)), sofa.embedding, 0.9)
    report = up.apply([pushed], camera_frame(EYE, np.pi))
    assert report.rebuilt_rooms == [2]
    full = up.builder.build(up.sst.entities())
    assert _areas(up.sst, "room:1") == before == _areas(full, "room:1")  # unchanged room
    assert _areas(up.sst, "room:2") == _areas(full, "room:2")  # the rebuilt one
    assert up.sst.node("pillar:10").center == pytest.approx([6.6, 3.4])
    assert up.rebuild().nodes.keys() == full.nodes.keys()  # a full rebuild on request


def test_small_displacements_accumulate_until_the_threshold(grid, rooms):
    up = updater(grid, rooms)
    sofa = next(e for e in up.sst.entities() if e.id == "object:10")
    away = camera_frame(EYE, np.pi)
    rebuilt = []
    for step in range(1, 4):  # 0.2 m at a time: 0.2, 0.4, 0.6 m in total
        moved = Box3D((6.0 + 0.2 * step, 3.4, 0.4), (2.0, 0.8, 0.8))
        rebuilt.append(up.apply([Sighting("sofa", {}, moved, sofa.embedding, 0.9)], away))
    assert [r.rebuilt_rooms for r in rebuilt] == [[], [], [2]]


def test_a_partial_view_of_furniture_that_did_not_move_is_no_displacement(grid, rooms):
    up = updater(grid, rooms)
    sofa = next(e for e in up.sst.entities() if e.id == "object:10")
    stored = sofa.box
    west_half = Box3D((5.5, 3.4, 0.4), (1.0, 0.8, 0.8))  # inside the stored footprint
    for _ in range(5):
        report = up.apply(
            [Sighting("sofa", {}, west_half, sofa.embedding, 0.9)], camera_frame(EYE, np.pi)
        )
        assert report.seen == ["object:10"] and report.rebuilt_rooms == []
    assert sofa.box == stored  # the fused box is kept
    sticking_out = Box3D((4.9, 3.4, 0.4), (1.0, 0.8, 0.8))  # 0.6 m beyond its west end
    report = up.apply(
        [Sighting("sofa", {}, sticking_out, sofa.embedding, 0.9)], camera_frame(EYE, np.pi)
    )
    assert report.rebuilt_rooms == [2]


def test_flat_list_update_adds_and_removes_objects(grid, rooms):
    up = updater(grid, rooms, depth=0)
    frame = camera_frame(EYE, 0.0)
    cup = sighting("cup", (2.65, 0.45, 0.65), (0.08, 0.08, 0.1), unit(0, 0, 0, 1))
    for _ in range(3):
        report = up.apply([cup], frame)
    assert "object:14" in up.sst.nodes and up.sst.node("object:14").parent == "root"
    assert "object:2" not in up.sst.nodes  # the book decayed out of the flat list
    assert "object:7" in up.sst.nodes  # out of view
    assert report.rebuilt_rooms == []


class FixedEmbedder:
    def embed_detections(self, frame, detections):
        return np.tile(SMALL, (len(detections), 1))


def test_observations_are_localised_from_depth(grid, rooms):
    up = SSTUpdater(updater(grid, rooms).sst, updater(grid, rooms).builder, None, FixedEmbedder())
    frame = camera_frame(EYE, 0.0, depth=2.0)
    mask = np.zeros((48, 64), bool)
    mask[20:28, 28:36] = True
    observation = Observation(0.0, Pose2D(0.2, 1.0), frame, (Detection("box", 0.9, mask),))
    (seen,) = up.sightings(observation)
    assert seen.label == "box"
    assert seen.box.center[0] == pytest.approx(2.2, abs=0.05)  # 2 m in front of the camera
    assert seen.box.center[1] == pytest.approx(1.0, abs=0.1)


def test_update_config_checks():
    with pytest.raises(InputError, match="decay"):
        UpdateConfig(decay=1.0)


def test_pushed_furniture_takes_its_objects_along_and_restructures_its_room(grid, rooms):
    up = updater(grid, rooms)
    desk = next(e for e in up.sst.entities() if e.id == "object:6")
    # pushed 0.8 m south: its centre is 0.5 m beyond its old box grown by the match radius
    pushed = Sighting("desk", {}, Box3D((1.0, 2.7, 0.375), (1.2, 0.6, 0.75)), desk.embedding, 0.9)
    facing_north = camera_frame(EYE, np.pi / 2)
    pillars = len(up.sst.of_kind("pillar"))
    report = up.apply([pushed], facing_north)
    assert report.moved == ["object:6"] and report.added == []
    assert report.rebuilt_rooms == [1]  # 0.8 m of displacement > 0.5 m
    pillar = up.sst.node("pillar:6")
    assert pillar.key.box.center == (1.0, 2.7, 0.375)
    assert pillar.members[0].box.center == pytest.approx((0.9, 2.7, 0.85))  # the bag went along
    assert len(up.sst.of_kind("pillar")) == pillars
    again = up.apply([pushed], facing_north)  # now where the tree has it
    assert again.seen == ["object:6"] and again.moved == [] and again.added == []


def test_furniture_of_another_kind_where_a_desk_was_pushed_is_new(grid, rooms):
    up = updater(grid, rooms)
    table = Sighting("table", {}, Box3D((1.0, 2.7, 0.375), (1.2, 0.6, 0.75)), WORK, 0.9)
    facing_north = camera_frame(EYE, np.pi / 2)
    assert up.apply([table], facing_north).moved == []
    report = up.apply([table], facing_north)  # a second view confirms it
    assert report.moved == [] and len(report.added) == 1
    assert up.sst.node("pillar:6").key.box.center == (1.0, 3.5, 0.375)


@pytest.mark.parametrize(("south", "pushed"), [(0.7, True), (1.5, False)])
def test_furniture_out_of_view_counts_as_pushed_only_if_it_still_touches(
    grid, rooms, south, pushed
):
    up = updater(grid, rooms)
    desk = next(e for e in up.sst.entities() if e.id == "object:6")  # y from 3.2 to 3.8
    box = Box3D((1.0, 3.5 - south, 0.375), (1.2, 0.6, 0.75))  # 0.1 m apart, or 0.9 m
    away = camera_frame(EYE, np.pi)  # the desk's old place is out of view
    report = up.apply([Sighting("desk", {}, box, desk.embedding, 0.9)], away)
    assert report.moved == (["object:6"] if pushed else [])


def test_two_sightings_in_one_frame_move_a_member_once(grid, rooms):
    up = updater(grid, rooms)
    mug = next(e for e in up.sst.entities() if e.id == "object:9")
    onto_desk = Sighting("mug", {}, Box3D((1.2, 3.4, 0.8), (0.08, 0.08, 0.1)), mug.embedding, 0.8)
    onto_bed = Sighting("mug", {}, Box3D((1.6, 0.9, 0.55), (0.08, 0.08, 0.1)), mug.embedding, 0.8)
    report = up.apply([onto_desk, onto_bed], camera_frame(EYE, np.pi))
    assert report.moved == ["object:9"]
    holders = [p.id for p in up.sst.of_kind("pillar") if "object:9" in [m.id for m in p.members]]
    assert holders == ["pillar:6"]  # the desk; the other mug is pending, a new object
