"""The procedural scene generator: determinism, counts, geometry, reachability, entropy."""

from __future__ import annotations

import itertools
import math
from collections import Counter, deque

import numpy as np
import pytest
import shapely

from heven.core import TARGET_CATEGORIES, ConfigError, InputError
from heven.world.generation import (
    SUITES,
    MultiRoomConfig,
    SingleRoomConfig,
    generate_scene,
    generate_scenes,
    normalized_entropy,
)
from heven.world.generation.entropy import allocate
from heven.world.navigation import NavGrid
from heven.world.scene import ROOM_TYPES, Scene, parse_scene
from heven.world.validate import validate_scene

MULTI_SEEDS = (0, 3, 7, 11)


@pytest.fixture(scope="module")
def multi_scenes() -> list[Scene]:
    return [generate_scene("multi-room", seed) for seed in MULTI_SEEDS]


@pytest.fixture(scope="module")
def single_scene() -> Scene:
    return generate_scene("single-room", 5)


def _all_scenes(multi_scenes, single_scene):
    return [*multi_scenes, single_scene]


def _footprint(box) -> shapely.Polygon:
    return shapely.Polygon(box.to_box().footprint())


# ---------------------------------------------------------------- determinism and API


@pytest.mark.parametrize("suite", SUITES)
def test_same_seed_gives_byte_identical_scenes(suite):
    a = generate_scene(suite, 42).model_dump_json()
    b = generate_scene(suite, 42).model_dump_json()
    assert a == b
    assert generate_scene(suite, 43).model_dump_json() != a


def test_generate_scenes_uses_child_seeds_and_ids():
    scenes = list(generate_scenes("multi-room", 2, 42, MultiRoomConfig(settle=False)))
    assert [s.id for s in scenes] == ["multi-room-s42-0000", "multi-room-s42-0001"]
    again = generate_scene("multi-room", 42, MultiRoomConfig(settle=False), index=1)
    assert again.model_dump_json() == scenes[1].model_dump_json()
    assert scenes[0].model_dump_json() != scenes[1].model_dump_json()


def test_meta_records_how_the_scene_was_made(multi_scenes, single_scene):
    meta = multi_scenes[0].meta
    assert meta["suite"] == "multi-room" and meta["seed"] == MULTI_SEEDS[0]
    assert meta["generator_version"] and meta["params"]["max_rooms"] == 8
    assert meta["settled"] is True
    assert single_scene.meta["suite"] == "single-room"
    assert single_scene.meta["params"]["object_count"] == 50


def test_scenes_round_trip_through_the_file_format(multi_scenes):
    scene = multi_scenes[0]
    assert parse_scene(scene.model_dump_json()).model_dump_json() == scene.model_dump_json()


@pytest.mark.parametrize("suite", ["multi_room", "", "MULTI-ROOM"])
def test_unknown_suite_is_an_input_error(suite):
    with pytest.raises(InputError, match="unknown suite"):
        generate_scene(suite, 1)
    with pytest.raises(InputError):
        generate_scenes(suite, 3, 1)  # raised at once, not when iterated


@pytest.mark.parametrize("seed", [-1, 1.5, "3", None, True])
def test_bad_seed_is_an_input_error(seed):
    with pytest.raises(InputError, match="seed"):
        generate_scene("multi-room", seed)


def test_bad_configs_are_config_errors():
    with pytest.raises(ConfigError):
        generate_scene("multi-room", 1, SingleRoomConfig())
    with pytest.raises(ConfigError):
        MultiRoomConfig(min_rooms=5, max_rooms=4)
    with pytest.raises(ConfigError):
        SingleRoomConfig(spatial_entropy=1.5)
    with pytest.raises(ConfigError):
        SingleRoomConfig(object_count=5)
    with pytest.raises(ConfigError):
        MultiRoomConfig(door_width=(1.0, 0.9))
    with pytest.raises(InputError):
        generate_scenes("multi-room", -1, 1)


# ---------------------------------------------------------------- layout


def test_rooms_count_types_and_extent(multi_scenes):
    for scene in multi_scenes:
        assert 3 <= len(scene.rooms) <= 8
        assert all(room.type in ROOM_TYPES for room in scene.rooms)
        points = np.concatenate([np.array(r.polygon) for r in scene.rooms])
        extent = points.max(axis=0) - points.min(axis=0)
        assert (extent <= 20.0 + 1e-9).all()
        union = shapely.union_all([shapely.Polygon(r.polygon) for r in scene.rooms])
        total = sum(shapely.Polygon(r.polygon).area for r in scene.rooms)
        assert union.area == pytest.approx(total)  # rooms do not overlap


def test_room_counts_cover_the_range():
    cfg = MultiRoomConfig(settle=False, clutter=False)
    scenes = [generate_scene("multi-room", s, cfg) for s in range(12)]
    counts = {len(scene.rooms) for scene in scenes}
    assert min(counts) <= 4 and max(counts) >= 6
    for scene in scenes:
        types = Counter(room.type for room in scene.rooms)
        assert types["living_room"] == 1 and types["kitchen"] == 1
        assert types["bathroom"] <= 2 and types["dining_room"] <= 1 and types["hallway"] <= 1


def test_doors_connect_every_room(multi_scenes):
    for scene in multi_scenes:
        ids = [r.id for r in scene.rooms]
        neighbours = {i: set() for i in ids}
        for door in scene.doors:
            assert 0.9 <= door.width <= 1.0
            a, b = door.rooms
            neighbours[a].add(b)
            neighbours[b].add(a)
        seen, queue = {ids[0]}, deque([ids[0]])
        while queue:
            for nxt in neighbours[queue.popleft()] - seen:
                seen.add(nxt)
                queue.append(nxt)
        assert seen == set(ids), scene.id


def test_walls_leave_door_gaps(multi_scenes):
    for scene in multi_scenes:
        walls = [
            shapely.LineString([w.a, w.b]).buffer(w.thickness / 2, cap_style="flat")
            for w in scene.walls
        ]
        for door in scene.doors:
            assert not any(w.contains(shapely.Point(door.center)) for w in walls), door.id


# ---------------------------------------------------------------- furniture and objects


def test_no_furniture_overlaps(multi_scenes, single_scene):
    for scene in _all_scenes(multi_scenes, single_scene):
        footprints = [_footprint(f.box) for f in scene.furniture]
        for (i, a), (j, b) in itertools.combinations(enumerate(footprints), 2):
            assert a.intersection(b).area < 1e-6, (
                scene.id,
                scene.furniture[i].id,
                scene.furniture[j].id,
            )


def test_furniture_stands_inside_its_room(multi_scenes):
    for scene in multi_scenes:
        rooms = {r.id: shapely.Polygon(r.polygon) for r in scene.rooms}
        for f in scene.furniture:
            assert rooms[f.room].buffer(1e-6).contains(_footprint(f.box)), f.id
            assert f.box.center[2] == pytest.approx(f.box.size[2] / 2)  # on the floor


def test_five_distinct_instances_per_target_category(multi_scenes):
    for scene in multi_scenes:
        by_category = Counter(o.category for o in scene.objects if o.is_target_category)
        assert by_category == {c: 5 for c in TARGET_CATEGORIES}
        for category in TARGET_CATEGORIES:
            instances = [o for o in scene.objects if o.category == category]
            sets = {tuple(sorted(o.attributes.items())) for o in instances}
            assert len(sets) == 5
            assert len({o.attributes["color"] for o in instances}) == 5
            assert all(
                o.attributes.get("material") and o.attributes.get("detail") for o in instances
            )


def test_clutter_dresses_the_furniture(multi_scenes):
    for scene in multi_scenes:
        clutter = [o for o in scene.objects if not o.is_target_category]
        assert len(clutter) >= 5
        assert len({o.id for o in scene.objects}) == len(scene.objects)


def test_objects_rest_on_their_support(multi_scenes, single_scene):
    for scene in _all_scenes(multi_scenes, single_scene):
        furniture = scene.furniture_by_id()
        for obj in scene.objects:
            assert obj.support is not None
            support = furniture[obj.support.furniture]
            surface = support.surface(obj.support.surface)
            assert surface.relation == obj.support.relation
            box = obj.box.to_box()
            assert abs(box.bottom_z - surface.z) <= 0.02, obj.id
            assert support.box.to_box().contains_xy(box.footprint(), margin=-0.005).all(), obj.id
            if surface.relation == "in":
                assert box.top_z <= surface.z + surface.clearance + 1e-6, obj.id
            assert obj.room == support.room


def test_objects_do_not_interpenetrate(multi_scenes, single_scene):
    for scene in _all_scenes(multi_scenes, single_scene):
        groups: dict[tuple, list] = {}
        for obj in scene.objects:
            groups.setdefault((obj.support.furniture, obj.support.surface), []).append(obj)
        for objs in groups.values():
            for a, b in itertools.combinations(objs, 2):
                overlap = _footprint(a.box).intersection(_footprint(b.box)).area
                assert overlap < 1e-4, (a.id, b.id)


def test_every_target_can_be_reached_within_the_success_radius(multi_scenes, single_scene):
    for scene in _all_scenes(multi_scenes, single_scene):
        grid = NavGrid.from_scene(scene, robot_radius=0.25, resolution=0.05)
        for obj in scene.objects:
            if obj.is_target_category:
                region = grid.success_region(np.array(obj.box.center[:2]), radius=1.0)
                assert region.any(), (scene.id, obj.id)


def test_scenes_pass_validation(multi_scenes, single_scene):
    for scene in _all_scenes(multi_scenes, single_scene):
        errors = [p for p in validate_scene(scene) if p.is_error]
        assert errors == [], scene.id


def test_without_settling_objects_rest_exactly():
    scene = generate_scene("multi-room", 2, MultiRoomConfig(settle=False))
    assert scene.meta["settled"] is False
    furniture = scene.furniture_by_id()
    for obj in scene.objects:
        surface = furniture[obj.support.furniture].surface(obj.support.surface)
        assert obj.box.to_box().bottom_z == pytest.approx(surface.z, abs=2e-4)


# ---------------------------------------------------------------- single room and entropy


def test_single_room_has_one_room_and_the_requested_object_count():
    cfg = SingleRoomConfig(object_count=23, spatial_entropy=0.5, settle=False, clutter=False)
    scene = generate_scene("single-room", 3, cfg)
    assert len(scene.rooms) == 1
    counts = Counter(o.category for o in scene.objects)
    assert sum(counts.values()) == 23
    assert set(counts) == set(TARGET_CATEGORIES)
    assert sorted(counts.values()) == [2] * 7 + [3] * 3
    assert scene.meta["object_count"] == 23


def test_single_room_parameters_drawn_per_scene_when_not_given():
    cfg = SingleRoomConfig(object_count=None, spatial_entropy=None, settle=False, clutter=False)
    scenes = list(generate_scenes("single-room", 2, 1, cfg))
    for scene in scenes:
        n = scene.meta["object_count"]
        assert 20 <= n <= 100 and n % 10 == 0
        assert len(scene.objects) == n
        assert 0.0 <= scene.meta["spatial_entropy"]["target"] <= 1.0
    assert scenes[0].meta["object_count"] != scenes[1].meta["object_count"]


def test_single_room_furniture_does_not_depend_on_the_parameters():
    a = generate_scene(
        "single-room", 9, SingleRoomConfig(object_count=20, spatial_entropy=0.1, settle=False)
    )
    b = generate_scene(
        "single-room", 9, SingleRoomConfig(object_count=60, spatial_entropy=0.9, settle=False)
    )
    assert [f.model_dump() for f in a.furniture] == [f.model_dump() for f in b.furniture]


@pytest.mark.parametrize("seed", [0, 4])
def test_spatial_entropy_is_monotone_in_its_parameter(seed):
    achieved = []
    for target in (0.0, 0.35, 0.7, 1.0):
        cfg = SingleRoomConfig(object_count=50, spatial_entropy=target, settle=False)
        scene = generate_scene("single-room", seed, cfg)
        record = scene.meta["spatial_entropy"]
        assert record["target"] == target and record["objects"] == 50
        assert sum(o.is_target_category for o in scene.objects) == 50
        achieved.append(record["achieved"])
    # monotone up to placement noise: an object that does not fit in its cell spills over
    assert all(b >= a - 0.02 for a, b in itertools.pairwise(achieved)), achieved
    assert achieved[-1] - achieved[0] > 0.3, achieved
    assert achieved[-1] > 0.9


def test_entropy_record_matches_the_objects(single_scene):
    record = single_scene.meta["spatial_entropy"]
    cell = record["cell"]
    counts = Counter(
        (math.floor(o.box.center[0] / cell), math.floor(o.box.center[1] / cell))
        for o in single_scene.objects
        if o.is_target_category
    )
    values = np.array(list(counts.values()))
    assert record["occupied_cells"] == len(counts)
    assert record["achieved"] == pytest.approx(
        normalized_entropy(values, record["support_cells"]), abs=1e-4
    )
    assert record["paper_hs"] == pytest.approx(record["entropy_nats"] / 50, abs=1e-5)


def test_normalized_entropy_bounds():
    assert normalized_entropy(np.array([10]), 20) == 0.0
    assert normalized_entropy(np.array([1] * 20), 20) == pytest.approx(1.0)
    assert normalized_entropy(np.array([5] * 4), 20) == pytest.approx(math.log(4) / math.log(20))


def test_allocate_hits_targets_within_capacity():
    caps = np.array([10, 8, 8, 6, 5, 5, 4, 3, 3, 2, 2, 1, 1, 1, 1])
    previous = -1.0
    for target in (0.0, 0.25, 0.5, 0.75, 1.0):
        counts = allocate(30, caps, target)
        assert counts.sum() == 30 and (counts <= caps).all()
        h = normalized_entropy(counts, len(caps))
        assert h >= previous - 1e-9
        previous = h
    assert normalized_entropy(allocate(30, caps, 1.0), len(caps)) > 0.95
