"""Multi-view fusion of detections into a map of 3D objects (ConceptGraphs-style).

For each observation, every detection is back-projected into world points, filtered and boxed
(`backproject`), embedded (`embedding`), then associated with the map object that maximises

    similarity = spatial_weight * spatial + feature_weight * feature

where `spatial` is the fraction of the detection's points lying within `overlap_radius` of the
object's points and `feature` the cosine similarity of the detection's embedding with the
object's mean embedding. If the best similarity reaches `association_threshold` (and spatial
overlap is at least `min_spatial`) the detection is fused into that object, else it starts a
new one. After each observation, objects touched by it are merged with any other object whose
box coincides with theirs (IoU >= `merge_iou`) or whose points coincide with theirs (each
`twin_overlap` within a voxel of the other's): a view labelled "dresser" of a side table and
the side table are one object, whatever the labels say; or whose box, both grown by
`merge_margin`, overlaps theirs by `merge_overlap` of the smaller volume (or whose points do,
the smaller's near the other's) while their features agree by `merge_similarity` (two partial
views of one desk become one object; a book on a shelf stays a book and a shelf because their
features disagree and their boxes do not coincide). An object enters `objects()` only after
`min_detections` views.

Each object keeps label votes and attribute votes (summed detection scores), a box fitted to
its voxel-downsampled points, its mean feature, its number of views and a confidence (mean
score times the share of votes for its label). Bad inputs are skipped and counted in `stats`:
empty masks, masks of the wrong shape, masks with no valid depth, detections with too few
points, frames with a non-finite pose, and frames whose pose jumps more than `max_pose_jump`
from the previous one (odometry failure: the detections would be misplaced).

Files: `save(path)` writes `path` (JSON, format "heven-object-map", version 1) and the arrays
(features, points) beside it in `path.with_suffix(".npz")`, both atomically.
"""

from __future__ import annotations

import io
import json
import logging
import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from heven.agent.perception.backproject import (
    BoxEstimateConfig,
    backproject,
    fit_box,
    largest_clusters,
    thinned,
)
from heven.agent.perception.boxes import box_iou, grown, overlap_ratio
from heven.agent.perception.embedding import DescriptionEmbedder, DetectionEmbedder
from heven.core import Box3D, Detection, Frame, InputError, Observation
from heven.core.io import write_bytes_atomic

log = logging.getLogger(__name__)

MAP_FORMAT = "heven-object-map"
MAP_VERSION = 1

# An object's point index (k-d tree) is rebuilt once its points outnumber the indexed ones by
# this factor; until then the indexed subset stands for the object (fusing seldom adds much).
_TREE_GROWTH = 1.25
# Voxel indices are packed 21 bits per axis into one int64 key: +-2^20 voxels per axis.
_VOXEL_OFFSET = 1 << 20


@dataclass(frozen=True, slots=True)
class FusionConfig:
    """Association, merging and bookkeeping of the object map (metres unless stated).

    voxel_size: points kept per object are averaged per voxel of this side.
    max_points_per_detection: larger masks are subsampled evenly to this many pixels.
    overlap_radius: a detection point counts as overlapping an object within this distance.
    spatial_weight / feature_weight / association_threshold / min_spatial: the association
        rule of the module docstring.
    merge_iou: box IoU at which two objects merge whatever their labels (a mislabelled view).
    twin_overlap: two objects also merge whatever their labels when this fraction of each
        one's points lies within a voxel of the other's (views of one surface, two labels).
    merge_overlap / merge_similarity / merge_margin: two objects whose features agree by
        merge_similarity (cosine) merge when their boxes, grown by merge_margin on every side,
        overlap by merge_overlap of the smaller volume, or when merge_overlap of the smaller
        one's points lie within overlap_radius of the other's.
    min_detections: views an object needs before it is reported.
    max_pose_jump: a frame whose pose moved more than this since the previous observation is
        not fused (the jump is counted).
    """

    box: BoxEstimateConfig = field(default_factory=BoxEstimateConfig)
    voxel_size: float = 0.025
    max_points_per_detection: int = 800
    overlap_radius: float = 0.08
    spatial_weight: float = 1.0
    feature_weight: float = 1.0
    association_threshold: float = 1.4
    min_spatial: float = 0.2
    merge_iou: float = 0.5
    twin_overlap: float = 0.7
    merge_overlap: float = 0.5
    merge_similarity: float = 0.7
    merge_margin: float = 0.05
    min_detections: int = 2
    max_pose_jump: float = 1.0

    def __post_init__(self) -> None:
        positive = (self.voxel_size, self.overlap_radius, self.max_pose_jump)
        if min(positive) <= 0 or self.max_points_per_detection < 1 or self.min_detections < 1:
            raise InputError(f"fusion sizes, radii and counts must be positive: {self}")
        fractions = (self.merge_iou, self.merge_overlap, self.min_spatial)
        if not 0.0 < self.twin_overlap <= 1.0:
            raise InputError(f"twin_overlap must lie in (0, 1]: {self}")
        if not all(0.0 <= f <= 1.0 for f in fractions) or self.merge_margin < 0:
            raise InputError(f"merge fractions and min_spatial lie in [0, 1], margin >= 0: {self}")

    @classmethod
    def from_dict(cls, data: dict) -> FusionConfig:
        """The inverse of `dataclasses.asdict`; InputError on unknown fields."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(f"unknown fusion config field {unknown[0]!r}")
        values = dict(data)
        if "box" in values:
            values["box"] = BoxEstimateConfig(**values["box"])
        return cls(**values)


@dataclass
class FusionStats:
    """Counters of what `ObjectMap.integrate` did and what it skipped."""

    frames: int = 0
    detections: int = 0
    fused: int = 0
    created: int = 0
    merged: int = 0
    empty_masks: int = 0
    bad_masks: int = 0
    no_depth: int = 0
    too_few_points: int = 0
    bad_poses: int = 0
    pose_jumps: int = 0


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """Mean point per occupied voxel of side `voxel`: (N, 3) -> (M, 3) float32, M <= N."""
    if len(points) == 0:
        return np.zeros((0, 3), np.float32)
    cells = np.floor(points / voxel).astype(np.int64) + _VOXEL_OFFSET
    keys = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]
    _, inverse = np.unique(keys, return_inverse=True)
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse)
    sums = [np.bincount(inverse, weights=points[:, axis]) for axis in range(3)]
    return (np.column_stack(sums) / counts[:, None]).astype(np.float32)


def _unit(vector: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 0.0 else vector


@dataclass
class MapObject:
    """One fused object.

    label_votes: summed detection score per label; attribute_votes: per attribute key, summed
    score per value. feature_sum: (D,) sum of the views' unit features. points: (M, 3) float32
    voxel-downsampled world points seen of it. box: fitted to `points`.
    """

    id: int
    box: Box3D
    points: np.ndarray
    feature_sum: np.ndarray
    label_votes: dict[str, float] = field(default_factory=dict)
    attribute_votes: dict[str, dict[str, float]] = field(default_factory=dict)
    n_views: int = 0
    score_sum: float = 0.0

    @property
    def label(self) -> str:
        """The label with the most votes (ties: alphabetical)."""
        return min(self.label_votes, key=lambda lab: (-self.label_votes[lab], lab))

    @property
    def attributes(self) -> dict[str, str]:
        """Per attribute key, the value with the most votes."""
        return {
            key: min(votes, key=lambda v: (-votes[v], v))
            for key, votes in sorted(self.attribute_votes.items())
        }

    @property
    def feature(self) -> np.ndarray:
        """(D,) float32 unit mean feature of the views."""
        return _unit(self.feature_sum).astype(np.float32)

    @property
    def confidence(self) -> float:
        """Mean detection score times the share of votes that went to `label`, in [0, 1]."""
        total = sum(self.label_votes.values())
        if self.n_views == 0 or total <= 0.0:
            return 0.0
        return (self.score_sum / self.n_views) * (self.label_votes[self.label] / total)

    def add_votes(self, label: str, attributes: dict[str, str], score: float) -> None:
        self.label_votes[label] = self.label_votes.get(label, 0.0) + score
        for key, value in attributes.items():
            votes = self.attribute_votes.setdefault(key, {})
            votes[value] = votes.get(value, 0.0) + score
        self.n_views += 1
        self.score_sum += score

    def absorb(self, other: MapObject) -> None:
        """Take over `other`'s votes, views and feature (points are combined by the map)."""
        for label, votes in other.label_votes.items():
            self.label_votes[label] = self.label_votes.get(label, 0.0) + votes
        for key, values in other.attribute_votes.items():
            mine = self.attribute_votes.setdefault(key, {})
            for value, votes in values.items():
                mine[value] = mine.get(value, 0.0) + votes
        self.n_views += other.n_views
        self.score_sum += other.score_sum
        self.feature_sum = self.feature_sum + other.feature_sum


@dataclass(frozen=True, slots=True)
class _Seen:
    """A usable detection of the current frame: its filtered, downsampled points and feature."""

    detection: Detection
    points: np.ndarray
    feature: np.ndarray


class ObjectMap:
    """The fused 3D objects of everything observed so far.

    embedder: features of detections; default the offline text embedder of descriptions
    (loaded on first use, so loading a saved map does not load the model).
    """

    def __init__(
        self, config: FusionConfig | None = None, embedder: DetectionEmbedder | None = None
    ) -> None:
        self.config = config or FusionConfig()
        self.stats = FusionStats()
        self._embedder = embedder
        self._objects: dict[int, MapObject] = {}
        self._trees: dict[int, cKDTree] = {}  # per object id, built on demand
        self._bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # per object id, (3,) x 2
        self._stale: set[int] = set()  # ids of objects whose box must be refitted
        self._next_id = 1
        self._last_xy: tuple[float, float] | None = None

    # ------------------------------------------------------------------ queries

    def objects(self) -> list[MapObject]:
        """Objects seen at least `min_detections` times, by id."""
        return [o for o in self.all_objects() if o.n_views >= self.config.min_detections]

    def all_objects(self) -> list[MapObject]:
        """Every object, including those seen fewer than `min_detections` times, by id.
        (Boxes are refitted to new points when the map is queried.)"""
        return [self._fitted(self._objects[i]) for i in sorted(self._objects)]

    def _fitted(self, obj: MapObject) -> MapObject:
        """`obj` with its box fitted to its current points."""
        if obj.id in self._stale:
            obj.box = fit_box(obj.points, self.config.box)
            self._stale.discard(obj.id)
        return obj

    def __len__(self) -> int:
        return len(self.objects())

    # ------------------------------------------------------------------ integration

    def integrate(self, observation: Observation) -> None:
        """Fuse one observation's detections into the map (see the module docstring)."""
        self.stats.frames += 1
        frame = observation.frame
        if not self._pose_ok(observation):
            return
        self.stats.detections += len(observation.detections)
        seen = self._prepare(frame, observation.detections)
        touched = {self._associate(item) for item in seen}
        self._merge(touched)

    def _pose_ok(self, observation: Observation) -> bool:
        pose, transform = observation.pose, np.asarray(observation.frame.world_from_camera)
        finite = all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw))
        if not finite or transform.shape != (4, 4) or not np.all(np.isfinite(transform)):
            self.stats.bad_poses += 1
            log.debug("frame at t=%.2f skipped: non-finite pose", observation.time)
            return False
        last, self._last_xy = self._last_xy, (pose.x, pose.y)
        if last is not None and math.dist(last, self._last_xy) > self.config.max_pose_jump:
            self.stats.pose_jumps += 1
            log.debug("frame at t=%.2f skipped: pose jumped", observation.time)
            return False
        return True

    def _usable_points(self, frame: Frame, detection: Detection) -> np.ndarray | None:
        mask = np.asarray(detection.mask)
        if mask.shape != frame.depth.shape:
            self.stats.bad_masks += 1
            return None
        if not mask.any():
            self.stats.empty_masks += 1
            return None
        mask = thinned(mask, self.config.max_points_per_detection)
        points = backproject(mask, frame.depth, frame.intrinsics, frame.world_from_camera)
        if len(points) == 0:
            self.stats.no_depth += 1
            return None
        points = largest_clusters(points, self.config.box)
        if len(points) < self.config.box.min_points:
            self.stats.too_few_points += 1
            return None
        return points

    def _prepare(self, frame: Frame, detections: tuple[Detection, ...]) -> list[_Seen]:
        usable = []
        for detection in detections:
            points = self._usable_points(frame, detection)
            if points is not None:
                usable.append((detection, voxel_downsample(points, self.config.voxel_size)))
        if not usable:
            return []
        features = self._feature_model().embed_detections(frame, [u[0] for u in usable])
        return [
            _Seen(det, pts, _unit(np.asarray(feat, dtype=np.float32)))
            for (det, pts), feat in zip(usable, features, strict=True)
        ]

    def _feature_model(self) -> DetectionEmbedder:
        if self._embedder is None:
            self._embedder = DescriptionEmbedder()
        return self._embedder

    def _spatial(self, points: np.ndarray, obj: MapObject, radius: float | None = None) -> float:
        """Fraction of `points` (N, 3) within `radius` (default overlap_radius) of the object's
        points."""
        tree = self._trees.get(obj.id)
        if tree is None or tree.n * _TREE_GROWTH < len(obj.points):
            tree = self._trees[obj.id] = cKDTree(obj.points)
        bound = self.config.overlap_radius if radius is None else radius
        distances, _ = tree.query(points, k=1, distance_upper_bound=bound)
        return float(np.mean(np.isfinite(distances)))

    def _near(self, points: np.ndarray, margin: float) -> list[MapObject]:
        """Objects whose points' axis-aligned bounds come within `margin` of those of `points`."""
        if not self._objects:
            return []
        low, high = points.min(axis=0) - margin, points.max(axis=0) + margin
        ids = list(self._bounds)
        lows, highs = (np.array([self._bounds[i][k] for i in ids]) for k in (0, 1))
        hits = np.all(lows <= high, axis=1) & np.all(highs >= low, axis=1)
        return [self._objects[ids[k]] for k in np.flatnonzero(hits)]

    def _associate(self, seen: _Seen) -> int:
        cfg = self.config
        best, best_score = None, -math.inf
        for obj in self._near(seen.points, cfg.overlap_radius):
            spatial = self._spatial(seen.points, obj)
            if spatial < cfg.min_spatial:
                continue
            feature = float(seen.feature @ obj.feature)
            score = cfg.spatial_weight * spatial + cfg.feature_weight * feature
            if score > best_score:
                best, best_score = obj, score
        detection = seen.detection
        if best is None or best_score < cfg.association_threshold:
            best = MapObject(
                id=self._next_id,
                box=fit_box(seen.points, self.config.box),
                points=seen.points,
                feature_sum=np.zeros_like(seen.feature),
            )
            self._add(best)
            self._next_id += 1
            self.stats.created += 1
        else:
            self._set_points(best, np.vstack([best.points, seen.points]))
            self.stats.fused += 1
        best.feature_sum = best.feature_sum + seen.feature
        best.add_votes(detection.label, dict(detection.attributes), float(detection.score))
        return best.id

    def _set_points(self, obj: MapObject, points: np.ndarray) -> None:
        obj.points = voxel_downsample(points, self.config.voxel_size)
        self._bounds[obj.id] = (obj.points.min(axis=0), obj.points.max(axis=0))
        self._stale.add(obj.id)

    def _add(self, obj: MapObject) -> None:
        self._objects[obj.id] = obj
        self._bounds[obj.id] = (obj.points.min(axis=0), obj.points.max(axis=0))

    def _remove(self, object_id: int) -> None:
        del self._objects[object_id]
        for cache in (self._trees, self._bounds):
            cache.pop(object_id, None)
        self._stale.discard(object_id)

    def _merge(self, touched: set[int]) -> None:
        """Merge each touched object with every object it should merge with (`_same`)."""
        pending = sorted(touched)
        while pending:
            obj = self._objects.get(pending.pop())
            if obj is None:
                continue
            for other in self._near(obj.points, self.config.merge_margin):
                if other.id != obj.id and self._same(obj, other):
                    keep, gone = (obj, other) if obj.id < other.id else (other, obj)
                    keep.absorb(gone)
                    self._set_points(keep, np.vstack([keep.points, gone.points]))
                    self._remove(gone.id)
                    self.stats.merged += 1
                    pending.append(keep.id)
                    break

    def _same(self, a: MapObject, b: MapObject) -> bool:
        """Whether two objects are one: their boxes coincide (IoU >= merge_iou) or their points
        do (twins) whatever their labels, or their features agree and they overlap: their boxes
        grown by merge_margin, or the points of the smaller one near the other's."""
        cfg = self.config
        box_a, box_b = self._fitted(a).box, self._fitted(b).box
        if box_iou(box_a, box_b) >= cfg.merge_iou or self._twins(a, b):
            return True
        if float(a.feature @ b.feature) < cfg.merge_similarity:
            return False
        grown_a, grown_b = grown(box_a, cfg.merge_margin), grown(box_b, cfg.merge_margin)
        if overlap_ratio(grown_a, grown_b) >= cfg.merge_overlap:
            return True
        smaller, larger = (a, b) if len(a.points) <= len(b.points) else (b, a)
        return self._spatial(smaller.points, larger) >= cfg.merge_overlap

    def _twins(self, a: MapObject, b: MapObject) -> bool:
        """Whether twin_overlap of each object's points lie within a voxel of the other's."""
        cfg = self.config
        if (
            max(len(a.points), len(b.points))
            > len(min(a.points, b.points, key=len)) / cfg.twin_overlap
        ):
            return False  # one is too much larger to be covered by the other
        voxel = cfg.voxel_size
        return (
            self._spatial(a.points, b, voxel) >= cfg.twin_overlap
            and self._spatial(b.points, a, voxel) >= cfg.twin_overlap
        )

    # ------------------------------------------------------------------ persistence

    def _serialize(self) -> tuple[bytes, bytes]:
        """The JSON document and the npz arrays of the whole map."""
        objects = self.all_objects()
        counts = [len(o.points) for o in objects]
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        features = [o.feature_sum for o in objects]
        points = [o.points for o in objects]
        arrays = {
            "feature_sums": np.array(features, np.float32) if objects else np.zeros((0, 0)),
            "points": np.vstack(points).astype(np.float32) if objects else np.zeros((0, 3)),
            "point_offsets": offsets,
        }
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        document = {
            "format": MAP_FORMAT,
            "version": MAP_VERSION,
            "config": asdict(self.config),
            "stats": asdict(self.stats),
            "next_id": self._next_id,
            "objects": [
                {
                    "id": o.id,
                    "label": o.label,
                    "box": o.box.to_dict(),
                    "n_views": o.n_views,
                    "score_sum": o.score_sum,
                    "confidence": o.confidence,
                    "label_votes": o.label_votes,
                    "attribute_votes": o.attribute_votes,
                }
                for o in objects
            ],
        }
        return (json.dumps(document, indent=1) + "\n").encode("utf-8"), buffer.getvalue()

    def size_bytes(self) -> int:
        """Bytes the map takes on disk (JSON plus compressed arrays)."""
        document, arrays = self._serialize()
        return len(document) + len(arrays)

    def save(self, path: str | os.PathLike) -> None:
        """Write the map to `path` (JSON) and `path` with suffix .npz, atomically."""
        path = Path(path)
        document, arrays = self._serialize()
        write_bytes_atomic(path.with_suffix(".npz"), arrays)
        write_bytes_atomic(path, document)

    @classmethod
    def load(cls, path: str | os.PathLike, embedder: DetectionEmbedder | None = None) -> ObjectMap:
        """Read a map written by `save`; InputError naming the file and the problem."""
        path = Path(path)
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
            with np.load(path.with_suffix(".npz")) as npz:
                arrays = {name: npz[name] for name in npz.files}
        except (OSError, ValueError) as err:
            raise InputError(f"{path}: cannot read object map: {err}") from None
        if not isinstance(document, dict) or document.get("format") != MAP_FORMAT:
            raise InputError(f"{path}: format: not a {MAP_FORMAT} file")
        if document.get("version") != MAP_VERSION:
            raise InputError(f"{path}: version: {document.get('version')!r} is not {MAP_VERSION}")
        try:
            result = cls(FusionConfig.from_dict(document["config"]), embedder)
            result.stats = FusionStats(**document["stats"])
            result._next_id = int(document["next_id"])
            offsets = arrays["point_offsets"]
            for index, entry in enumerate(document["objects"]):
                box = entry["box"]
                obj = MapObject(
                    id=int(entry["id"]),
                    box=Box3D(tuple(box["center"]), tuple(box["size"]), float(box["yaw"])),
                    points=arrays["points"][offsets[index] : offsets[index + 1]],
                    feature_sum=arrays["feature_sums"][index],
                    label_votes={k: float(v) for k, v in entry["label_votes"].items()},
                    attribute_votes=entry["attribute_votes"],
                    n_views=int(entry["n_views"]),
                    score_sum=float(entry["score_sum"]),
                )
                result._add(obj)
        except (KeyError, TypeError, IndexError) as err:
            raise InputError(f"{path}: malformed object map: {err!r}") from None
        return result
