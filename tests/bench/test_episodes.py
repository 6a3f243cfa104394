import json
import math

import numpy as np
import pytest

from heven.bench.episodes import (
    QUERY_TEMPLATES,
    EpisodeConfig,
    describe,
    distinguishing_keys,
    generate_episodes,
    load_episodes,
    save_episodes,
    target_and_distractors,
)
from heven.core import InputError, SceneFormatError
from heven.world.navigation import NavGrid
from heven.world.scene import BoxSpec, SmallObject, parse_scene


def wallet(object_id, **attributes):
    box = BoxSpec(center=[1, 1, 0.015], size=[0.11, 0.09, 0.03])
    return SmallObject(id=object_id, category="wallet", attributes=attributes, box=box)


def renamed(data, scene_id):
    return parse_scene({**data, "id": scene_id})


def test_description_follows_english_word_order():
    obj = wallet("w", detail="with a zip", material="leather", color="brown", pattern="striped")
    assert describe(obj, ["detail", "material", "color", "pattern"]) == (
        "striped brown leather wallet with a zip"
    )
    assert describe(obj, ["material"]) == "leather wallet"
    assert describe(obj, []) == "wallet"


def test_distinguishing_keys_are_the_subsets_no_other_instance_matches():
    target = wallet("t", color="brown", material="leather", detail="with a zip")
    others = [
        wallet("a", color="brown", material="canvas", detail="with a zip"),
        wallet("b", color="black", material="leather", detail="with a zip"),
    ]
    found = distinguishing_keys(target, others)
    assert ("color",) not in found and ("material",) not in found and ("detail",) not in found
    assert ("color", "material") in found
    assert ("detail", "material") not in found  # "a" differs, but "b" matches both
    assert distinguishing_keys(target, [wallet("twin", **target.attributes)]) == []
    alone = distinguishing_keys(target, [])
    assert alone[0] == () and len(alone) == 2**3  # no other instance: any subset will do


def test_episodes_start_on_free_floor_outside_the_region_with_their_geodesic(two_rooms):
    config = EpisodeConfig()
    episodes = generate_episodes([two_rooms], per_scene=12, seed=3)
    assert len(episodes) == 12 and episodes.skipped == []
    grid = NavGrid.from_scene(two_rooms)
    for episode in episodes:
        target = two_rooms.object_by_id(episode.target_id)
        start = np.array(episode.start[:2])
        region = grid.success_region(np.array(target.box.center[:2]), config.success_radius)
        assert grid.is_free(start)
        assert math.dist(start, target.box.center[:2]) > config.success_radius
        assert episode.shortest_path >= config.min_shortest_path
        assert episode.shortest_path == pytest.approx(
            grid.geodesic_distance(start, region), abs=1e-9
        )
        assert episode.size_class == "medium" and episode.category == "wallet"
        assert -math.pi <= episode.start[2] <= math.pi
    assert {e.target_id for e in episodes} == {"wallet-brown", "wallet-black"}
    assert len({e.id for e in episodes}) == 12


def test_queries_name_the_category_and_single_the_target_out(two_rooms):
    episodes = generate_episodes([two_rooms], per_scene=40, seed=1)
    phrasings = set()
    for episode in episodes:
        target, others = target_and_distractors(two_rooms, episode)
        assert "wallet" in episode.query
        said = {k: v for k, v in target.attributes.items() if v in episode.query}
        assert said, episode.query  # the two wallets differ in every attribute
        for other in others:
            assert any(other.attributes.get(k) != v for k, v in said.items())
        phrasings.update(t for t in QUERY_TEMPLATES if t.split("{")[0] in episode.query)
    assert len(phrasings) >= 4


def test_generation_is_deterministic_and_independent_of_scene_order(two_rooms_data):
    a, b = renamed(two_rooms_data, "home-a"), renamed(two_rooms_data, "home-b")
    first = generate_episodes([a, b], per_scene=5, seed=7).episodes
    assert first == generate_episodes([a, b], per_scene=5, seed=7).episodes
    swapped = generate_episodes([b, a], per_scene=5, seed=7).episodes
    assert sorted(first, key=lambda e: e.id) == sorted(swapped, key=lambda e: e.id)
    assert first != generate_episodes([a, b], per_scene=5, seed=8).episodes


def test_unusable_targets_are_skipped_and_counted(two_rooms_data):
    two_rooms_data["furniture"].append(
        {
            "id": "bed",
            "category": "bed",
            "room": "living",
            "box": {"center": [6.0, 1.5, 0.25], "size": [2.4, 1.6, 0.5]},
            "surfaces": [{"name": "top", "z": 0.5}],
        }
    )
    lost_in_bed = {
        "id": "watch-in-bed",
        "category": "watch",
        "attributes": {"color": "gold"},
        "box": {"center": [6.0, 1.5, 0.51], "size": [0.04, 0.04, 0.02]},
        "support": {"furniture": "bed", "surface": "top"},
    }
    twin = {**two_rooms_data["objects"][0], "id": "wallet-twin"}
    twin["box"] = {"center": [2.3, 1.7, 0.765], "size": [0.11, 0.09, 0.03]}
    two_rooms_data["objects"] += [lost_in_bed, twin]
    episodes = generate_episodes([parse_scene(two_rooms_data)], per_scene=4, seed=0)
    reasons = {s.object_id: s.reason for s in episodes.skipped}
    assert reasons.keys() == {"watch-in-bed", "wallet-brown", "wallet-twin"}
    assert "no free floor within" in reasons["watch-in-bed"]
    assert "match another instance" in reasons["wallet-twin"]
    assert {e.target_id for e in episodes} == {"wallet-black"}


def test_bad_generation_arguments_raise_input_errors(two_rooms):
    with pytest.raises(InputError, match="per scene"):
        generate_episodes([two_rooms], per_scene=0, seed=0)
    with pytest.raises(InputError, match="seed"):
        generate_episodes([two_rooms], per_scene=1, seed=-1)


def test_a_missing_target_is_an_input_error(two_rooms):
    episode = generate_episodes([two_rooms], per_scene=1, seed=0).episodes[0]
    with pytest.raises(InputError, match="no object"):
        target_and_distractors(two_rooms.without_categories({"wallet"}), episode)


def test_episode_files_round_trip(two_rooms, tmp_path):
    episodes = generate_episodes([two_rooms], per_scene=3, seed=0)
    path = tmp_path / "episodes.jsonl"
    save_episodes(episodes, path)
    lines = path.read_text().splitlines()
    assert json.loads(lines[0]) == {"format": "heven-episodes", "version": 1}
    assert len(lines) == 4
    assert load_episodes(path) == episodes.episodes
    assert [p.name for p in tmp_path.iterdir()] == ["episodes.jsonl"]  # no temporary left


@pytest.mark.parametrize(
    ("edit", "where"),
    [
        (lambda lines: lines.__setitem__(2, "{not json"), "line 3"),
        (lambda lines: lines.__setitem__(1, lines[1].replace('"start"', '"begin"')), "line 2"),
        (lambda lines: lines.__setitem__(1, lines[1].replace('"wallet"', '"spoon"')), "category"),
        (
            lambda lines: lines.__setitem__(0, '{"format": "heven-episodes", "version": 9}'),
            "version",
        ),
        (lambda lines: lines.__setitem__(0, '{"format": "heven-scene", "version": 1}'), "format"),
    ],
)
def test_bad_episode_files_name_line_and_field(two_rooms, tmp_path, edit, where):
    path = tmp_path / "episodes.jsonl"
    save_episodes(generate_episodes([two_rooms], per_scene=2, seed=0), path)
    lines = path.read_text().splitlines()
    edit(lines)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(SceneFormatError, match=where):
        load_episodes(path)


def test_missing_episode_file_is_a_format_error(tmp_path):
    with pytest.raises(SceneFormatError, match="file"):
        load_episodes(tmp_path / "absent.jsonl")


def test_episodes_of_a_generated_home_single_out_one_of_five_instances():
    from heven.world.generation import generate_scene

    scene = generate_scene("multi-room", 0)
    episodes = generate_episodes([scene], per_scene=30, seed=0)
    assert len(episodes) == 30
    assert len(episodes.skipped) < 10  # a few lie in the middle of beds and sofas
    for episode in episodes:
        target, others = target_and_distractors(scene, episode)
        assert len(others) == 4
        said = {k: v for k, v in target.attributes.items() if v in episode.query}
        assert all(any(o.attributes.get(k) != v for k, v in said.items()) for o in others)


def test_starts_are_drawn_again_where_a_free_cell_grazes_furniture_in_the_simulator():
    from scipy import ndimage

    from heven.bench.episodes import _draw_start
    from heven.core import HevenError, Pose2D
    from heven.world.generation import generate_scene
    from heven.world.robot import SimRobot

    scene = generate_scene("multi-room", 0)
    grid, body = NavGrid.from_scene(scene), SimRobot(scene)
    edge = np.argwhere(grid.free & ~ndimage.binary_erosion(grid.free))
    grazing = [c for c in edge if not body.is_free(Pose2D(*grid.to_world(c), 0.0))]
    assert grazing  # the grid's half-cell slack lets a few edge cells touch furniture
    inner = np.argwhere(ndimage.binary_erosion(grid.free, iterations=6))[:1]
    starts = np.array([*grazing, inner[0]])
    cell, pose = _draw_start(body, grid, starts, np.random.default_rng(0))
    assert (cell == inner[0]).all() and body.is_free(pose)
    with pytest.raises(HevenError, match="collision-free"):
        _draw_start(body, grid, np.array(grazing[:1]), np.random.default_rng(0))
