"""Feature embeddings of detections, the visual similarity term of multi-view fusion.

In simulation a detection has no pixels worth embedding, so its feature is the text embedding
of what the detector read: label and attributes in words ("brown leather wallet with a zip"),
by the project's offline sentence model (`heven.vlm.offline.embedder.MiniLMEmbedder`, 384-d).
Any `DetectionEmbedder` returning unit-length float32 rows can take its place (on real images,
`heven.agent.perception.real.ClipImageEmbedder`): fusion only compares rows by cosine
similarity.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from heven.core import Detection, Frame
from heven.vlm.offline.embedder import MiniLMEmbedder


@runtime_checkable
class TextEmbedder(Protocol):
    """Unit-length sentence embeddings: `embed(texts)` -> (N, D) float32."""

    def embed(self, texts: Sequence[str]) -> np.ndarray: ...


@runtime_checkable
class DetectionEmbedder(Protocol):
    """Unit-length features of a frame's detections: (N, D) float32, one row per detection."""

    def embed_detections(self, frame: Frame, detections: Sequence[Detection]) -> np.ndarray: ...


def describe(detection: Detection) -> str:
    """A detection in words: colour, material, label and detail, e.g. "red canvas bag with a zip".

    Underscores in labels become spaces ("dining_table" -> "dining table")."""
    attrs = detection.attributes
    words = [attrs.get("color", ""), attrs.get("material", ""), detection.label.replace("_", " ")]
    text = " ".join(word for word in words if word)
    return f"{text} {attrs['detail']}" if attrs.get("detail") else text


class DescriptionEmbedder:
    """A `DetectionEmbedder` that embeds each detection's description (`describe`) as text.

    embedder: any `TextEmbedder`; the default is the offline MiniLM model."""

    def __init__(self, embedder: TextEmbedder | None = None) -> None:
        self._embedder = embedder if embedder is not None else MiniLMEmbedder()

    def embed_detections(self, frame: Frame, detections: Sequence[Detection]) -> np.ndarray:
        vectors = self._embedder.embed([describe(d) for d in detections])
        return np.asarray(vectors, dtype=np.float32)
