"""Candidates of the target category in an observation, located in the world.

A detection whose label is the target category (and whose score is high enough) is a
candidate; its position is the median of its back-projected mask pixels, xy in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from heven.agent.perception import backproject
from heven.core import ObjectView, Observation


@dataclass(frozen=True)
class Sighting:
    """A candidate: where it is (xy (2,), m), what the detector read, and when."""

    xy: np.ndarray
    label: str
    attributes: dict[str, str] = field(default_factory=dict)
    score: float = 0.0
    time: float = 0.0

    def view(self) -> ObjectView:
        return ObjectView(self.label, dict(self.attributes))


def sightings(observation: Observation, category: str, min_score: float) -> list[Sighting]:
    """Candidates of `category` in `observation`, best detection score first."""
    frame = observation.frame
    found = []
    for detection in observation.detections:
        if detection.label != category or detection.score < min_score:
            continue
        points = backproject(detection.mask, frame.depth, frame.intrinsics, frame.world_from_camera)
        if len(points) == 0:
            continue
        xy = np.median(points[:, :2], axis=0)
        found.append(
            Sighting(xy, detection.label, dict(detection.attributes), detection.score, frame.time)
        )
    return sorted(found, key=lambda s: -s.score)
