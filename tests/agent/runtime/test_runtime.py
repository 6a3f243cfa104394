"""The runtime: virtual-clock scheduling, speculative vs blocking idle time, re-planning on
blocked motions, the watchdog, and the same planner on the wall clock."""

import math

import numpy as np
import pytest
from tests.mocks.grid_robot import GridRobot, floor_grid, open_floor
from tests.mocks.script_planner import ScriptPlanner

from heven.agent.runtime.commands import CommandQueue, GoTo
from heven.agent.runtime.config import RuntimeConfig
from heven.agent.runtime.effects import Arrival, Arrive, Ask, Mark, Send
from heven.agent.runtime.scheduler import EventScheduler
from heven.agent.runtime.threaded import ThreadedEpisode
from heven.agent.runtime.virtual import run_virtual
from heven.agent.runtime.watchdog import Watchdog
from heven.core import Pose2D, Usage, VirtualClock, WallClock


class _Answer:
    def __init__(self, latency: float) -> None:
        self.usage = Usage(50, 5, 0, latency)


def ask(latency):
    return Ask(lambda: _Answer(latency), "score")


def robot_in_room(start=None, walls=(), clock=None):
    start = start or Pose2D(0.5, 0.5, 0.0)
    blocked = open_floor(6.0, 4.0, list(walls))
    kwargs = {"time_source": clock} if clock else {}
    return GridRobot(blocked, start, **kwargs), floor_grid(blocked)


def test_scheduler_runs_callbacks_in_time_then_schedule_order():
    clock = VirtualClock()
    scheduler = EventScheduler(clock)
    fired = []
    scheduler.at(1.0, lambda: fired.append("b"))
    scheduler.at(0.5, lambda: fired.append("a"))
    scheduler.at(1.0, lambda: fired.append("c"))
    assert scheduler.run_due() == 0
    clock.advance(0.5)
    scheduler.run_due()
    assert fired == ["a"]
    clock.advance(0.5)
    scheduler.run_due()
    assert fired == ["a", "b", "c"]


def test_a_call_of_latency_l_answers_at_t_plus_l_while_the_controller_ticks():
    robot, grid = robot_in_room()
    latency, rate = 2.4, 20.0
    planner = ScriptPlanner(robot.clock, [ask(latency)])
    record = run_virtual(robot, planner, grid)
    ((_, answered_at, answer),) = planner.log
    assert answered_at == pytest.approx(latency, abs=1e-9)
    assert answer.usage.latency_s == latency
    # The controller ticked L * rate times before the answer (and none after: STOP).
    assert record.ticks == round(latency * rate)
    assert record.calls[0].issued == 0.0 and record.calls[0].answered == latency
    assert record.end_reason == "stop"
    assert record.times["waiting_vlm"] == pytest.approx(latency)


def _drive(planner_script):
    robot, grid = robot_in_room()
    planner = ScriptPlanner(robot.clock, planner_script)
    return run_virtual(robot, planner, grid), planner


def test_speculative_moves_while_the_vlm_thinks_blocking_waits():
    coarse, fine = GoTo(np.array([4.0, 2.0]), 0.5), GoTo(np.array([5.0, 3.0]), 0.3)
    speculative, _ = _drive([Send(coarse), ask(3.0), Send(fine), Arrive()])
    blocking, _ = _drive([ask(3.0), Send(fine), Arrive()])
    assert speculative.times["waiting_vlm"] == 0.0
    assert blocking.times["waiting_vlm"] == pytest.approx(3.0)
    # Speculation reached the same goal sooner: it drove during the call.
    assert speculative.total_time < blocking.total_time - 1.0
    for record in (speculative, blocking):
        end = record.poses()[-1, :2]
        # Arrival: within the radius plus the follower's arrival tolerance (0.15 m).
        assert np.linalg.norm(end - fine.xy) <= 0.3 + 0.15 + 1e-6


def test_a_refined_target_replans_without_stopping():
    record, planner = _drive(
        [
            Send(GoTo(np.array([5.0, 0.6]), 0.3)),
            ask(2.0),
            Send(GoTo(np.array([5.0, 3.2]), 0.3)),
            Arrive(),
        ]
    )
    assert planner.log[-1][2] == Arrival(True)
    speeds = np.linalg.norm(np.diff(record.poses()[:, :2], axis=0), axis=1)
    switch = round(2.0 * 20)  # the tick at which the refined target arrived
    # The robot was moving on both sides of the switch: no halt to wait for the VLM.
    assert speeds[switch - 3 : switch + 3].min() > 0.0


def test_a_blocked_motion_marks_the_obstacle_and_replans_around_it():
    # The robot's world has a pillar that the agent's map does not know about.
    blocked_world = open_floor(6.0, 4.0, [(2.4, 0.0, 2.8, 1.4)])
    robot = GridRobot(blocked_world, Pose2D(0.5, 0.7, 0.0))
    grid = floor_grid(open_floor(6.0, 4.0))
    target = GoTo(np.array([5.0, 0.7]), 0.3)
    planner = ScriptPlanner(robot.clock, [Send(target), Arrive()])
    record = run_virtual(robot, planner, grid)
    assert planner.log[-1][2] == Arrival(True)
    assert record.replans >= 2  # the first plan, then at least one after the collision
    assert np.linalg.norm(record.poses()[-1, :2] - target.xy) <= 0.3 + 0.15 + 1e-6


def test_an_unreachable_target_is_reported():
    robot, grid = robot_in_room(walls=[(3.0, 0.0, 3.2, 4.0)])  # a wall across the room
    planner = ScriptPlanner(robot.clock, [Send(GoTo(np.array([5.0, 2.0]), 0.3)), Arrive()])
    run_virtual(robot, planner, grid)
    assert planner.log[-1][2] == Arrival(False)


def test_the_watchdog_stops_the_robot_when_the_planner_falls_silent():
    robot, grid = robot_in_room()
    config = RuntimeConfig(watchdog=Watchdog(stale_after=5.0))
    planner = ScriptPlanner(robot.clock, [Send(GoTo(np.array([5.5, 3.5]), 0.2)), ask(60.0)])
    record = run_virtual(robot, planner, grid, config)
    assert record.end_reason == "error" and "heartbeat" in record.reason
    assert record.total_time == pytest.approx(5.0, abs=0.1)


def test_a_planner_or_call_that_raises_ends_the_episode_as_an_error():
    def broken():
        raise RuntimeError("boom")

    class Raising(ScriptPlanner):
        def run(self):
            yield Mark("searching")
            raise ValueError("bug")

    robot, grid = robot_in_room()
    record = run_virtual(robot, ScriptPlanner(robot.clock, [Ask(broken, "score")]), grid)
    assert record.end_reason == "error" and "RuntimeError: boom" in record.reason
    robot, grid = robot_in_room()
    record = run_virtual(robot, Raising(robot.clock, []), grid)
    assert record.end_reason == "error" and "ValueError: bug" in record.reason


def test_queue_keeps_only_the_newest_command_and_times_silence():
    queue = CommandQueue()
    queue.put(GoTo(np.zeros(2)), 1.0)
    queue.put(GoTo(np.ones(2)), 2.0)
    assert np.allclose(queue.take().xy, 1.0) and queue.take() is None
    assert queue.silence(5.0) == 3.0


def test_the_same_planner_runs_on_the_wall_clock_at_the_control_rate():
    clock = WallClock()
    robot, grid = robot_in_room(start=Pose2D(0.5, 0.5, 0.0), clock=clock)
    planner = ScriptPlanner(clock, [Send(GoTo(np.array([1.3, 0.5]), 0.2)), ask(0.0), Arrive()])
    episode = ThreadedEpisode(robot, planner, grid)
    record = episode.run()
    assert record.end_reason == "stop"
    assert planner.log[-1][2] == Arrival(True)
    intervals = np.diff(episode.tick_starts)
    assert 1.0 / np.median(intervals) >= 19.0


def test_the_watchdog_stops_a_wall_clock_robot_when_the_planner_dies():
    class Dying(ScriptPlanner):
        def run(self):
            yield Send(GoTo(np.array([5.0, 3.0]), 0.2))
            raise RuntimeError("planner crashed")

    clock = WallClock()
    robot, grid = robot_in_room(clock=clock)
    record = ThreadedEpisode(robot, Dying(clock, []), grid).run()
    assert record.end_reason == "error" and "planner" in record.reason
    assert robot.commands[-1].linear == 0.0 and robot.commands[-1].angular == 0.0
    assert math.isfinite(record.total_time)
