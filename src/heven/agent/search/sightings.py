"""Candidates of the target category in an observation, located in the world.

A detection whose label is the target category (and whose score is high enough) is a
candidate; its position, xy and height z in metres, is the middle of its back-projected mask
pixels: halfway between their 10th and 90th percentiles along each axis. (Their median leans
towards the camera: the near side of an object takes more pixels; the percentiles drop the
stray pixels at the mask's edge.)
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from heven.agent.perception import backproject
from heven.core import ObjectView, Observation


@dataclass(frozen=True)
class Sighting:
    """A candidate: where it is (xy (2,) and height z, m), what the detector read, when, and
    where the camera saw it from (xy (2,), m)."""

    xy: np.ndarray
    label: str
    attributes: dict[str, str] = field(default_factory=dict)
    score: float = 0.0
    time: float = 0.0
    z: float = 0.0
    seen_from: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def view(self) -> ObjectView:
        return ObjectView(self.label, dict(self.attributes))


def sightings(observation: Observation, category: str | None, min_score: float) -> list[Sighting]:
    """Candidates of `category` (any label for None) in `observation`, best score first."""
    frame = observation.frame
    found = []
    for detection in observation.detections:
        if (category is not None and detection.label != category) or detection.score < min_score:
            continue
        points = backproject(detection.mask, frame.depth, frame.intrinsics, frame.world_from_camera)
        if len(points) == 0:
            continue
        low, high = np.percentile(points, [10.0, 90.0], axis=0)
        middle = (low + high) / 2.0
        found.append(
            Sighting(
                middle[:2],
                detection.label,
                dict(detection.attributes),
                detection.score,
                frame.time,
                float(middle[2]),
                np.asarray(frame.world_from_camera, dtype=float)[:2, 3],
            )
        )
    return sorted(found, key=lambda s: -s.score)


def merge(views: list[Sighting]) -> Sighting:
    """One sighting from several views (N >= 1) of an object: the majority label (ties: the
    first seen), each attribute's majority value among the views that read it, the mean
    position."""
    labels = Counter(v.label for v in views)
    label = max(labels, key=lambda name: (labels[name], -_first(views, name)))
    attributes = {}
    for key in sorted({k for v in views for k in v.attributes}):
        values = Counter(v.attributes[key] for v in views if key in v.attributes)
        attributes[key] = values.most_common(1)[0][0]
    xy = _centre(views)
    z = float(np.mean([v.z for v in views]))
    score = max(v.score for v in views)
    return Sighting(xy, label, attributes, score, views[-1].time, z, views[0].seen_from)


def group(views: list[Sighting], radius: float) -> list[list[Sighting]]:
    """Views of distinct objects apart, largest groups first. Frame by frame (views of one
    frame are of distinct objects: the detector's masks), each view, best score first, joins
    the nearest group within `radius` m of its mean that no view of its frame joined yet, else
    starts one."""
    groups: list[list[Sighting]] = []
    ordered = sorted(views, key=lambda v: (v.time, -v.score))
    for _, frame in itertools.groupby(ordered, key=lambda v: v.time):
        taken: set[int] = set()
        for view in frame:
            distances = [
                (float(np.linalg.norm(_centre(g) - view.xy)), i)
                for i, g in enumerate(groups)
                if i not in taken
            ]
            near = [(d, i) for d, i in distances if d <= radius]
            if near:
                index = min(near)[1]
                groups[index].append(view)
            else:
                index = len(groups)
                groups.append([view])
            taken.add(index)
    return sorted(groups, key=len, reverse=True)


def _centre(views: list[Sighting]) -> np.ndarray:
    return np.mean([v.xy for v in views], axis=0)


def _first(views: list[Sighting], label: str) -> int:
    return next(i for i, v in enumerate(views) if v.label == label)
