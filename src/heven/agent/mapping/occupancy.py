"""An occupancy and traversability map of the floor, built from posed depth frames.

Every valid depth pixel is back-projected through the frame's intrinsics and camera pose into a
world point (metres, z up, the floor at z = 0). The map keeps two kinds of evidence:

- a voxel grid of log-odds over the obstacle band, the heights a robot's body sweeps
  (`floor_band` up to `robot_height + height_margin`): a point in the band is a hit in its
  voxel, and each ray from the camera to its point is sampled every `ray_step` and is a miss in
  the band voxels it crosses (up to one cell short of the point). A frame adds at most one
  hit and one miss to a voxel. A floor cell is occupied when any voxel above it reaches
  `occupied_log_odds`; a few noisy pixels in a doorway are carved away by the rays through it.
  Heights are kept apart so that rays passing over a table top do not clear the top itself.
- a count of frames in which a cell was seen clear: a point on the floor (|z| < `floor_band`),
  a ray sample crossing it below `floor_view_height`, or the robot's own footprint (the robot
  stands there).

A cell is *free* when it was seen clear and it is not occupied, *occupied* as above, and
*known* when it is either. Points at or above `structure_height` (walls, tall cupboards) are
counted per cell too: the *floor plan* (known cells without such structure) keeps tables and
sofas inside their rooms, which is what room segmentation needs. Cells are indexed
(row, col) = (y, x) as in `heven.core.grid`.

The grid starts `initial_extent` metres wide around the first pose and grows (in whole cells,
keeping its alignment) whenever a frame reaches beyond it.

Bad frames are skipped and counted in `stats`: a pose or camera transform that is not finite,
a frame without a single valid depth pixel, or a pose jump farther than `max_pose_jump` from the
previous frame's pose (the jumped-to pose becomes the reference for the next frame). Pixels
that are NaN, infinite, not positive or beyond `max_depth` are ignored and counted.
"""

from __future__ import annotations

import io
import json
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from heven.core import CameraIntrinsics, HevenError, InputError, Observation, Pose2D
from heven.core.grid import FloorGrid
from heven.core.io import write_bytes_atomic

log = logging.getLogger(__name__)

FORMAT_VERSION = 1

# Arrays of the .npz file written by `OccupancyMap.save`.
_SAVED_ARRAYS = ("version", "config", "stats", "origin", "log_odds", "floor_seen", "tall_seen")

# Counters of `OccupancyMap.stats`, all starting at zero.
STAT_KEYS = (
    "frames",
    "integrated",
    "bad_pose",
    "pose_jump",
    "no_valid_depth",
    "invalid_pixels",
)


@dataclass(frozen=True)
class OccupancyConfig:
    """Parameters of the occupancy map (metres unless stated).

    resolution: side of a floor cell and height of a voxel.
    floor_band: points with |z| below it are floor; the obstacle band starts there.
    robot_height: top of the robot's body; 1.25 m for the simulated robot
        (`RobotBodyConfig.top` in heven/world/mjcf.py), which cannot pass under a table top.
    height_margin: the obstacle band ends this far above the robot's top.
    floor_view_height: a ray sample below this height marks its cell seen (None: the band's
        top, so every cell a ray crosses inside the band is observed; lower it to demand a
        view closer to the floor, at the cost of never seeing the cells next to the robot).
    ray_stride: every `ray_stride`-th pixel, in both image directions, casts a carving ray
        (when its depth is valid).
    ray_step: distance between samples along a ray (defaults to `resolution` when None).
    max_depth: pixels reading farther than this are ignored.
    log_odds_hit, log_odds_miss: evidence added per frame by a hit / a miss in a voxel.
    log_odds_min, log_odds_max: clamps, so that a voxel can change its mind.
    occupied_log_odds: a voxel at or above it is occupied (0.85 once needs a second look).
    structure_height: points at or above it mark their cell as structure (a wall).
    structure_frames: frames with such points that make a cell structure.
    robot_radius: the footprint disc marked free under the robot, and the default inflation.
    unknown_clearance: default distance kept from unknown cells by `traversable`; 0 lets the
        robot's centre go anywhere on seen free floor (see `OccupancyMap.traversable`).
    max_pose_jump: a pose farther than this from the previous frame's is a jump.
    initial_extent: side of the grid made around the first pose.
    growth_margin: extra room added beyond what a frame needs when the grid grows.
    """

    resolution: float = 0.05
    floor_band: float = 0.05
    robot_height: float = 1.25
    height_margin: float = 0.1
    floor_view_height: float | None = None
    ray_stride: int = 2
    ray_step: float | None = None
    max_depth: float = 8.0
    log_odds_hit: float = 0.85
    log_odds_miss: float = -0.4
    log_odds_min: float = -2.0
    log_odds_max: float = 3.5
    occupied_log_odds: float = 1.0
    structure_height: float = 1.6
    structure_frames: int = 2
    robot_radius: float = 0.25
    unknown_clearance: float = 0.0
    max_pose_jump: float = 1.0
    initial_extent: float = 8.0
    growth_margin: float = 2.0

    def __post_init__(self) -> None:
        positive = ("resolution", "floor_band", "robot_height", "max_depth", "max_pose_jump")
        for name in positive:
            if not getattr(self, name) > 0:
                raise InputError(f"occupancy config: {name} must be > 0, got {getattr(self, name)}")
        if self.ray_stride < 1 or (self.ray_step is not None and self.ray_step <= 0):
            raise InputError("occupancy config: ray_stride must be >= 1 and ray_step > 0")
        if not (self.log_odds_miss < 0 < self.log_odds_hit):
            raise InputError("occupancy config: log_odds_miss < 0 < log_odds_hit required")
        if not (self.log_odds_min < 0 < self.occupied_log_odds <= self.log_odds_max):
            raise InputError(
                "occupancy config: log_odds_min < 0 < occupied_log_odds <= log_odds_max required"
            )
        if self.robot_radius < 0 or self.unknown_clearance < 0 or self.initial_extent <= 0:
            raise InputError("occupancy config: radii >= 0 and initial_extent > 0 required")

    @property
    def band_top(self) -> float:
        """Top of the obstacle band, metres."""
        return self.robot_height + self.height_margin

    @property
    def layers(self) -> int:
        """Number of voxel layers over the obstacle band."""
        return max(1, math.ceil((self.band_top - self.floor_band) / self.resolution))

    @property
    def floor_view_top(self) -> float:
        """Height below which a ray sample marks its cell seen, metres."""
        return self.band_top if self.floor_view_height is None else self.floor_view_height


@dataclass
class _Evidence:
    """What one frame contributes: flat xy cell indices (into a (H, W) grid) and voxel
    indices (into a (Z, H, W) grid) of the current grid."""

    floor_cells: np.ndarray
    tall_cells: np.ndarray
    hit_voxels: np.ndarray
    miss_voxels: np.ndarray


@dataclass
class OccupancyMap:
    """The map; build it with `OccupancyMap(config)` and feed it `integrate(observation)`.

    log_odds: (Z, H, W) float32 over the obstacle band; floor_seen, tall_seen: (H, W) int32,
    frames in which each cell was seen clear / had a point at structure height; origin: (2,)
    world xy of the grid's lower-left corner.
    """

    config: OccupancyConfig = field(default_factory=OccupancyConfig)
    log_odds: np.ndarray | None = None
    floor_seen: np.ndarray | None = None
    tall_seen: np.ndarray | None = None
    origin: np.ndarray | None = None
    stats: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STAT_KEYS, 0))
    _last_pose: Pose2D | None = field(default=None, init=False, repr=False)
    _rays: dict[CameraIntrinsics, np.ndarray] = field(default_factory=dict, init=False, repr=False)
    _occupied: np.ndarray | None = field(default=None, init=False, repr=False)  # a cache

    # ----------------------------------------------------------------- grid

    @property
    def resolution(self) -> float:
        return self.config.resolution

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the floor grid, (0, 0) before the first frame."""
        return (0, 0) if self.floor_seen is None else self.floor_seen.shape  # type: ignore[return-value]

    def _allocate(self, centre: np.ndarray) -> None:
        res, cells = self.resolution, math.ceil(self.config.initial_extent / self.resolution)
        self.origin = np.floor(centre / res - cells / 2) * res
        self.log_odds = np.zeros((self.config.layers, cells, cells), dtype=np.float32)
        self.floor_seen = np.zeros((cells, cells), dtype=np.int32)
        self.tall_seen = np.zeros((cells, cells), dtype=np.int32)

    def _grow_to(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Pad the grid so that it covers world xy [lo, hi] (both (2,)), plus a margin."""
        res = self.resolution
        h, w = self.shape
        margin = math.ceil(self.config.growth_margin / res)
        first = np.floor((lo - self.origin) / res).astype(int)  # (col, row)
        last = np.floor((hi - self.origin) / res).astype(int)
        before = np.where(first < 0, margin - first, 0)
        after = np.where(last >= (w, h), last - (w, h) + 1 + margin, 0)
        if not (before.any() or after.any()):
            return
        pad_rows, pad_cols = (before[1], after[1]), (before[0], after[0])
        self.log_odds = np.pad(self.log_odds, ((0, 0), pad_rows, pad_cols))
        self.floor_seen = np.pad(self.floor_seen, (pad_rows, pad_cols))
        self.tall_seen = np.pad(self.tall_seen, (pad_rows, pad_cols))
        self.origin = self.origin - before * res
        log.debug("occupancy grid grew to %s cells", self.shape)

    def _cells(self, xy: np.ndarray) -> np.ndarray:
        """World points (N, 2 or 3) inside the grid -> (N,) flat cell indices of their xy
        (truncation is floor for the non-negative offsets of points inside the grid)."""
        col = ((xy[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = ((xy[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return row * self.shape[1] + col

    def _layers(self, z: np.ndarray) -> np.ndarray:
        """(N,) heights inside the band -> (N,) voxel layers times the layer size."""
        layer = ((z - self.config.floor_band) / self.resolution).astype(np.int64)
        return np.minimum(layer, self.config.layers - 1) * (self.shape[0] * self.shape[1])

    # ----------------------------------------------------------------- integration

    def integrate(self, observation: Observation) -> bool:
        """Add one observation's depth; return whether it was used (else it is counted in
        `stats` as a bad frame)."""
        self.stats["frames"] += 1
        frame, pose = observation.frame, observation.pose
        transform = np.asarray(frame.world_from_camera, dtype=float)
        if (
            not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw))
            or transform.shape != (4, 4)
            or not np.isfinite(transform).all()
        ):
            self.stats["bad_pose"] += 1
            return False
        previous, self._last_pose = self._last_pose, pose
        if previous is not None and previous.distance_to(pose) > self.config.max_pose_jump:
            self.stats["pose_jump"] += 1
            log.warning("pose jump of %.2f m, frame skipped", previous.distance_to(pose))
            return False
        points, carving = self._points(observation, transform)
        if points is None:
            self.stats["no_valid_depth"] += 1
            return False
        if self.floor_seen is None:
            self._allocate(pose.xy)
        evidence = self._evidence(points, points[carving], transform[:3, 3], pose)
        self._apply(evidence)
        self.stats["integrated"] += 1
        return True

    def _points(
        self, observation: Observation, transform: np.ndarray
    ) -> tuple[np.ndarray | None, np.ndarray]:
        """World points (N, 3) of the valid pixels (None if there are none) and which of them
        end a carving ray, (N,) bool."""
        frame = observation.frame
        depth = np.asarray(frame.depth, dtype=np.float64)
        intrinsics = frame.intrinsics
        if depth.shape != (intrinsics.height, intrinsics.width):
            raise InputError(
                f"depth of shape {depth.shape} does not match the intrinsics "
                f"({intrinsics.height}, {intrinsics.width})"
            )
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(depth) & (depth > 0) & (depth <= self.config.max_depth)
        self.stats["invalid_pixels"] += int(np.count_nonzero(~valid & ~np.isnan(depth)))
        if not valid.any():
            return None, valid
        stride = self.config.ray_stride
        carving = np.zeros_like(valid)
        carving[::stride, ::stride] = True
        if intrinsics not in self._rays:
            self._rays[intrinsics] = intrinsics.ray_directions()
        rays = self._rays[intrinsics]
        camera_points = rays[valid] * depth[valid][:, None]
        points = camera_points @ transform[:3, :3].T + transform[:3, 3]
        return points, carving[valid]

    def _ray_samples(self, ends: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """Samples (M, 3) along the rays from the camera centre `origin` (3,) to the points
        `ends` (R, 3), every `ray_step` metres, stopping one cell short of each point and where
        a rising ray leaves the band (samples above it carry no evidence)."""
        cfg = self.config
        step = cfg.ray_step or cfg.resolution
        offsets = ends - origin
        lengths = np.linalg.norm(offsets, axis=1)
        reach = lengths - cfg.resolution
        rising = offsets[:, 2] > 0
        to_top = (cfg.band_top - origin[2]) * lengths[rising] / offsets[rising, 2]
        reach[rising] = np.minimum(reach[rising], to_top)
        count = int(np.ceil(reach.max() / step)) if reach.size and reach.max() > 0 else 0
        if count == 0:
            return np.empty((0, 3))
        t = step * np.arange(1, count + 1)  # (K,)
        inside = t[None, :] < reach[:, None]  # (R, K)
        units = offsets / np.maximum(lengths, 1e-9)[:, None]
        ray_index, sample_index = np.nonzero(inside)
        return origin + units[ray_index] * t[sample_index][:, None]

    def _evidence(
        self, points: np.ndarray, ray_ends: np.ndarray, origin: np.ndarray, pose: Pose2D
    ) -> _Evidence:
        """Evidence of world points (N, 3), rays from the camera centre `origin` (3,) to
        `ray_ends` (R, 3), and the robot's footprint at `pose`."""
        cfg = self.config
        samples = self._ray_samples(ray_ends, origin)
        footprint = self._footprint(pose)
        # the samples lie between the camera and the points
        extremes = np.vstack(
            [points[:, :2].min(axis=0), points[:, :2].max(axis=0), origin[:2], footprint]
        )
        self._grow_to(extremes.min(axis=0), extremes.max(axis=0))

        point_cells, sample_cells = self._cells(points), self._cells(samples)
        footprint_cells = self._cells(footprint)
        z, sample_z = points[:, 2], samples[:, 2]
        in_band = (z >= cfg.floor_band) & (z < cfg.band_top)
        sample_in_band = (sample_z >= cfg.floor_band) & (sample_z < cfg.band_top)
        sample_sees = (sample_z < cfg.floor_view_top) & (sample_z > -cfg.floor_band)
        plane = self.shape[0] * self.shape[1]
        footprint_columns = (footprint_cells[:, None] + np.arange(cfg.layers) * plane).ravel()
        return _Evidence(
            floor_cells=np.concatenate(
                [
                    point_cells[np.abs(z) < cfg.floor_band],
                    sample_cells[sample_sees],
                    footprint_cells,
                ]
            ),
            tall_cells=point_cells[z >= cfg.structure_height],
            hit_voxels=point_cells[in_band] + self._layers(z[in_band]),
            miss_voxels=np.concatenate(
                [
                    sample_cells[sample_in_band] + self._layers(sample_z[sample_in_band]),
                    footprint_columns,
                ]
            ),
        )

    def _footprint(self, pose: Pose2D) -> np.ndarray:
        """Centres (N, 2) of the cells whose centres lie within the robot's radius of `pose`."""
        res, radius = self.resolution, self.config.robot_radius
        reach = math.ceil(radius / res) + 1
        centre_cell = np.floor((pose.xy - self.origin) / res)
        offsets = np.arange(-reach, reach + 1)
        gx, gy = np.meshgrid(offsets, offsets)
        cells = centre_cell + np.stack([gx.ravel(), gy.ravel()], axis=1)
        centres = self.origin + (cells + 0.5) * res
        return centres[np.linalg.norm(centres - pose.xy, axis=1) <= radius]

    def _apply(self, evidence: _Evidence) -> None:
        """Fancy-index `+=` adds once per distinct index: one update per voxel per frame."""
        cfg = self.config
        flat = self.log_odds.reshape(-1)
        flat[evidence.miss_voxels] += cfg.log_odds_miss
        flat[evidence.hit_voxels] += cfg.log_odds_hit
        touched = np.concatenate([evidence.miss_voxels, evidence.hit_voxels])
        flat[touched] = np.clip(flat[touched], cfg.log_odds_min, cfg.log_odds_max)
        self.floor_seen.reshape(-1)[evidence.floor_cells] += 1
        self.tall_seen.reshape(-1)[evidence.tall_cells] += 1
        self._occupied = None

    # ----------------------------------------------------------------- masks

    def _require_grid(self) -> None:
        if self.floor_seen is None:
            raise HevenError("the occupancy map is empty: integrate an observation first")

    @property
    def occupied(self) -> np.ndarray:
        """(H, W) bool: some voxel above the cell is occupied."""
        self._require_grid()
        if self._occupied is None or self._occupied.shape != self.shape:
            self._occupied = (self.log_odds >= self.config.occupied_log_odds).any(axis=0)
        return self._occupied

    @property
    def free(self) -> np.ndarray:
        """(H, W) bool: the cell was seen clear and it is not occupied."""
        return (self.floor_seen > 0) & ~self.occupied

    @property
    def known(self) -> np.ndarray:
        """(H, W) bool: free or occupied."""
        return (self.floor_seen > 0) | self.occupied

    @property
    def structure(self) -> np.ndarray:
        """(H, W) bool: cells with points at structure height in enough frames."""
        self._require_grid()
        return self.tall_seen >= self.config.structure_frames

    @property
    def floor_plan(self) -> np.ndarray:
        """(H, W) bool: known cells that are not structure (free floor and low furniture)."""
        return self.known & ~self.structure

    def traversable(
        self, robot_radius: float | None = None, unknown_clearance: float | None = None
    ) -> np.ndarray:
        """(H, W) bool: where the centre of a disc robot may stand.

        A free cell whose centre is farther than `robot_radius` from every occupied cell
        centre and farther than `unknown_clearance` from every unknown cell centre (defaults
        from the config). With the default `unknown_clearance` of 0 the robot's body may overlap
        cells not yet seen: a downward-tilted camera never sees the floor right around the
        robot, so demanding a seen margin would strand it; obstacles there are hits once the
        camera sees them, and a collision reports `blocked`.
        """
        cfg = self.config
        radius = cfg.robot_radius if robot_radius is None else robot_radius
        clearance = cfg.unknown_clearance if unknown_clearance is None else unknown_clearance
        free, occupied = self.free, self.occupied
        result = free & (ndimage.distance_transform_edt(~occupied) * self.resolution > radius)
        if clearance > 0:
            known = free | occupied
            result &= ndimage.distance_transform_edt(known) * self.resolution > clearance
        return result

    def to_floor_grid(
        self, robot_radius: float | None = None, snap_distance: float = 0.3
    ) -> FloorGrid:
        """The traversable cells as a `FloorGrid` (same origin and resolution)."""
        return FloorGrid(
            self.traversable(robot_radius), self.origin, self.resolution, snap_distance
        )

    def explored_fraction(
        self, reference: np.ndarray, origin: np.ndarray, resolution: float
    ) -> float:
        """Fraction of the True cells of a reference mask (H', W') bool, with its own origin
        (2,) and resolution (m), whose centres fall on known cells of this map (0 if the
        reference is empty). E.g. ground-truth free space, for coverage."""
        reference = np.asarray(reference, dtype=bool)
        rows, cols = np.nonzero(reference)
        if rows.size == 0:
            return 0.0
        if self.floor_seen is None:
            return 0.0
        centres = np.asarray(origin, float) + (np.stack([cols, rows], 1) + 0.5) * resolution
        col_row = np.floor((centres - self.origin) / self.resolution).astype(int)
        h, w = self.shape
        inside = (col_row[:, 0] >= 0) & (col_row[:, 0] < w)
        inside &= (col_row[:, 1] >= 0) & (col_row[:, 1] < h)
        known = self.known
        hits = known[col_row[inside, 1], col_row[inside, 0]]
        return float(hits.sum() / rows.size)

    # ----------------------------------------------------------------- persistence

    def save(self, path: str | Path) -> None:
        """Write the map to an .npz file (versioned, atomically)."""
        self._require_grid()
        buffer = io.BytesIO()
        np.savez_compressed(
            buffer,
            version=np.array(FORMAT_VERSION),
            config=np.array(json.dumps(asdict(self.config))),
            stats=np.array(json.dumps(self.stats)),
            origin=self.origin,
            log_odds=self.log_odds,
            floor_seen=self.floor_seen,
            tall_seen=self.tall_seen,
        )
        write_bytes_atomic(path, buffer.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> OccupancyMap:
        """Read a map written by `save`; raise InputError for a missing, foreign or newer
        file."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in _SAVED_ARRAYS}
        except (OSError, KeyError, ValueError) as err:
            raise InputError(f"{path}: not an occupancy map file ({err})") from err
        version = int(arrays["version"])
        if version > FORMAT_VERSION:
            raise InputError(
                f"{path}: occupancy map format {version} is newer than {FORMAT_VERSION}"
            )
        try:
            config = OccupancyConfig(**json.loads(str(arrays["config"])))
        except TypeError as err:
            raise InputError(f"{path}: config: {err}") from err
        return cls(
            config=config,
            log_odds=arrays["log_odds"].astype(np.float32),
            floor_seen=arrays["floor_seen"].astype(np.int32),
            tall_seen=arrays["tall_seen"].astype(np.int32),
            origin=arrays["origin"].astype(float),
            stats=dict.fromkeys(STAT_KEYS, 0) | json.loads(str(arrays["stats"])),
        )
