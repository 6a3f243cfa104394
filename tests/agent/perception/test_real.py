"""Real-image adapters end to end with tiny randomly initialised OWLv2, SAM and CLIP models.

No weights exist here, so the models' outputs are arbitrary: the tests check the plumbing
(folder reading, shapes, box scaling, masks, labels from the prompts, fusion of the result),
not what a trained model would find.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the real-image adapters need heven[real] (torch)")
transformers = pytest.importorskip(
    "transformers", reason="the real-image adapters need heven[real] (transformers)"
)

from PIL import Image  # noqa: E402
from tokenizers import Tokenizer, models, pre_tokenizers  # noqa: E402

from heven.agent.perception.objects import ObjectMap  # noqa: E402
from heven.agent.perception.real import (  # noqa: E402
    ClipImageEmbedder,
    OwlSamDetector,
    RealDetectorConfig,
    non_maximum_suppression,
    observe_folder,
    pose_from_camera,
    read_posed_frames,
)
from heven.core import InputError  # noqa: E402

H, W = 48, 64
PROMPTS = ("wallet", "table", "bag")


def camera_at(x: float, y: float, yaw: float) -> np.ndarray:
    """A horizontal camera at (x, y, 1 m) looking along `yaw`."""
    c, s = math.cos(yaw), math.sin(yaw)
    transform = np.eye(4)
    transform[:3, 0], transform[:3, 1], transform[:3, 2] = (s, -c, 0), (0, 0, -1), (c, s, 0)
    transform[:3, 3] = (x, y, 1.0)
    return transform


def write_folder(folder, frames: int = 2) -> None:
    rng = np.random.default_rng(0)
    (folder / "rgb").mkdir(parents=True)
    (folder / "depth").mkdir()
    intrinsics = {"width": W, "height": H, "fx": 32.0, "fy": 32.0, "cx": 31.5, "cy": 23.5}
    (folder / "intrinsics.json").write_text(json.dumps(intrinsics | {"depth_scale": 0.001}))
    lines = []
    for k in range(frames):
        name = f"{k:06d}"
        Image.fromarray(rng.integers(0, 255, (H, W, 3), dtype=np.uint8)).save(
            folder / "rgb" / f"{name}.png"
        )
        depth_mm = np.full((H, W), 2000, np.uint16)
        depth_mm[0, 0] = 0  # no reading
        if k % 2 == 0:
            Image.fromarray(depth_mm).save(folder / "depth" / f"{name}.png")
        else:
            np.save(folder / "depth" / f"{name}.npy", depth_mm.astype(np.float32) / 1000.0)
        pose = camera_at(0.1 * k, 0.0, 0.5).tolist()
        lines.append(json.dumps({"frame": name, "time": 0.5 * k, "world_from_camera": pose}))
    (folder / "poses.jsonl").write_text("\n".join(lines) + "\n")


def test_read_posed_frames(tmp_path):
    write_folder(tmp_path)
    frames = list(read_posed_frames(tmp_path))
    assert [f.time for f in frames] == [0.0, 0.5]
    for frame in frames:
        assert frame.rgb.shape == (H, W, 3) and frame.depth.dtype == np.float32
        assert math.isnan(frame.depth[0, 0]) and frame.depth[1, 1] == pytest.approx(2.0)
    pose = pose_from_camera(frames[1].world_from_camera)
    assert (pose.x, pose.y, pose.yaw) == pytest.approx((0.1, 0.0, 0.5))


def test_bad_folders_raise_input_error(tmp_path):
    with pytest.raises(InputError, match="intrinsics"):
        list(read_posed_frames(tmp_path))
    write_folder(tmp_path)
    (tmp_path / "poses.jsonl").write_text('{"frame": "000000"}\n')
    with pytest.raises(InputError, match="line 1"):
        list(read_posed_frames(tmp_path))


def test_non_maximum_suppression_hand_made():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 20, 30, 30]], float)
    kept = non_maximum_suppression(boxes, np.array([0.5, 0.9, 0.4]), iou=0.5)
    assert kept.tolist() == [1, 2]  # box 0 overlaps the better box 1 by IoU 81/119


def tiny_tokenizer():
    vocab = {"[PAD]": 0, "[UNK]": 1} | {word: i + 2 for i, word in enumerate(PROMPTS)}
    backend = Tokenizer(models.WordLevel(vocab, unk_token="[UNK]"))
    backend.pre_tokenizer = pre_tokenizers.Whitespace()
    return transformers.PreTrainedTokenizerFast(
        tokenizer_object=backend, pad_token="[PAD]", unk_token="[UNK]"
    )


def tiny_models():
    torch.manual_seed(0)
    small = {"hidden_size": 32, "intermediate_size": 37, "num_hidden_layers": 2}
    small |= {"num_attention_heads": 4}
    owl = transformers.Owlv2ForObjectDetection(
        transformers.Owlv2Config(
            text_config=small | {"vocab_size": 16, "max_position_embeddings": 16},
            vision_config=small | {"image_size": 64, "patch_size": 16},
            projection_dim=32,
        )
    )
    owl_images = transformers.Owlv2ImageProcessor(size={"height": 64, "width": 64})
    sam = transformers.SamModel(
        transformers.SamConfig(
            vision_config=small
            | {
                "image_size": 64,
                "patch_size": 16,
                "output_channels": 16,
                "window_size": 2,
                "global_attn_indexes": [1],
                "mlp_dim": 37,
                "num_pos_feats": 8,
            },
            prompt_encoder_config={
                "hidden_size": 16,
                "image_size": 64,
                "patch_size": 16,
                "mask_input_channels": 4,
                "num_point_embeddings": 4,
            },
            mask_decoder_config={
                "hidden_size": 16,
                "mlp_dim": 32,
                "num_hidden_layers": 2,
                "num_attention_heads": 2,
                "iou_head_hidden_dim": 16,
            },
        )
    )
    sam_images = transformers.SamImageProcessor(
        size={"longest_edge": 64}, pad_size={"height": 64, "width": 64}
    )
    clip = transformers.CLIPModel(
        transformers.CLIPConfig(
            text_config=small | {"vocab_size": 16},
            vision_config=small | {"image_size": 32, "patch_size": 8},
            projection_dim=24,
        )
    )
    clip_images = transformers.CLIPImageProcessor(
        size={"shortest_edge": 32}, crop_size={"height": 32, "width": 32}
    )
    return owl, owl_images, sam, sam_images, clip, clip_images


@pytest.mark.slow
def test_owl_sam_clip_end_to_end_into_the_object_map(tmp_path):
    write_folder(tmp_path, frames=3)
    owl, owl_images, sam, sam_images, clip, clip_images = tiny_models()
    config = RealDetectorConfig(prompts=PROMPTS, box_threshold=0.0, min_mask_pixels=1)
    detector = OwlSamDetector(owl, owl_images, tiny_tokenizer(), sam, sam_images, config)
    embedder = ClipImageEmbedder(clip, clip_images)
    fused = ObjectMap(embedder=embedder)
    detections = 0
    for observation in observe_folder(tmp_path, detector):
        for detection in observation.detections:
            assert detection.label in PROMPTS and 0.0 <= detection.score <= 1.0
            assert detection.mask.shape == (H, W) and detection.mask.dtype == bool
        detections += len(observation.detections)
        if observation.detections:
            features = embedder.embed_detections(observation.frame, observation.detections)
            assert features.shape == (len(observation.detections), 24)
            np.testing.assert_allclose(np.linalg.norm(features, axis=1), 1.0, atol=1e-5)
        fused.integrate(observation)
    assert detections > 0
    assert fused.stats.frames == 3 and fused.stats.detections == detections
    assert len(fused.all_objects()) >= 1
    forward = np.array([math.cos(0.5), math.sin(0.5)])
    for obj in fused.all_objects():
        assert obj.feature.shape == (24,)
        # every pixel reads 2 m, the cameras stand at x = 0, 0.1, 0.2 looking along yaw 0.5
        assert 2.0 - 0.05 <= np.array(obj.box.center[:2]) @ forward <= 2.0 + 0.2 * forward[0] + 0.05
