"""Multi-view fusion into the object map, on hand-made frames of flat patches.

Every frame comes from a camera 1 m above the floor looking along world +x at a wall-like
plane; each patch is a rectangle y0 <= y < y1, z0 <= z < z1 on that plane, so a pixel (u, v)
at depth d sees y = cam_y - (u - cx) d / f and z = 1 - (v - cy) d / f.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from heven.agent.perception.embedding import DescriptionEmbedder
from heven.agent.perception.objects import FusionConfig, ObjectMap, voxel_downsample
from heven.core import CameraIntrinsics, Detection, Frame, InputError, Observation, Pose2D

INTRINSICS = CameraIntrinsics.from_fov(128, 96, math.radians(90.0))
CAMERA_Z = 1.0


class LabelEmbedder:
    """One-hot features by label: views of one label agree (1), of two labels do not (0).
    `same` maps a label to the label whose feature it shares."""

    def __init__(self, same: dict[str, str] | None = None) -> None:
        self.same = same or {}
        self.index: dict[str, int] = {}

    def embed_detections(self, frame, detections):
        rows = np.zeros((len(detections), 16), np.float32)
        for row, detection in enumerate(detections):
            key = self.same.get(detection.label, detection.label)
            rows[row, self.index.setdefault(key, len(self.index))] = 1.0
        return rows


def camera(x: float, y: float) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, 0], transform[:3, 1], transform[:3, 2] = (0, -1, 0), (0, 0, -1), (1, 0, 0)
    transform[:3, 3] = (x, y, CAMERA_Z)
    return transform


def observe(cam_xy, patches, plane_x=3.0, time=0.0, score=0.9) -> Observation:
    """An observation of `patches` [(label, y0, y1, z0, z1), ...] on the plane x = plane_x."""
    d = plane_x - cam_xy[0]
    u, v = np.meshgrid(np.arange(INTRINSICS.width), np.arange(INTRINSICS.height))
    y = cam_xy[1] - (u - INTRINSICS.cx) * d / INTRINSICS.fx
    z = CAMERA_Z - (v - INTRINSICS.cy) * d / INTRINSICS.fy
    detections, depth = [], np.full(u.shape, np.nan, np.float32)
    for label, y0, y1, z0, z1 in patches:
        mask = (y >= y0) & (y < y1) & (z >= z0) & (z < z1)
        depth[mask] = d
        detections.append(Detection(label, score, mask))
    frame = Frame(time, depth, INTRINSICS, camera(*cam_xy))
    return Observation(time, Pose2D(*cam_xy, 0.0), frame, tuple(detections))


def test_two_views_of_one_object_fuse_into_one():
    fused = ObjectMap(embedder=LabelEmbedder())
    fused.integrate(observe((0.0, 0.0), [("sofa", -0.4, 0.4, 0.3, 0.9)]))
    fused.integrate(observe((0.4, 0.1), [("sofa", -0.4, 0.4, 0.3, 0.9)]))
    (sofa,) = fused.objects()
    assert (sofa.label, sofa.n_views, fused.stats.fused, fused.stats.created) == ("sofa", 2, 1, 1)
    assert sofa.box.center == pytest.approx((3.0, 0.0, 0.6), abs=0.03)
    assert sofa.box.size[1:] == pytest.approx((0.8, 0.6), abs=0.06)
    assert sofa.confidence == pytest.approx(0.9)


@pytest.mark.parametrize("embedder", [LabelEmbedder(), None], ids=["one-hot", "minilm"])
def test_two_adjacent_objects_of_different_labels_stay_two(embedder):
    fused = ObjectMap(embedder=embedder)
    patches = [("book", -0.3, 0.0, 0.7, 0.9), ("dining_table", 0.0, 0.8, 0.1, 0.75)]
    for k in range(3):
        fused.integrate(observe((0.1 * k, 0.05 * k), patches))
    objects = fused.objects()
    assert sorted(o.label for o in objects) == ["book", "dining_table"]
    assert all(o.n_views == 3 for o in objects)
    assert fused.stats.merged == 0


def overlapping_halves(first: str, second: str) -> ObjectMap:
    """Two views seeing overlapping halves y in [-0.3, 0.1) and [-0.1, 0.3) of a patch, with an
    association that refuses the second (min_spatial 0.9), so only merging can join them."""
    config = FusionConfig(min_spatial=0.9, merge_overlap=0.3, min_detections=1)
    fused = ObjectMap(config, embedder=LabelEmbedder())
    fused.integrate(observe((0.0, 0.0), [(first, -0.3, 0.1, 0.4, 0.8)]))
    fused.integrate(observe((0.0, 0.0), [(second, -0.1, 0.3, 0.4, 0.8)]))
    return fused


def test_overlapping_objects_that_agree_are_merged():
    fused = overlapping_halves("shelving_unit", "shelving_unit")
    (shelf,) = fused.objects()
    assert (fused.stats.created, fused.stats.merged, shelf.n_views) == (2, 1, 2)
    low, high = (
        shelf.box.center[1] - shelf.box.size[1] / 2,
        shelf.box.center[1] + shelf.box.size[1] / 2,
    )
    # pixels sample the plane every 3 m / 64 px = 4.7 cm, so an edge is found within that
    assert (low, high) == pytest.approx((-0.3, 0.3), abs=0.06)


def test_overlapping_objects_that_disagree_are_not_merged():
    fused = overlapping_halves("shelving_unit", "book")
    assert sorted(o.label for o in fused.objects()) == ["book", "shelving_unit"]
    assert fused.stats.merged == 0


def test_an_object_is_reported_only_after_min_detections():
    fused = ObjectMap(FusionConfig(min_detections=2), embedder=LabelEmbedder())
    fused.integrate(observe((0.0, 0.0), [("mug", -0.05, 0.05, 0.8, 0.9)]))
    assert fused.objects() == [] and len(fused.all_objects()) == 1
    fused.integrate(observe((0.0, 0.0), [("mug", -0.05, 0.05, 0.8, 0.9)]))
    assert [o.label for o in fused.objects()] == ["mug"]


def test_label_votes_and_confidence():
    fused = ObjectMap(embedder=LabelEmbedder(same={"cellphone": "wallet"}))
    patch = (-0.1, 0.1, 0.8, 0.9)
    for label in ("wallet", "cellphone", "wallet", "wallet"):
        fused.integrate(observe((0.0, 0.0), [(label, *patch)], score=0.8))
    (wallet,) = fused.objects()
    assert wallet.label == "wallet"
    assert wallet.label_votes == pytest.approx({"wallet": 2.4, "cellphone": 0.8})
    assert wallet.confidence == pytest.approx(0.8 * 0.75)


def test_attribute_votes_keep_the_most_seen_value():
    fused = ObjectMap(embedder=LabelEmbedder())
    obs = observe((0.0, 0.0), [("bag", -0.2, 0.2, 0.5, 0.8)])
    for colour in ("red", "red", "pink"):
        detection = Detection("bag", 0.9, obs.detections[0].mask, {"color": colour})
        fused.integrate(Observation(0.0, obs.pose, obs.frame, (detection,)))
    (bag,) = fused.objects()
    assert bag.attributes == {"color": "red"}


def test_bad_frames_are_counted_and_change_nothing():
    fused = ObjectMap(embedder=LabelEmbedder())
    good = observe((0.0, 0.0), [("vase", -0.1, 0.1, 0.8, 1.0)])
    mask = good.detections[0].mask
    nan_depth = np.full_like(good.frame.depth, np.nan)
    frame_nan_depth = Frame(0.0, nan_depth, INTRINSICS, good.frame.world_from_camera)
    bad_transform = good.frame.world_from_camera.copy()
    bad_transform[0, 3] = np.nan
    bad = [
        Observation(0.0, good.pose, good.frame, (Detection("vase", 0.9, np.zeros_like(mask)),)),
        Observation(0.0, good.pose, good.frame, (Detection("vase", 0.9, mask[:10]),)),
        Observation(0.0, good.pose, frame_nan_depth, good.detections),
        Observation(0.0, Pose2D(math.nan, 0.0, 0.0), good.frame, good.detections),
        Observation(
            0.0, good.pose, Frame(0.0, good.frame.depth, INTRINSICS, bad_transform), good.detections
        ),
    ]
    for observation in bad:
        fused.integrate(observation)
    jumped = observe((5.0, 0.0), [("vase", -0.1, 0.1, 0.8, 1.0)], plane_x=8.0)
    fused.integrate(jumped)  # 5 m from the last good pose in one frame
    stats = fused.stats
    assert (stats.empty_masks, stats.bad_masks, stats.no_depth) == (1, 1, 1)
    assert (stats.bad_poses, stats.pose_jumps, stats.frames) == (2, 1, 6)
    assert fused.all_objects() == []


def test_save_load_round_trip(tmp_path):
    fused = ObjectMap(embedder=LabelEmbedder())
    for k in range(2):
        fused.integrate(observe((0.1 * k, 0.0), [("book", -0.3, 0.0, 0.7, 0.9)]))
        fused.integrate(observe((0.1 * k, 0.0), [("lamp", 0.2, 0.4, 0.7, 1.1)]))
    path = tmp_path / "objects.json"
    fused.save(path)
    assert fused.size_bytes() == path.stat().st_size + path.with_suffix(".npz").stat().st_size
    loaded = ObjectMap.load(path)
    assert loaded.stats == fused.stats and loaded.config == fused.config
    for a, b in zip(fused.all_objects(), loaded.all_objects(), strict=True):
        assert (a.id, a.label, a.n_views, a.label_votes, a.box) == (
            b.id,
            b.label,
            b.n_views,
            b.label_votes,
            b.box,
        )
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_allclose(a.feature, b.feature)


def test_loading_a_bad_file_raises_input_error(tmp_path):
    fused = ObjectMap(embedder=LabelEmbedder())
    path = tmp_path / "objects.json"
    fused.save(path)
    document = json.loads(path.read_text())
    path.write_text(json.dumps(document | {"version": 99}))
    with pytest.raises(InputError, match="version"):
        ObjectMap.load(path)
    path.write_text("{not json")
    with pytest.raises(InputError, match=r"objects\.json"):
        ObjectMap.load(path)
    with pytest.raises(InputError):
        ObjectMap.load(tmp_path / "missing.json")


def test_description_embedder_uses_label_and_attributes():
    embedder = DescriptionEmbedder()
    mask = np.ones((2, 2), bool)
    detections = [
        Detection("wallet", 0.9, mask, {"color": "brown", "material": "leather"}),
        Detection("wallet", 0.9, mask, {"color": "brown"}),
        Detection("dining_table", 0.9, mask),
    ]
    features = embedder.embed_detections(None, detections)
    assert features.shape == (3, 384) and features.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(features, axis=1), 1.0, atol=1e-5)
    assert features[0] @ features[1] > features[0] @ features[2] + 0.2


def test_voxel_downsample_averages_per_voxel_on_both_sides_of_zero():
    points = np.array(
        [[0.01, 0.01, 0.01], [0.03, 0.01, 0.01], [-0.01, 0.0, 0.0], [-0.03, 0.0, 0.0]]
    )
    kept = voxel_downsample(points, 0.1)  # voxels [0, 0.1)^3 and [-0.1, 0) x [0, 0.1)^2
    assert sorted(map(tuple, np.round(kept, 6))) == [(-0.02, 0.0, 0.0), (0.02, 0.01, 0.01)]


def test_fusion_config_rejects_unknown_fields_and_bad_values():
    with pytest.raises(InputError, match="nonsense"):
        FusionConfig.from_dict({"nonsense": 1})
    with pytest.raises(InputError):
        FusionConfig(merge_iou=1.5)
    assert FusionConfig.from_dict({"box": {"min_points": 3}}).box.min_points == 3
