"""The search planner end to end on a kinematic robot in the hand-made home (8 m x 6 m, no
walls), with the scripted VLM: finding a target, re-pruning, a missing category, a VLM that
fails, on-the-move interruption, and speculative versus blocking idle time."""

import math

import numpy as np
from tests.agent.search.conftest import HOME_SCORES, scores_for
from tests.mocks.grid_robot import GridRobot, Seen, floor_grid, open_floor
from tests.mocks.scripted_vlm import ScriptedVLM
from tests.mocks.trees import PILLARS, home_tree

from heven.agent.runtime.virtual import run_virtual
from heven.agent.search.config import SearchConfig
from heven.agent.search.planner import SearchPlanner
from heven.core import Pose2D

START = Pose2D(5.0, 3.0, math.pi)


def in_view(objects, reach=1.5, half_fov=math.pi / 4):
    """A `sees` function: the objects within `reach` m and `half_fov` of the heading."""

    def sees(pose):
        found = []
        for seen in objects:
            dx, dy = seen.xy[0] - pose.x, seen.xy[1] - pose.y
            bearing = math.atan2(dy, dx) - pose.yaw
            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
            if math.hypot(dx, dy) <= reach and abs(bearing) <= half_fov:
                found.append(seen)
        return found

    return sees


def search(objects=(), vlm=None, config=None, start=START, reach=1.5):
    # Furniture blocks the floor around each pillar's key entity (0.4 m square).
    furniture = [(x - 0.2, y - 0.2, x + 0.2, y + 0.2) for _, (x, y), _, _ in PILLARS.values()]
    blocked = open_floor(8.0, 6.0, furniture)
    robot = GridRobot(blocked, start, sees=in_view(list(objects), reach))
    grid = floor_grid(blocked)
    vlm = vlm or ScriptedVLM(scores=HOME_SCORES)
    planner = SearchPlanner(
        home_tree(), vlm, "find my wallet", grid, lambda: robot.pose, robot.clock, config
    )
    return run_virtual(robot, planner, grid), planner, vlm


def test_finds_a_target_on_a_kept_pillar_and_stops_next_to_it():
    wallet = Seen("wallet", (3.0, 1.35))  # on the desk, pillar:4
    record, planner, _ = search([wallet])
    assert record.end_reason == "stop"
    cfg = SearchConfig()  # inside the stop radius, with its tolerance and a tick's travel
    assert np.linalg.norm(record.poses()[-1, :2] - wallet.xy) <= (
        cfg.stop_radius + cfg.stop_tolerance + 0.5 / 20
    )
    assert any(d.kind == "stop" for d in planner.decisions)


def test_re_prunes_without_the_visited_pillars_when_the_sub_tree_is_exhausted():
    wallet = Seen("wallet", (3.0, 4.85))  # on the chair, pillar:3: pruned away in round 1
    first_round = ["pillar:1", "pillar:2", "pillar:4", "pillar:5", "pillar:6", "pillar:7"]
    # the rooms of round 2 list fewer objects: their texts are scored as those of round 1
    scores = HOME_SCORES | scores_for(home_tree().remove_leaves(first_round))
    record, planner, vlm = search(
        [wallet], config=SearchConfig(look_angles=(0.0,)), reach=1.0, vlm=ScriptedVLM(scores=scores)
    )
    assert record.end_reason == "stop"
    assert sorted(planner.visited) == sorted(first_round)
    # The second pruning offered only what was left: the bedroom and the kitchen, then the
    # chair alone in the bedside area.
    scored = [detail for op, detail in vlm.calls if op == "score"]
    assert ("room:b", "room:k") in scored and ("pillar:3",) in scored


def test_a_category_absent_from_the_home_ends_cleanly_without_stop():
    vlm = ScriptedVLM(category="keys", scores=HOME_SCORES)
    record, planner, _ = search(
        [Seen("wallet", (3.0, 1.35))], vlm=vlm, config=SearchConfig(look_angles=(0.0,))
    )
    assert record.end_reason == "gave_up"
    assert record.reason == "no keys found at any of the 8 places searched (2 passes)"
    assert len(set(planner.visited)) == 8


def test_a_vlm_that_fails_every_call_still_searches():
    vlm = ScriptedVLM(fail=("parse_query", "score", "verify"))
    record, planner, _ = search(
        [Seen("wallet", (3.0, 1.35))], vlm=vlm, config=SearchConfig(look_angles=(0.0,))
    )
    kinds = [d.kind for d in planner.decisions]
    assert "fallback" in kinds and planner.category == "wallet"  # from the query's words
    # Verification never confirms, so every pillar is searched and the episode ends cleanly.
    assert record.end_reason == "gave_up" and len(set(planner.visited)) == 8


def test_scores_failing_still_finds_the_target_by_verification():
    vlm = ScriptedVLM(fail=("score",))
    record, _, _ = search([Seen("wallet", (3.0, 1.35))], vlm=vlm)
    assert record.end_reason == "stop"


def test_a_sighting_confirmed_on_the_move_interrupts_the_drive():
    wallet = Seen("wallet", (4.0, 3.0))  # on the floor, on the way west
    record, planner, _ = search([wallet])
    assert record.end_reason == "stop"
    assert [d.kind for d in planner.decisions].count("sighting") == 1
    assert planner.visited == []  # it never had to verify a pillar
    cfg = SearchConfig()  # inside the stop radius, with its tolerance and a tick's travel
    assert np.linalg.norm(record.poses()[-1, :2] - wallet.xy) <= (
        cfg.stop_radius + cfg.stop_tolerance + 0.5 / 20
    )


def test_an_object_taken_for_the_target_in_one_close_view_is_judged_by_all_its_views():
    # a remote control on the floor on the way west, labelled "wallet" when it is dead ahead
    # (as on the move, and in the first close-range view), "remote_control" when it is off
    # the camera's axis (the other two close-range views)
    remote = (4.0, 3.0)

    def sees(pose):
        dx, dy = remote[0] - pose.x, remote[1] - pose.y
        bearing = (math.atan2(dy, dx) - pose.yaw + math.pi) % (2 * math.pi) - math.pi
        if math.hypot(dx, dy) > 1.5 or abs(bearing) > math.pi / 4:
            return []
        return [Seen("wallet" if abs(bearing) < 0.15 else "remote_control", remote)]

    furniture = [(x - 0.2, y - 0.2, x + 0.2, y + 0.2) for _, (x, y), _, _ in PILLARS.values()]
    blocked = open_floor(8.0, 6.0, furniture)
    robot = GridRobot(blocked, START, sees=sees)
    grid = floor_grid(blocked)
    vlm = ScriptedVLM(scores=HOME_SCORES)
    planner = SearchPlanner(
        home_tree(), vlm, "find my wallet", grid, lambda: robot.pose, robot.clock
    )
    record = run_virtual(robot, planner, grid)
    assert [d.kind for d in planner.decisions].count("sighting") == 1  # taken for a wallet
    assert ("verify", "remote_control") in vlm.calls  # close up, by its views' majority
    assert record.end_reason != "stop"


def test_two_wallets_side_by_side_are_verified_apart_and_the_right_one_found():
    brown = Seen("wallet", (3.0, 1.35), {"color": "brown"})  # on the desk, pillar:4
    black = Seen("wallet", (3.3, 1.35), {"color": "black"}, score=0.95)  # 0.3 m beside it
    vlm = ScriptedVLM(scores=HOME_SCORES, target_attributes={"color": "brown"})
    record, planner, _ = search([brown, black], vlm=vlm)
    assert record.end_reason == "stop"
    stop = next(d.text for d in planner.decisions if d.kind == "stop")
    assert "brown" in stop and "black" not in stop
    cfg = SearchConfig()
    assert np.linalg.norm(record.poses()[-1, :2] - brown.xy) <= (
        cfg.stop_radius + cfg.stop_tolerance + 0.5 / 20
    )


def test_speculative_execution_hides_the_pruning_behind_motion():
    far = Seen("wallet", (7.0, 5.35))  # on the tv stand, pillar:7
    speculative, _, _ = search([far])
    blocking, _, _ = search([far], config=SearchConfig(speculative=False))
    assert speculative.end_reason == blocking.end_reason == "stop"
    # Blocking stands still through all 7 calls before moving (1 s each). Speculation stands
    # through the query parsing and the room scoring (2 s), then drives towards the bedroom
    # while the areas and pillars are scored (it may arrive at the coarse target early).
    assert blocking.times["waiting_vlm"] >= 7.0 - 1e-6
    assert speculative.times["waiting_vlm"] <= blocking.times["waiting_vlm"] - 3.0
    moved_during_pruning = speculative.poses()[round(6.0 * 20), :2] - (START.x, START.y)
    assert np.linalg.norm(moved_during_pruning) > 1.0
    assert speculative.idle_fraction < blocking.idle_fraction


def test_the_same_search_twice_gives_the_same_episode():
    objects = [Seen("wallet", (7.0, 5.35)), Seen("wallet", (4.0, 3.4), {"color": "red"})]
    first, planner_a, _ = search(objects)
    second, planner_b, _ = search(objects)
    assert first.trajectory == second.trajectory
    assert planner_a.decisions == planner_b.decisions
    assert first.calls == second.calls
