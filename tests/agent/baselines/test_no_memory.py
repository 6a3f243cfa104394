"""The no-memory baseline in the box world: it maps the home as it goes, explores by frontiers,
finds a target it cannot see from its start, and gives up (saying why) when the category is
absent; it never reads the world."""

import math
import subprocess
import sys
from dataclasses import dataclass, field, replace

import numpy as np
import pytest
from tests.mocks.box_world import Box, BoxRobot, camera_pose, render_depth, walls_around
from tests.mocks.grid_robot import GridRobot, floor_grid, open_floor
from tests.mocks.scripted_vlm import ScriptedVLM

from heven.agent.baselines import NoMemoryPlanner
from heven.agent.runtime import PlanResult, Remap, run_virtual
from heven.core import Detection, Observation, Pose2D, wrap_angle

# two rooms, 4 x 3 m and 5 x 3 m, joined by a 1 m door in the wall at x = 4; a table in the
# west room, a tall shelf in the east room
TWO_ROOMS = [
    *walls_around(0.0, 0.0, 9.0, 3.0),
    Box((3.95, 0.0, 0.0), (4.05, 1.0, 2.5)),
    Box((3.95, 2.0, 0.0), (4.05, 3.0, 2.5)),
    Box((1.4, 1.1, 0.0), (2.6, 1.9, 0.75)),
    Box((8.5, 0.9, 0.0), (8.9, 2.1, 1.8)),
]
START = Pose2D(1.0, 0.6, 0.0)


@dataclass(frozen=True)
class Thing:
    label: str
    box: Box
    attributes: dict = field(default_factory=dict)


# on the east room's floor by its south wall, hidden by the door's wall from the west room
WALLET = Thing("wallet", Box((6.4, 0.3, 0.0), (6.6, 0.45, 0.05)), {"color": "brown"})
MUG = Thing("mug", Box((1.8, 1.4, 0.75), (1.9, 1.5, 0.85)))  # on the table


@dataclass
class SeeingRobot(BoxRobot):
    """A box-world robot whose detector labels every visible pixel of the `things`."""

    things: list[Thing] = field(default_factory=list)
    read_within: float = float("inf")  # m: attributes are read only this close

    def __post_init__(self) -> None:
        super().__post_init__()
        self.boxes = [*self.boxes, *(t.box for t in self.things)]

    def observe(self) -> Observation:
        observation = super().observe()
        frame = observation.frame
        detections = []
        for thing in self.things:
            transform, intrinsics = frame.world_from_camera, frame.intrinsics
            mask = pixels_of(thing, self.boxes, transform, intrinsics, self.max_depth)
            if mask.any():
                near = np.linalg.norm(observation.pose.xy - _centre(thing)) <= self.read_within
                attributes = dict(thing.attributes) if near else {}
                detections.append(Detection(thing.label, 0.9, mask, attributes))
        return Observation(observation.time, observation.pose, frame, tuple(detections))


def _centre(thing: Thing) -> np.ndarray:
    return (np.array(thing.box.lo[:2]) + np.array(thing.box.hi[:2])) / 2.0


def pixels_of(thing: Thing, boxes: list[Box], transform, intrinsics, max_depth) -> np.ndarray:
    """(H, W) bool: the pixels where the nearest surface is the thing's box."""
    every = render_depth(boxes, transform, intrinsics, max_depth)
    own = render_depth([thing.box], transform, intrinsics, max_depth)
    floor = render_depth([], transform, intrinsics, max_depth)
    box = np.isfinite(own) & ~(np.abs(own - floor) < 1e-6)  # not the floor behind it
    return box & (np.abs(own - every) < 1e-6)


def visible_from(robot: SeeingRobot, thing: Thing, pose: Pose2D) -> bool:
    """Whether any pixel of `thing` is in view at `pose`, at any of 24 headings."""
    for k in range(24):
        at = Pose2D(pose.x, pose.y, 2 * math.pi * k / 24)
        transform = camera_pose(at, robot.camera_height, robot.camera_forward, robot.camera_tilt)
        if pixels_of(thing, robot.boxes, transform, robot.intrinsics, robot.max_depth).any():
            return True
    return False


def search(things, vlm, query="find my brown wallet", read_within=float("inf")):
    robot = SeeingRobot(TWO_ROOMS, START, things=things, read_within=read_within)
    planner = NoMemoryPlanner(vlm, query, lambda: robot.pose, robot.clock)
    record = run_virtual(robot, planner, planner.grid)
    return robot, planner, record


def test_it_explores_to_find_a_target_it_cannot_see_from_the_start():
    vlm = ScriptedVLM(category="wallet", targets=("wallet",))
    robot, planner, record = search([WALLET, MUG], vlm)
    assert not visible_from(robot, WALLET, START)  # it had to explore to see it
    assert record.end_reason == "stop", record.reason
    centre = np.array([6.5, 0.375])
    assert np.linalg.norm(robot.pose.xy - centre) <= 1.0  # inside the success radius
    assert robot.pose.x > 4.05  # through the door, in the east room
    kinds = [d.kind for d in planner.decisions]
    assert kinds[0] == "parse" and "sighting" in kinds and kinds[-1] == "stop"
    # only the target category went to the VLM, never the mug it also saw
    verified = [detail for op, detail in vlm.calls if op == "verify"]
    assert verified and set(verified) == {"wallet"}
    assert record.steps < 500


def test_with_the_category_absent_it_explores_both_rooms_and_gives_up_saying_why():
    vlm = ScriptedVLM(category="keys", targets=("keys",))
    _, planner, record = search([WALLET, MUG], vlm, "where are my keys")
    assert record.end_reason == "gave_up"
    assert "no reachable frontier left" in record.reason and "keys" in record.reason
    assert [op for op, _ in vlm.calls] == ["parse_query"]  # nothing worth verifying
    # it mapped both rooms from its own frames: known floor on both sides of the door
    grid = planner.planning_grid()
    assert grid.is_free(np.array([2.0, 2.5])) and grid.is_free(np.array([7.0, 1.5]))
    assert np.array(record.trajectory)[:, 1].max() > 4.5
    assert record.steps < 500


class RedWalletVLM(ScriptedVLM):
    """A wallet is plausible while its colour is unread, and the one asked for only if red."""

    def verify(self, query, view):
        answer = super().verify(query, view)
        if view.attributes.get("color", "red") != "red":
            return replace(answer, is_target=False, confidence=0.1)
        return answer


def test_a_candidate_rejected_at_close_range_does_not_stop_the_search():
    # the colour is read only within 1.5 m: from afar the brown wallet is plausible, close up
    # it is rejected, and the robot explores on and ends without STOP
    vlm = RedWalletVLM(category="wallet", targets=("wallet",))
    _, planner, record = search([WALLET], vlm, "find my red wallet", read_within=1.5)
    assert record.end_reason == "gave_up", record.reason
    texts = [d.text for d in planner.decisions if d.kind == "verify"]
    assert any("wallet (brown) is not the one asked for" in t for t in texts)
    kinds = [d.kind for d in planner.decisions]
    assert kinds.index("sighting") < kinds.index("verify") and "stop" not in kinds


def test_the_baseline_never_imports_the_world():
    code = (
        "import sys, heven.agent.baselines.no_memory; "
        "print(sorted(m for m in sys.modules if m.startswith(('heven.world', 'heven.bench'))))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_after_an_unreachable_drive_it_turns_round_and_drives_away():
    blocked = open_floor(6.0, 4.0)
    robot = GridRobot(blocked, Pose2D(3.0, 2.0, 0.0))
    planner = NoMemoryPlanner(ScriptedVLM(), "find my wallet", lambda: robot.pose, robot.clock)

    class BackOffOnly:
        def run(self):
            yield Remap(floor_grid(blocked))
            yield from planner._back_off()
            return PlanResult("gave_up", "backed off")

        watch, interrupts = planner.watch, planner.interrupts

    record = run_virtual(robot, BackOffOnly(), planner.grid)
    assert record.end_reason == "gave_up"
    # towards the point `backoff` m behind, arriving within the controller's approach slack
    assert 0.1 <= 3.0 - robot.pose.x <= planner.config.backoff
    assert robot.pose.y == pytest.approx(2.0, abs=0.05)
    assert abs(wrap_angle(robot.pose.yaw - math.pi)) < 0.3  # it faces away now
