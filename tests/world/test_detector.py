"""The simulated detector: recall against pixel count, masks, labels, attributes, no identity."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from sim_scenes import resting, table, walled_room

from heven.core import Detection, Frame, InputError, Pose2D
from heven.world.detector import CONFUSIONS, DetectorConfig, SimulatedDetector
from heven.world.mjcf import build_world_model
from heven.world.robot import SimRobot
from heven.world.scene import parse_scene
from heven.world.sensor import CameraConfig, InstanceImage

SHAPE = (96, 128)
WATCH_SIZE = (0.0786, 0.0488, 0.0367)  # the catalogue's watch, metres


def wallet_scene():
    """A walled room with a table and a brown wallet on it (ids unlike any category)."""
    wallet = resting("item-7", (2.0, 1.5), (0.11, 0.09, 0.03), "furn-3", 0.75)
    wallet |= {
        "category": "wallet",
        "attributes": {"color": "brown", "material": "leather", "detail": "with a zip"},
    }
    return walled_room(
        4.0, 3.0, furniture=[table("furn-3", (2.0, 1.5), (1.0, 0.8, 0.75))], objects=[wallet]
    )


@pytest.fixture(scope="module")
def scene():
    return wallet_scene()


@pytest.fixture(scope="module")
def world(scene):
    return build_world_model(scene)


def synthetic(world, kind: str, element_id: str, pixels: int, depth_m: float = 1.0):
    """A frame of constant depth whose instance image shows `pixels` pixels of one element."""
    ids = np.zeros(SHAPE, np.int32)
    ids.flat[:pixels] = world.instance_id(kind, element_id)
    depth = np.full(SHAPE, depth_m, np.float32)
    frame = Frame(0.0, depth, CameraConfig().intrinsics, np.eye(4))
    return frame, InstanceImage(ids, world)


def detection_rate(detector, frame, instances, trials: int) -> float:
    return sum(bool(detector.detect(frame, instances)) for _ in range(trials)) / trials


def test_recall_rises_with_pixel_count_and_matches_the_logistic(scene, world):
    config = DetectorConfig(seed=11)
    detector = SimulatedDetector(scene, config)
    trials = 600
    rates = []
    for pixels in (1, 2, 4, 8, 16, 64, 512):
        frame, instances = synthetic(world, "object", "item-7", pixels)
        rate = detection_rate(detector, frame, instances, trials)
        expected = config.max_recall / (
            1 + (config.recall_half_pixels / pixels) ** config.recall_slope
        )
        sigma = math.sqrt(expected * (1 - expected) / trials)
        assert abs(rate - expected) <= 4 * sigma + 1e-9, (pixels, rate, expected)
        rates.append(rate)
    assert rates == sorted(rates)
    assert rates[0] < 0.1 and rates[-1] > 0.9


def test_walls_and_floor_are_never_detected(scene, world):
    detector = SimulatedDetector(scene)
    for kind, element_id in (("wall", "south"), ("floor", "floor")):
        frame, instances = synthetic(world, kind, element_id, 2000)
        assert detector.detect(frame, instances) == []


def watch_scene(distance: float):
    """A watch on a table, the robot's camera `distance` m (horizontally) from it."""
    watch = resting("w", (6.2, 1.5), WATCH_SIZE, "t", 0.75) | {"category": "watch"}
    scene = walled_room(
        8.0, 3.0, furniture=[table("t", (6.5, 1.5), (1.0, 0.8, 0.75))], objects=[watch]
    )
    robot_x = 6.2 - distance - CameraConfig().mount_forward
    return scene, Pose2D(robot_x, 1.5, 0.0)


@pytest.mark.parametrize(("distance", "low", "high"), [(1.0, 0.6, 1.0), (4.0, 0.0, 0.1)])
def test_a_watch_is_usually_found_at_1m_and_usually_missed_at_4m(distance, low, high):
    scene, pose = watch_scene(distance)
    robot = SimRobot(scene, start=pose, detector=SimulatedDetector(scene, DetectorConfig(seed=3)))
    with robot:
        found = [
            any(d.label in ("watch", "alarm_clock") for d in robot.observe().detections)
            for _ in range(60)
        ]
    assert low <= np.mean(found) <= high


def test_masks_are_exactly_the_visible_pixels_of_one_element(scene):
    detector = SimulatedDetector(scene, DetectorConfig(max_recall=1.0, recall_half_pixels=1e-3))
    with SimRobot(scene, start=Pose2D(0.8, 1.5, 0.0), detector=detector) as robot:
        observation = robot.observe()
        instances = robot.ground_truth_instances()
    assert {d.label for d in observation.detections} == {"dining_table", "wallet"}
    for detection in observation.detections:
        ids = np.unique(instances.ids[detection.mask])
        assert len(ids) == 1
        np.testing.assert_array_equal(detection.mask, instances.ids == ids[0])


def test_detections_carry_no_scene_identity(scene):
    scene_ids = {scene.id} | {r.id for r in scene.rooms} | {w.id for w in scene.walls}
    scene_ids |= {f.id for f in scene.furniture} | {o.id for o in scene.objects}
    detector = SimulatedDetector(scene, DetectorConfig(seed=5))
    seen = 0
    with SimRobot(scene, start=Pose2D(0.8, 1.5, 0.0), detector=detector) as robot:
        for k in range(12):
            robot.teleport(Pose2D(0.8, 1.5 + 0.05 * k, 0.1 * (k - 6)))
            for detection in robot.observe().detections:
                seen += 1
                assert {f.name for f in dataclasses.fields(Detection)} == {
                    "label",
                    "score",
                    "mask",
                    "attributes",
                }
                values = {detection.label, *detection.attributes, *detection.attributes.values()}
                assert not values & scene_ids
                assert detection.mask.dtype == bool
    assert seen > 10


def test_attributes_are_read_less_often_from_afar_and_never_invented(scene, world):
    detector = SimulatedDetector(scene, DetectorConfig(seed=2, max_recall=1.0, wrong_color_rate=0))
    true_attributes = scene.objects[0].attributes
    read_rates = {}
    for depth_m in (0.8, 2.0, 5.0):
        frame, instances = synthetic(world, "object", "item-7", 400, depth_m)
        counts = dict.fromkeys(true_attributes, 0)
        for _ in range(300):
            for detection in detector.detect(frame, instances):
                for key, value in detection.attributes.items():
                    assert value == true_attributes[key]
                    counts[key] += 1
        read_rates[depth_m] = counts
    for key in true_attributes:
        near, mid, far = (read_rates[d][key] for d in (0.8, 2.0, 5.0))
        assert near > mid > far
    assert read_rates[2.0]["color"] > read_rates[2.0]["material"] > read_rates[2.0]["detail"]


def test_wrong_colours_occur_at_the_configured_rate(scene, world):
    config = DetectorConfig(seed=4, max_recall=1.0, wrong_color_rate=0.3)
    detector = SimulatedDetector(scene, config)
    frame, instances = synthetic(world, "object", "item-7", 400, 0.5)
    colours = [
        d.attributes.get("color") for _ in range(500) for d in detector.detect(frame, instances)
    ]
    read = [c for c in colours if c is not None]
    wrong = np.mean([c != "brown" for c in read])
    assert abs(wrong - 0.3) < 4 * math.sqrt(0.3 * 0.7 / len(read))


@pytest.mark.parametrize(("rate", "labels"), [(0.0, {"wallet"}), (1.0, set(CONFUSIONS["wallet"]))])
def test_label_confusion_follows_the_table(scene, world, rate, labels):
    detector = SimulatedDetector(scene, DetectorConfig(max_recall=1.0, object_confusion=rate))
    frame, instances = synthetic(world, "object", "item-7", 400)
    seen = {d.label for _ in range(100) for d in detector.detect(frame, instances)}
    assert seen == labels


def test_scores_rise_with_pixel_count(scene, world):
    detector = SimulatedDetector(scene, DetectorConfig(max_recall=1.0, min_pixels=1, seed=8))
    means = []
    for pixels in (2, 10, 200):
        frame, instances = synthetic(world, "object", "item-7", pixels)
        scores = [d.score for _ in range(200) for d in detector.detect(frame, instances)]
        assert all(0.0 < s < 1.0 for s in scores)
        means.append(np.mean(scores))
    assert means[0] < means[1] < means[2]


def test_same_seed_same_detections(scene, world):
    frame, instances = synthetic(world, "object", "item-7", 6, 2.0)

    def run(seed):
        detector = SimulatedDetector(scene, DetectorConfig(seed=seed))
        return [
            (d.label, d.score, tuple(sorted(d.attributes.items())))
            for _ in range(50)
            for d in detector.detect(frame, instances)
        ]

    assert run(1) == run(1)
    assert run(1) != run(2)


@pytest.mark.parametrize(
    "overrides",
    [
        {"recall_half_pixels": 0.0},
        {"max_recall": 1.5},
        {"object_confusion": -0.1},
        {"detail_half_distance": 0.0},
    ],
)
def test_bad_config_raises_input_error(overrides):
    with pytest.raises(InputError):
        DetectorConfig(**overrides)


def test_mismatched_instance_image_raises_input_error(scene, world):
    frame, instances = synthetic(world, "object", "item-7", 10)
    small = InstanceImage(instances.ids[:10], world)
    with pytest.raises(InputError):
        SimulatedDetector(scene).detect(frame, small)


def test_detector_reads_the_scene_it_was_given():
    scene = parse_scene(wallet_scene().model_dump(mode="json") | {"objects": []})
    world = build_world_model(wallet_scene())
    frame, instances = synthetic(world, "object", "item-7", 400)
    assert SimulatedDetector(scene, DetectorConfig(max_recall=1.0)).detect(frame, instances) == []
