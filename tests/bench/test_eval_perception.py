"""Perception evaluation on the hand-made `two_rooms` scene (kitchen x 0-4, living room x 4-9).

Ground truth there: a dining table and a shelving unit; a brown wallet and a cup on the table,
a black wallet in the shelf (wallets are medium by category, the cup medium by volume).
"""

from __future__ import annotations

import numpy as np
import pytest

from heven.agent.mapping.rooms import RoomMap
from heven.agent.perception.objects import MapObject
from heven.bench.eval_perception import (
    PerceptionEvalConfig,
    evaluate_free_space,
    evaluate_objects,
    evaluate_rooms,
    size_class_of,
)
from heven.core import Box3D
from heven.world.navigation import NavGrid


def map_object(object_id: int, label: str, center, size, yaw=0.0) -> MapObject:
    box = Box3D(tuple(center), tuple(size), yaw)
    return MapObject(
        id=object_id,
        box=box,
        points=np.zeros((1, 3), np.float32),
        feature_sum=np.ones(4, np.float32),
        label_votes={label: 1.0},
        n_views=2,
        score_sum=1.8,
    )


def test_object_recall_and_precision_hand_counted(two_rooms):
    found = [
        map_object(1, "dining_table", (2.0, 1.5, 0.375), (1.2, 0.8, 0.75)),  # exact
        map_object(2, "shelving_unit", (8.7, 1.2, 0.9), (0.4, 0.6, 1.8)),  # half: IoU 0.5
        map_object(3, "sofa", (6.0, 2.0, 0.3), (1.5, 0.8, 0.6)),  # nothing there
        map_object(4, "wallet", (2.01, 1.5, 0.765), (0.1, 0.09, 0.03)),  # the brown wallet
        map_object(5, "wallet", (2.0, 1.52, 0.77), (0.11, 0.09, 0.03)),  # a duplicate of it
        map_object(6, "cellphone", (8.7, 1.2, 0.415), (0.11, 0.09, 0.03)),  # wrong label
    ]
    result = evaluate_objects(two_rooms, found)
    furniture, objects = result["furniture"], result["objects"]
    assert (furniture["truth"], furniture["found"], furniture["matched"]) == (2, 3, 2)
    assert furniture["recall"] == 1.0 and furniture["precision"] == pytest.approx(2 / 3)
    assert furniture["mean_iou"] == pytest.approx((1.0 + 0.5) / 2)
    assert (objects["truth"], objects["found"], objects["matched"]) == (3, 3, 1)
    assert objects["recall"] == pytest.approx(1 / 3)
    assert objects["precision"] == pytest.approx(1 / 3)
    assert objects["by_size_class"]["medium"] == {"truth": 3, "matched": 1, "recall": 1 / 3}
    assert objects["by_size_class"]["small"] == {"truth": 0, "matched": 0, "recall": None}


def test_a_partial_box_matches_by_its_centre_when_its_iou_is_low(two_rooms):
    sliver = map_object(1, "dining_table", (1.5, 1.5, 0.74), (0.2, 0.8, 0.02))  # top edge
    config = PerceptionEvalConfig(min_iou=0.5, center_margin=0.0)
    assert evaluate_objects(two_rooms, [sliver], config)["furniture"]["matched"] == 1
    outside = map_object(1, "dining_table", (2.75, 1.5, 0.74), (0.2, 0.8, 0.02))
    assert evaluate_objects(two_rooms, [outside], config)["furniture"]["matched"] == 0


def test_size_class_by_category_then_by_volume():
    config = PerceptionEvalConfig()
    assert size_class_of("watch", Box3D((0, 0, 0), (1.0, 1.0, 1.0)), config) == "small"
    assert size_class_of("pen", Box3D((0, 0, 0), (0.011, 0.2, 0.011)), config) == "small"
    assert size_class_of("mug", Box3D((0, 0, 0), (0.13, 0.09, 0.1)), config) == "medium"
    assert size_class_of("box", Box3D((0, 0, 0), (0.4, 0.3, 0.3)), config) == "large"


def true_cell_counts(scene):
    """The true grid and the centres (N, 2) of its free cells."""
    truth = NavGrid.from_scene(scene)
    rows, cols = np.nonzero(truth.free)
    xy = truth.to_world(np.column_stack([rows, cols]))
    return truth, xy


def room_map(truth: NavGrid, label_of_x) -> RoomMap:
    """Labels on the true grid from a function of the cell centres' x."""
    rows, cols = np.indices(truth.shape)
    x = truth.to_world(np.stack([rows, cols], -1))[..., 0]
    labels = np.where(truth.free, label_of_x(x), 0).astype(int)
    return RoomMap(labels=labels, rooms=(), origin=truth.origin, resolution=truth.resolution)


def test_room_purity_and_coverage_hand_counted(two_rooms):
    truth, xy = true_cell_counts(two_rooms)
    kitchen = int(np.sum(xy[:, 0] < 4.0))
    living_west, living_east = (
        int(np.sum((xy[:, 0] > 4) & (xy[:, 0] < 6.5))),
        int(np.sum(xy[:, 0] >= 6.5)),
    )
    total = kitchen + living_west + living_east
    # the living room split in two: every predicted room is pure, the living room half covered
    split = room_map(truth, lambda x: np.select([x < 4.0, x < 6.5], [1, 2], 3))
    result = evaluate_rooms(two_rooms, split, truth)
    assert result["purity"] == pytest.approx(1.0)
    assert result["coverage"] == pytest.approx((kitchen + max(living_west, living_east)) / total)
    # one predicted room for the whole flat: it covers everything but is only partly pure
    merged = room_map(truth, lambda x: np.ones_like(x))
    result = evaluate_rooms(two_rooms, merged, truth)
    assert result["purity"] == pytest.approx(max(kitchen, living_west + living_east) / total)
    assert result["coverage"] == pytest.approx(1.0)


def test_free_space_coverage_and_agreement(two_rooms):
    truth, xy = true_cell_counts(two_rooms)
    # an agent grid twice as coarse, offset, that has seen x < 4.5 and holds x < 3 free
    resolution, origin = 2 * truth.resolution, truth.origin - 0.3
    h, w = (np.array(truth.shape) // 2) + 4
    x = origin[0] + (np.indices((h, w))[1] + 0.5) * resolution
    known, free = x < 4.5, x < 3.0
    result = evaluate_free_space(two_rooms, known, free, origin, resolution, truth)
    # a true cell counts when the coarse cell holding its centre does
    cell_x = origin[0] + (np.floor((xy[:, 0] - origin[0]) / resolution) + 0.5) * resolution
    assert result["coverage"] == pytest.approx(np.mean(cell_x < 4.5))
    assert result["agreement"] == pytest.approx(np.mean(cell_x < 3.0))
    assert 0.0 < result["agreement"] < result["coverage"] < 1.0
