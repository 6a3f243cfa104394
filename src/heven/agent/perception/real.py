"""Perception on real RGB-D frames: a folder of posed frames, OWLv2 + SAM detection, CLIP features.

Needs the optional extra `heven[real]` (torch, transformers); nothing here downloads weights:
`from_pretrained` reads models already in the local Hugging Face cache (local_files_only).

Folder layout read by `read_posed_frames(folder)`:

    intrinsics.json   {"width": W, "height": H, "fx": .., "fy": .., "cx": .., "cy": ..,
                       "depth_scale": 0.001}   (metres per unit of a PNG depth image)
    poses.jsonl       one line per frame, in time order:
                       {"frame": "000042", "time": 4.2, "world_from_camera": [[4 x 4]]}
                       camera frame x right, y down, z forward; world z up
    rgb/000042.png    (H, W) colour
    depth/000042.png  (H, W) uint16 z-depth in depth_scale units, 0 = no reading
      or depth/000042.npy  (H, W) float z-depth in metres, NaN or 0 = no reading

Detection (`OwlSamDetector`, a `core.Detector`): OWLv2 scores every image patch against the
text prompts; patches whose best prompt scores at least `box_threshold` give boxes, which
non-maximum suppression at `nms_iou` thins; SAM turns each box into a mask. Features
(`ClipImageEmbedder`, a `DetectionEmbedder`): CLIP's image embedding of the crop around each
mask's bounding box, grown by `context_margin` of its size.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from PIL import Image

from heven.core import (
    CameraIntrinsics,
    Detection,
    Detector,
    Frame,
    InputError,
    Observation,
    Pose2D,
)

# ----------------------------------------------------------------------------- frames


def _read_intrinsics(folder: Path) -> tuple[CameraIntrinsics, float]:
    path = folder / "intrinsics.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        intrinsics = CameraIntrinsics(
            int(data["width"]),
            int(data["height"]),
            float(data["fx"]),
            float(data["fy"]),
            float(data["cx"]),
            float(data["cy"]),
        )
        return intrinsics, float(data.get("depth_scale", 0.001))
    except OSError as err:
        raise InputError(f"{path}: cannot read: {err.strerror or err}") from None
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path}: bad intrinsics: {err!r}") from None


def pose_from_camera(world_from_camera: np.ndarray) -> Pose2D:
    """The planar pose of a camera: its position's x, y and the heading of its optical axis
    projected on the floor."""
    forward = world_from_camera[:3, 2]
    return Pose2D(
        float(world_from_camera[0, 3]),
        float(world_from_camera[1, 3]),
        math.atan2(forward[1], forward[0]),
    )


def _read_depth(folder: Path, name: str, scale: float, shape: tuple[int, int]) -> np.ndarray:
    npy, png = folder / "depth" / f"{name}.npy", folder / "depth" / f"{name}.png"
    if npy.exists():
        depth = np.load(npy).astype(np.float32)
    elif png.exists():
        depth = np.asarray(Image.open(png), dtype=np.float32) * scale
    else:
        raise InputError(f"{folder}: frame {name!r} has no depth/{name}.png or .npy")
    if depth.shape != shape:
        raise InputError(f"{folder}: depth of frame {name!r} is {depth.shape}, not {shape}")
    return np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).astype(np.float32)


def read_posed_frames(folder: str | os.PathLike) -> Iterator[Frame]:
    """The frames of a folder in the layout of the module docstring, in poses.jsonl order."""
    folder = Path(folder)
    intrinsics, scale = _read_intrinsics(folder)
    shape = (intrinsics.height, intrinsics.width)
    poses = folder / "poses.jsonl"
    try:
        lines = poses.read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise InputError(f"{poses}: cannot read: {err.strerror or err}") from None
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
            name, time = str(entry["frame"]), float(entry["time"])
            transform = np.asarray(entry["world_from_camera"], dtype=float).reshape(4, 4)
        except (ValueError, KeyError, TypeError) as err:
            raise InputError(f"{poses}: line {number}: {err!r}") from None
        rgb_path = folder / "rgb" / f"{name}.png"
        try:
            rgb = np.asarray(Image.open(rgb_path).convert("RGB"))
        except OSError as err:
            raise InputError(f"{rgb_path}: cannot read: {err}") from None
        if rgb.shape[:2] != shape:
            raise InputError(f"{rgb_path}: image is {rgb.shape[:2]}, intrinsics say {shape}")
        depth = _read_depth(folder, name, scale, shape)
        yield Frame(time, depth, intrinsics, transform, rgb)


def observe_folder(folder: str | os.PathLike, detector: Detector) -> Iterator[Observation]:
    """Observations of a folder of posed frames, each with `detector`'s detections."""
    for frame in read_posed_frames(folder):
        detections = tuple(detector.detect(frame))
        pose = pose_from_camera(frame.world_from_camera)
        yield Observation(frame.time, pose, frame, detections)


# ----------------------------------------------------------------------------- detection


@dataclass(frozen=True, slots=True)
class RealDetectorConfig:
    """Open-vocabulary detection on real images.

    prompts: the text queries (labels). box_threshold: least OWLv2 score of a box.
    nms_iou: boxes overlapping a better one by more than this IoU are dropped.
    max_detections: per frame, best first. min_mask_pixels: smaller SAM masks are dropped.
    """

    prompts: tuple[str, ...] = (
        "backpack", "bag", "laptop", "book", "hat", "wallet", "camera", "cellphone", "watch",
        "keys", "table", "sofa", "bed", "shelf", "cabinet", "desk", "chair",
    )  # fmt: skip
    box_threshold: float = 0.2
    nms_iou: float = 0.5
    max_detections: int = 50
    min_mask_pixels: int = 10

    def __post_init__(self) -> None:
        if not self.prompts or self.max_detections < 1 or not 0.0 <= self.nms_iou <= 1.0:
            raise InputError(f"real detector needs prompts, max_detections >= 1: {self}")


def non_maximum_suppression(boxes: np.ndarray, scores: np.ndarray, iou: float) -> np.ndarray:
    """Indices of the boxes (N, 4) x0 y0 x1 y1 kept, best score first."""
    order, kept = np.argsort(-scores), []
    area = np.prod(np.clip(boxes[:, 2:] - boxes[:, :2], 0.0, None), axis=1)
    while order.size:
        best, rest = order[0], order[1:]
        kept.append(int(best))
        low = np.maximum(boxes[best, :2], boxes[rest, :2])
        high = np.minimum(boxes[best, 2:], boxes[rest, 2:])
        inter = np.prod(np.clip(high - low, 0.0, None), axis=1)
        overlap = inter / np.maximum(area[best] + area[rest] - inter, 1e-12)
        order = rest[overlap <= iou]
    return np.array(kept, dtype=int)


class OwlSamDetector:
    """`core.Detector` on RGB frames: OWLv2 boxes from text prompts, SAM masks from boxes.

    owl_model / owl_image_processor / tokenizer: an `Owlv2ForObjectDetection`, its image
    processor and a tokenizer for the prompts; sam_model / sam_image_processor: a `SamModel`
    and its image processor (any configs, e.g. tiny random ones in tests).
    """

    def __init__(
        self,
        owl_model,
        owl_image_processor,
        tokenizer,
        sam_model,
        sam_image_processor,
        config: RealDetectorConfig | None = None,
    ) -> None:
        self.config = config or RealDetectorConfig()
        self._owl, self._owl_images = owl_model.eval(), owl_image_processor
        self._sam, self._sam_images = sam_model.eval(), sam_image_processor
        self._queries = tokenizer(list(self.config.prompts), padding=True, return_tensors="pt")

    @classmethod
    def from_pretrained(
        cls,
        owl: str = "google/owlv2-base-patch16-ensemble",
        sam: str = "facebook/sam-vit-base",
        config: RealDetectorConfig | None = None,
    ) -> OwlSamDetector:
        """Models from the local Hugging Face cache (never downloaded)."""
        from transformers import Owlv2ForObjectDetection, Owlv2Processor, SamModel, SamProcessor

        try:
            owl_processor = Owlv2Processor.from_pretrained(owl, local_files_only=True)
            sam_processor = SamProcessor.from_pretrained(sam, local_files_only=True)
            return cls(
                Owlv2ForObjectDetection.from_pretrained(owl, local_files_only=True),
                owl_processor.image_processor,
                owl_processor.tokenizer,
                SamModel.from_pretrained(sam, local_files_only=True),
                sam_processor.image_processor,
                config,
            )
        except OSError as err:
            raise InputError(
                f"models {owl!r} / {sam!r} are not in the local cache: {err}"
            ) from None

    def detect(self, frame: Frame) -> list[Detection]:
        if frame.rgb is None:
            raise InputError("the real detector needs RGB frames (frame.rgb is None)")
        boxes, scores, labels = self._boxes(frame.rgb)
        if len(boxes) == 0:
            return []
        masks = self._masks(frame.rgb, boxes)
        prompts = self.config.prompts
        return [
            Detection(prompts[label], float(score), mask)
            for mask, score, label in zip(masks, scores, labels, strict=True)
            if mask.sum() >= self.config.min_mask_pixels
        ]

    def _boxes(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes (K, 4) x0 y0 x1 y1 in pixels, scores (K,), prompt indices (K,)."""
        pixels = self._owl_images(images=rgb, return_tensors="pt")["pixel_values"]
        with torch.no_grad():
            out = self._owl(pixel_values=pixels, **self._queries)
        probabilities = torch.sigmoid(out.logits[0]).numpy()  # (patches, prompts)
        labels, scores = probabilities.argmax(axis=1), probabilities.max(axis=1)
        cx, cy, w, h = out.pred_boxes[0].numpy().T  # relative to the padded square image
        side = max(rgb.shape[:2])
        boxes = np.column_stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]) * side
        boxes = np.clip(boxes, 0.0, [rgb.shape[1], rgb.shape[0]] * 2)
        keep = np.flatnonzero(scores >= self.config.box_threshold)
        keep = keep[non_maximum_suppression(boxes[keep], scores[keep], self.config.nms_iou)]
        keep = keep[: self.config.max_detections]
        return boxes[keep], scores[keep], labels[keep]

    def _masks(self, rgb: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """(K, H, W) bool, one SAM mask per box."""
        inputs = self._sam_images(images=rgb, return_tensors="pt")
        original, resized = inputs["original_sizes"], inputs["reshaped_input_sizes"]
        scale = (resized[0] / original[0]).flip(0).repeat(2).numpy()  # (sx, sy, sx, sy)
        prompts = torch.tensor(boxes * scale, dtype=torch.float32)[None]
        with torch.no_grad():
            out = self._sam(
                pixel_values=inputs["pixel_values"], input_boxes=prompts, multimask_output=False
            )
        masks = self._sam_images.post_process_masks(out.pred_masks, original, resized)[0]
        return masks[:, 0].numpy().astype(bool)


# ----------------------------------------------------------------------------- features


class ClipImageEmbedder:
    """`DetectionEmbedder` on RGB frames: CLIP image features of each detection's crop."""

    def __init__(self, model, image_processor, context_margin: float = 0.1) -> None:
        self._model, self._images = model.eval(), image_processor
        self.context_margin = context_margin

    @classmethod
    def from_pretrained(cls, name: str = "openai/clip-vit-base-patch32") -> ClipImageEmbedder:
        """A CLIP model from the local Hugging Face cache (never downloaded)."""
        from transformers import CLIPImageProcessor, CLIPModel

        try:
            return cls(
                CLIPModel.from_pretrained(name, local_files_only=True),
                CLIPImageProcessor.from_pretrained(name, local_files_only=True),
            )
        except OSError as err:
            raise InputError(f"model {name!r} is not in the local cache: {err}") from None

    def crop(self, rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """The part of `rgb` (H, W, 3) around `mask`'s bounding box, grown by the margin."""
        rows, cols = np.nonzero(mask)
        r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
        dr = int(self.context_margin * (r1 - r0))
        dc = int(self.context_margin * (c1 - c0))
        return rgb[max(r0 - dr, 0) : r1 + dr, max(c0 - dc, 0) : c1 + dc]

    def embed_detections(self, frame: Frame, detections: Sequence[Detection]) -> np.ndarray:
        if frame.rgb is None:
            raise InputError("CLIP features need RGB frames (frame.rgb is None)")
        crops = [self.crop(frame.rgb, d.mask) for d in detections]
        pixels = self._images(images=crops, return_tensors="pt")["pixel_values"]
        with torch.no_grad():
            out = self._model.get_image_features(pixel_values=pixels)
        features = (out if isinstance(out, torch.Tensor) else out.pooler_output).numpy()
        norms = np.linalg.norm(features, axis=1, keepdims=True)
        return (features / np.clip(norms, 1e-12, None)).astype(np.float32)
