import itertools
import math

import numpy as np
import pytest

from heven.bench.metrics import (
    EpisodeResult,
    MetricsConfig,
    SearchTime,
    aggregate,
    score_episode,
    success_weighted_path_length,
    trajectory_steps,
)
from heven.core import InputError
from heven.world.navigation import NavGrid
from heven.world.scene import BoxSpec, SmallObject

RES = 0.05
# a 10 m x 10 m open floor: geodesic distances are straight-line distances
OPEN_FLOOR = NavGrid(np.ones((200, 200), bool), origin=(0.0, 0.0), resolution=RES)


def wallet(object_id, x, y):
    return SmallObject(
        id=object_id,
        category="wallet",
        box=BoxSpec(center=[x, y, 0.4], size=[0.11, 0.09, 0.03]),
    )


TARGET = wallet("target", 5.0, 5.0)
DISTRACTORS = [wallet("other", 2.0, 5.0)]


def drive(*waypoints, spacing=0.05):
    """Poses every `spacing` metres along straight legs between (x, y, yaw) waypoints; each
    waypoint's yaw is reached by turning in place before its leg."""
    poses = [waypoints[0]]
    for (x0, y0, _), (x1, y1, yaw) in itertools.pairwise(waypoints):
        poses.append((x0, y0, yaw))
        n = max(1, round(math.hypot(x1 - x0, y1 - y0) / spacing))
        poses.extend((x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n, yaw) for k in range(1, n + 1))
    return np.array(poses)


def score(trajectory, end_reason="stop", **kwargs):
    return score_episode(OPEN_FLOOR, TARGET, DISTRACTORS, trajectory, end_reason, **kwargs)


def test_an_optimal_straight_run_scores_spl_one():
    result = score(drive((8, 5, math.pi), (6, 5, math.pi)))
    assert result.success and not result.category_error and result.end_reason == "stop"
    assert result.path_length == pytest.approx(2.0)
    assert result.shortest_path == pytest.approx(2.0, abs=RES)  # FMM to the 1 m region
    assert result.spl == pytest.approx(1.0, abs=0.03)
    assert result.d2g == 0.0
    assert result.steps == pytest.approx(2.0 / 0.25)


def test_a_detour_is_penalised_by_its_length_and_costs_its_turns():
    heading = math.atan2(-3.0, -2.0)
    trajectory = drive((8, 5, 0.0), (8, 8, math.pi / 2), (6, 5, heading))
    result = score(trajectory, shortest_path=2.0)
    travelled = 3.0 + math.hypot(2.0, 3.0)
    assert result.success
    assert result.path_length == pytest.approx(travelled)
    assert result.spl == pytest.approx(2.0 / travelled)
    turns = math.pi / 2 + abs(heading - math.pi / 2 + 2 * math.pi)  # 90 deg, then 146.3 deg
    assert result.steps == pytest.approx(travelled / 0.25 + turns / math.radians(30))


def test_a_start_inside_the_region_that_stops_at_once_scores_one():
    result = score(np.array([[5.5, 5.0, 0.0]]))
    assert result.success and result.shortest_path == 0.0 and result.path_length == 0.0
    assert result.spl == 1.0 and result.steps == 0.0 and result.d2g == 0.0


def test_a_start_inside_the_region_that_wanders_scores_zero_spl():
    result = score(drive((5.5, 5.0, 0.0), (5.5, 5.8, math.pi / 2)))
    assert result.success and result.shortest_path == 0.0
    assert result.spl == 0.0  # l / max(p, l) = 0 / 0.8


def test_a_stop_short_of_the_target_fails_with_its_distance_to_goal():
    result = score(drive((9, 5, math.pi), (8, 5, math.pi)))
    assert not result.success and not result.category_error
    assert result.spl == 0.0
    assert result.d2g == pytest.approx(2.0, abs=RES)


def test_a_stop_at_a_wrong_instance_is_a_category_error():
    result = score(drive((5, 8, -math.pi / 2), (2.3, 5.0, math.pi)))
    assert not result.success and result.category_error
    assert result.d2g == pytest.approx(5.0 - 2.3 - 1.0, abs=RES)


def test_a_stop_near_both_instances_is_a_success_not_a_category_error():
    near_both = [wallet("twin", 5.8, 5.0)]
    trajectory = drive((8, 5, math.pi), (5.9, 5, math.pi))
    result = score_episode(OPEN_FLOOR, TARGET, near_both, trajectory, "stop")
    assert result.success and not result.category_error


def test_ending_without_stop_never_succeeds_nor_errs():
    result = score(drive((5, 8, -math.pi / 2), (2.3, 5.0, math.pi)), end_reason="gave_up")
    assert not result.success and not result.category_error and result.end_reason == "gave_up"
    result = score(drive((8, 5, math.pi), (6, 5, math.pi)), end_reason="error")
    assert not result.success and result.d2g == 0.0  # ended in the region, without STOP


def test_a_trajectory_past_the_step_limit_is_cut_there_and_fails():
    # 8 m straight (32 steps) under a 20-step limit: cut after 5 m, at (3, 5)
    trajectory = drive((8, 5, math.pi), (0, 5, math.pi), spacing=0.25)
    result = score(trajectory, config=MetricsConfig(step_limit=20))
    assert result.end_reason == "step_limit" and not result.success
    assert result.steps == pytest.approx(20.0)
    assert result.path_length == pytest.approx(5.0)
    assert result.d2g == pytest.approx(1.0, abs=RES)  # from (3, 5) to the region's edge at 4


def test_spinning_in_place_counts_thirty_degrees_a_step_up_to_the_limit():
    yaws = np.arange(600) * math.radians(30)
    spin = np.column_stack([np.full(600, 5.2), np.full(600, 5.0), yaws])
    result = score(spin)
    assert result.steps == pytest.approx(500.0)
    assert result.end_reason == "step_limit" and not result.success


def test_steps_wrap_headings_and_count_arcs_once():
    # a 0.25 m arc turning 30 degrees is one step; 3.0 -> -3.0 rad is a 0.28 rad turn
    arc = np.array([[0, 0, 0], [0.25, 0, math.radians(30)], [0.25, 0, 3.0], [0.25, 0, -3.0]])
    steps = trajectory_steps(arc)
    assert steps[1] == pytest.approx(1.0)
    assert steps[3] - steps[2] == pytest.approx((2 * math.pi - 6.0) / math.radians(30))


def test_spl_guards():
    assert success_weighted_path_length(True, 0.0, 0.0) == 1.0
    assert success_weighted_path_length(False, 3.0, 3.0) == 0.0
    assert success_weighted_path_length(True, 4.0, 2.0) == 1.0  # p < l: capped at one
    assert success_weighted_path_length(True, math.inf, 2.0) == 0.0


def test_bad_inputs_raise_input_errors():
    with pytest.raises(InputError, match="end reason"):
        score(np.array([[5, 5, 0]]), end_reason="crashed")
    with pytest.raises(InputError, match="trajectory"):
        score(np.array([5, 5, 0]))


def result(category, size, success, spl=0.0, d2g=1.0, ce=False, steps=100.0, total=10.0):
    return EpisodeResult(
        episode_id="e",
        category=category,
        size_class=size,
        end_reason="stop",
        success=success,
        category_error=ce,
        spl=spl,
        d2g=d2g,
        steps=steps,
        path_length=5.0,
        shortest_path=4.0,
        search_time=SearchTime(total=total, moving=total / 2),
    )


def test_aggregate_means_overall_and_by_size():
    results = [
        result("laptop", "large", True, spl=0.8, d2g=0.0, steps=40, total=20),
        result("keys", "small", False, d2g=3.0, ce=True, steps=500, total=100),
        result("keys", "small", False, d2g=math.inf, steps=300, total=60),
        result("watch", "small", True, spl=0.5, d2g=0.0, steps=60, total=40),
    ]
    summary = aggregate(results)
    overall, small = summary["overall"], summary["by_size"]["small"]
    assert overall["episodes"] == 4
    assert overall["sr_pct"] == pytest.approx(50.0)
    assert overall["spl"] == pytest.approx((0.8 + 0.5) / 4)
    assert overall["ce_pct"] == pytest.approx(25.0)
    assert overall["d2g"] == pytest.approx(1.0) and overall["d2g_unreachable"] == 1
    assert overall["steps"] == pytest.approx(225.0)
    assert overall["search_time"] == pytest.approx(55.0)
    assert overall["time_moving"] == pytest.approx(27.5)
    assert small["episodes"] == 3 and small["sr_pct"] == pytest.approx(100 / 3)
    assert summary["by_size"]["medium"] == {"episodes": 0}
