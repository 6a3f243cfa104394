"""SST evaluation against a scene's support fields and rooms, and the `heven sst` commands."""

from pathlib import Path

import numpy as np
import pytest
from tests.conftest import box

from heven.agent.mapping.rooms import segment_rooms
from heven.agent.sst.build import build_sst
from heven.agent.sst.model import SST, Entity
from heven.bench.explore_commands import explore_command
from heven.bench.sst_commands import build_command, show_command, stats_command
from heven.bench.sst_eval import evaluate_sst
from heven.core import InputError
from heven.world.generation import generate_scene
from heven.world.importers import import_procthor
from heven.world.navigation import NavGrid
from heven.world.scene import save_scene


class JoinVLM:
    def caption(self, children):
        from heven.core import Caption

        return Caption("; ".join(children))


def perfect_entities(scene, relabel=None):
    """One entity per scene element, with its true box and category (perfect perception);
    `relabel` maps element ids to wrong labels."""
    relabel = relabel or {}
    elements = [*scene.furniture, *scene.objects]
    return [
        Entity(
            id=f"object:{n}",
            label=relabel.get(e.id, e.category),
            attributes=dict(getattr(e, "attributes", {})),
            box=e.box.to_box(),
            embedding=np.eye(4, dtype=np.float32)[n % 4],
            confidence=1.0,
            n_views=3,
        )
        for n, e in enumerate(elements, start=1)
    ]


def agent_maps(scene):
    """A floor grid and rooms as the agent's map gives them: rooms segmented on the floor plan
    (furniture left out, walls thin)."""
    plan = NavGrid.from_scene(scene.model_copy(update={"furniture": []}), robot_radius=0.1)
    return NavGrid.from_scene(scene), segment_rooms(plan.free, plan.origin, plan.resolution)


def test_perfect_perception_recovers_every_support_relation(two_rooms):
    grid, rooms = agent_maps(two_rooms)
    sst = build_sst(perfect_entities(two_rooms), grid, rooms, JoinVLM())
    result = evaluate_sst(two_rooms, sst)
    support = result["support"]
    assert (support["relations_truth"], support["relations_predicted"]) == (3, 3)
    assert support["precision"] == support["recall"] == support["recall_all"] == 1.0
    assert result["pillar_purity"] == 1.0 and result["pillar_members_judged"] == 3
    assert result["room_accuracy"] == result["area_accuracy"] == 1.0
    assert result["levels"] == 3 and result["keyless_pillars"] == 0


def test_a_mislabelled_supporter_costs_precision_and_recall(two_rooms):
    grid, rooms = agent_maps(two_rooms)
    entities = perfect_entities(two_rooms, relabel={"table": "desk"})
    result = evaluate_sst(two_rooms, build_sst(entities, grid, rooms, JoinVLM()))
    support = result["support"]
    # the wallet and the cup are on an entity that matched nothing: wrong; the shelf's right
    assert support["precision"] == pytest.approx(1 / 3)
    assert support["relations_detected"] == 1 and support["recall"] == 1.0  # table unmatched
    assert support["recall_all"] == pytest.approx(1 / 3)


def test_sst_commands_stats_show_and_bad_input(two_rooms, tmp_path):
    grid, rooms = agent_maps(two_rooms)
    path = tmp_path / "two.sst"
    build_sst(perfect_entities(two_rooms), grid, rooms, JoinVLM()).save(path)
    stats = stats_command(path)
    assert {k: stats[k] for k in ("rooms", "areas", "pillars", "members", "depth")} == {
        "rooms": 2,
        "areas": 2,
        "pillars": 2,
        "members": 3,
        "depth": 3,
    }
    assert stats["size_mb"] == pytest.approx(stats["file_mb"])
    text = show_command(path)["text"]
    assert "pillar:1 (2.0, 1.5) dining table: brown leather wallet with a zip, cup" in text
    with pytest.raises(InputError, match="exactly one of"):
        build_command(tmp_path / "x.sst")
    with pytest.raises(InputError, match="needs the exploration folder"):
        show_command(path, png=tmp_path / "x.png")


@pytest.mark.slow
def test_sst_of_a_generated_home_end_to_end(tmp_path):
    scene = generate_scene("multi-room", 0, index=0)
    scene_path, folder, sst_path = tmp_path / "home.json", tmp_path / "explored", tmp_path / "h.sst"
    save_scene(scene, scene_path)
    explored = explore_command(scene_path, folder, seed=0)
    built = build_command(sst_path, explore_dir=folder, png=tmp_path / "h.png")
    assert built["depth"] == 3 and built["rooms"] == explored["rooms"]
    assert (tmp_path / "h.png").read_bytes()[:4] == b"\x89PNG"
    assert stats_command(sst_path)["pillars"] == built["pillars"]
    assert "pillar:" in show_command(sst_path)["text"]
    scores = evaluate_sst(scene.memory_construction_view(), SST.load(sst_path))
    assert scores["levels"] == 3 and scores["keyless_pillars"] == 0
    assert scores["support"]["precision"] >= 0.9 and scores["support"]["recall"] >= 0.9
    assert scores["room_accuracy"] >= 0.9
    assert built["size_mb"] < 1.0


def test_imported_procthor_house_support_comes_from_the_house_file():
    house = Path(__file__).parents[1] / "data" / "procthor_house.json"
    ((scene, _),) = list(import_procthor(house))
    grid, rooms = agent_maps(scene)
    result = evaluate_sst(scene, build_sst(perfect_entities(scene), grid, rooms, JoinVLM()))
    # 15 relations in the house file: on tables, a sofa, a TV stand, a bed; in a shelving unit
    # and a dresser's drawers; the floor plant has none and gets none
    support = result["support"]
    assert support["relations_truth"] == support["relations_predicted"] == 15
    assert support["precision"] == support["recall"] == 1.0
    assert result["pillar_purity"] == 1.0


def _kitchen(make_room):
    """A counter slab (top 0.92 m) on a cabinet (0-0.9 m), as AI2-THOR kitchens build them: a
    mug on the counter, a pen (1 cm thick) on it, a plate inside the cabinet."""
    on_counter = {"furniture": "counter", "relation": "on", "surface": "top"}
    return make_room(
        furniture=[
            {
                "id": "cabinet",
                "category": "cabinet",
                "box": box((3.0, 0.4, 0.45), (1.2, 0.6, 0.9)),
                "container": "cabinet",
                "surfaces": [{"name": "level_1", "z": 0.1, "relation": "in"}],
            },
            {
                "id": "counter",
                "category": "counter",
                "box": box((3.0, 0.4, 0.91), (1.2, 0.6, 0.02)),
                "surfaces": [{"name": "top", "z": 0.92}],
            },
        ],
        objects=[
            {
                "id": "mug",
                "category": "mug",
                "box": box((2.8, 0.4, 0.97), (0.1, 0.1, 0.1)),
                "support": on_counter,
            },
            {
                "id": "pen",
                "category": "pen",
                "box": box((3.3, 0.4, 0.925), (0.15, 0.01, 0.01)),
                "support": on_counter,
            },
            {
                "id": "plate",
                "category": "plate",
                "box": box((3.0, 0.4, 0.11), (0.2, 0.2, 0.02)),
                "support": {"furniture": "cabinet", "relation": "in", "surface": "level_1"},
            },
        ],
    )


def test_furniture_on_furniture_the_object_is_judged_on_the_furniture_under_it(make_room):
    scene = _kitchen(make_room)
    grid, rooms = agent_maps(scene)
    seen = [e for e in perfect_entities(scene) if e.label not in ("pen", "plate")]  # missed
    sst = build_sst(seen, grid, rooms, JoinVLM())
    # the SST's chain: mug -> counter -> cabinet; the pillar is keyed by the cabinet
    (pillar,) = sst.of_kind("pillar")
    assert pillar.key.label == "cabinet"
    assert sorted(m.label for m in pillar.members) == ["counter", "mug"]
    result = evaluate_sst(scene, sst)
    support = result["support"]
    # judged on the counter (the first furniture down the chain), not the bottommost cabinet
    assert (support["relations_predicted"], support["correct"]) == (1, 1)
    assert support["precision"] == support["recall"] == 1.0 and support["wrong"] == []
    assert support["recall_all"] == pytest.approx(1 / 3)
    assert support["missed"] == {
        "object_undetected": 2,
        "object_undetected_in": 1,  # the plate in the cabinet
        "object_undetected_thin": 1,  # the pen
        "furniture_undetected": 0,
        "wrong_supporter": 0,
    }
    assert result["pillar_purity"] == 1.0  # the mug is on the pillar's furniture (its counter)


def test_an_object_on_a_mislabelled_counter_is_judged_on_the_cabinet_under_it(make_room):
    scene = _kitchen(make_room)
    grid, rooms = agent_maps(scene)
    seen = perfect_entities(scene, relabel={"counter": "desk"})
    seen = [e for e in seen if e.label in ("cabinet", "desk", "mug")]
    support = evaluate_sst(scene, build_sst(seen, grid, rooms, JoinVLM()))["support"]
    # the chain mug -> "desk" (matches nothing) -> cabinet: the first furniture is the cabinet
    assert (support["relations_predicted"], support["correct"]) == (1, 0)
    assert support["relations_detected"] == 0  # the counter was not found
    assert support["missed"]["furniture_undetected"] == 1 and support["recall_all"] == 0.0
    assert support["wrong"] == [{"object": "mug", "truth": "counter", "sst": "cabinet"}]
