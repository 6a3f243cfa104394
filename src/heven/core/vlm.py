"""The VLM protocol and its value types (paper Sec. 3.2-3.3).

Every operation returns its result together with a `Usage` (tokens, images, latency). A call
never raises for a model or network failure: it returns a result whose `error` says why, and
the caller falls back to the prior it has (the last scores, or uniform).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True, slots=True)
class Usage:
    """What one operation cost: tokens sent and received, images sent, latency in seconds."""

    input_tokens: int = 0
    output_tokens: int = 0
    images: int = 0
    latency_s: float = 0.0

    def __add__(self, other: Usage) -> Usage:
        return Usage(
            self.input_tokens + other.input_tokens,
            self.output_tokens + other.output_tokens,
            self.images + other.images,
            self.latency_s + other.latency_s,
        )

    def to_dict(self) -> dict[str, int | float]:
        return {
            "input_tokens": self.input_tokens,
            "output_tokens": self.output_tokens,
            "images": self.images,
            "latency_s": self.latency_s,
        }


@dataclass(frozen=True, slots=True)
class VLMImage:
    """An encoded image (PNG or JPEG bytes) with its size in pixels, for a VLM prompt."""

    data: bytes
    width: int
    height: int
    media_type: str = "image/png"

    @classmethod
    def from_rgb(cls, rgb: np.ndarray) -> VLMImage:
        """Encode an (H, W, 3) uint8 array as PNG."""
        rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"expected an (H, W, 3) image, got shape {rgb.shape}")
        height, width = rgb.shape[:2]
        rows = np.concatenate([np.zeros((height, 1), np.uint8), rgb.reshape(height, -1)], axis=1)

        def chunk(tag: bytes, body: bytes) -> bytes:
            crc = zlib.crc32(tag + body) & 0xFFFFFFFF
            return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", crc)

        header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
        png = (
            b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
            + chunk(b"IEND", b"")
        )
        return cls(png, width, height, "image/png")


@dataclass(frozen=True, slots=True)
class Candidate:
    """A node offered for scoring: its id and its text (a caption, or a pillar's key entity and
    members), optionally with images of it."""

    id: str
    text: str
    images: tuple[VLMImage, ...] = ()


@dataclass(frozen=True, slots=True)
class ObjectView:
    """An observed object to verify: the detector's label and the attributes it could read
    (possibly partial), optionally a crop of it."""

    label: str
    attributes: Mapping[str, str] = field(default_factory=dict)
    crop: VLMImage | None = None


@dataclass(frozen=True, slots=True)
class ParsedQuery:
    """A query's target category (open vocabulary) and visual attributes, e.g.
    {"color": "brown", "material": "leather", "detail": "with a zip"}."""

    text: str
    category: str
    attributes: Mapping[str, str] = field(default_factory=dict)
    usage: Usage = Usage()
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


@dataclass(frozen=True, slots=True)
class Scores:
    """Probability of finding the target in each offered candidate, summing to 1.

    On failure `scores` is empty and `error` says why; `repairs` lists what was fixed in the
    model's answer (unknown ids dropped, missing candidates filled, bad values replaced).
    """

    scores: Mapping[str, float]
    usage: Usage = Usage()
    error: str | None = None
    repairs: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.error is None


@dataclass(frozen=True, slots=True)
class Verification:
    """Whether an observed object is the queried target instance, with a confidence in [0, 1]."""

    is_target: bool
    confidence: float
    usage: Usage = Usage()
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def listing(items: Sequence[str], limit: int) -> str:
    """How a text for the VLM lists items: the first `limit` joined by ", ", then how many were
    left out ("mug, book and 2 more")."""
    text = ", ".join(items[:limit])
    return text + f" and {len(items) - limit} more" if len(items) > limit else text


@dataclass(frozen=True, slots=True)
class Caption:
    """A short caption summarizing an area's furniture or a room's areas."""

    text: str
    usage: Usage = Usage()
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


@runtime_checkable
class VLM(Protocol):
    """The reasoning HEVEN asks of a vision-language model. No method raises for a model or
    network failure; each returns a result with `error` set instead."""

    def parse_query(self, query: str) -> ParsedQuery: ...

    def score(self, query: str, candidates: Sequence[Candidate]) -> Scores: ...

    def verify(self, query: str, view: ObjectView) -> Verification: ...

    def caption(self, children: Sequence[str]) -> Caption: ...
