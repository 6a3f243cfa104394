"""The simulated open-vocabulary detector: Grounding SAM's behaviour over ground-truth instances.

For each visible piece of furniture or small object (walls and the floor are not prompted
for), the detector reads the frame's instance image and returns a `core.Detection`:

- detection: with probability `max_recall * sigmoid(recall_slope * ln(n / recall_half_pixels))`
  for an element covering n visible pixels, 0 below `min_pixels`. With the default 128 x 96
  camera (f = 64 px), a watch (8 x 5 x 4 cm) on a table covers ~8 px at 1 m (found 4 times
  in 5) and 0-1 px at 4 m (found at most 1 time in 30); a dining table covers hundreds of
  pixels from anywhere in its room. docs/detector.md gives the measured curve;
- mask: exactly the element's visible pixels, so occluded and out-of-view parts are not seen;
- label: the element's category, replaced with probability `object_confusion` (small objects)
  or `furniture_confusion` (furniture) by a similar category from `CONFUSIONS`, uniformly;
- attributes: each of colour, material and detail is read with probability
  `1 / (1 + (d / d50) ** attribute_slope)` at median mask depth d (d50 per key: colour is
  legible from farther than material, material from farther than a detail). An unread key is
  absent, never guessed; a read colour is wrong with probability `wrong_color_rate`;
- score: `score_floor + (score_ceiling - score_floor) * sigmoid(...)` (the same logistic in
  pixel count as recall) plus Gaussian noise, clipped to [0.01, 0.99].

Detections carry the label, score, mask and attributes only: no instance id, no scene id. All
draws come from one `numpy.random.Generator` seeded by `DetectorConfig.seed`, in instance-id
order, so a run is reproducible frame for frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heven.core import Detection, Frame, InputError
from heven.world.scene import Scene
from heven.world.sensor import InstanceImage

#: Categories an open-vocabulary detector mixes up, each with what it may be taken for.
#: Targets as in the brief (wallet/cellphone, bag/backpack, ...), clutter that shares a shape,
#: and furniture of the same build (tables, seats, chests of drawers).
CONFUSIONS: dict[str, tuple[str, ...]] = {
    # target categories
    "wallet": ("cellphone",),
    "cellphone": ("wallet", "remote_control"),
    "bag": ("backpack",),
    "backpack": ("bag",),
    "hat": ("bowl",),
    "book": ("newspaper", "box"),
    "laptop": ("book",),
    "camera": ("alarm_clock",),
    "watch": ("alarm_clock",),
    "keys": ("remote_control",),
    # clutter
    "mug": ("cup",),
    "cup": ("mug",),
    "bowl": ("plate",),
    "plate": ("bowl",),
    "pen": ("pencil",),
    "pencil": ("pen",),
    "salt_shaker": ("pepper_shaker",),
    "pepper_shaker": ("salt_shaker",),
    "bottle": ("wine_bottle", "spray_bottle"),
    "wine_bottle": ("bottle",),
    "soap_bottle": ("spray_bottle", "bottle"),
    "spray_bottle": ("soap_bottle", "bottle"),
    "remote_control": ("cellphone",),
    "pot": ("pan",),
    "pan": ("pot",),
    "newspaper": ("book",),
    "tissue_box": ("box",),
    "box": ("tissue_box",),
    "vase": ("bottle",),
    # furniture
    "side_table": ("dresser", "coffee_table"),
    "dresser": ("side_table",),
    "coffee_table": ("side_table",),
    "sofa": ("armchair",),
    "armchair": ("sofa",),
    "desk": ("dining_table",),
    "dining_table": ("desk",),
    "tv_stand": ("dresser",),
}

#: Colours a wrong colour reading is drawn from.
COLOURS: tuple[str, ...] = (
    "black", "white", "grey", "silver", "brown", "beige", "red", "orange", "yellow",
    "green", "blue", "navy blue", "purple", "pink", "gold",
)  # fmt: skip

#: Element kinds the detector is prompted for (walls and floor are not objects).
DETECTED_KINDS = ("furniture", "object")


@dataclass(frozen=True, slots=True)
class DetectorConfig:
    """Rates of the simulated detector (module docstring gives the formulas).

    recall_half_pixels: visible pixels at which recall is half of `max_recall`.
    recall_slope: logistic slope per unit of ln(pixel count); larger is a sharper threshold.
    max_recall: recall of a large, fully visible element (a real detector misses some).
    min_pixels: elements covering fewer pixels are never detected.
    object_confusion / furniture_confusion: probability that a category with an entry in
        `CONFUSIONS` is labelled as one of its look-alikes.
    color_half_distance / material_half_distance / detail_half_distance: median mask depth (m)
        at which that attribute is read half of the time; other attribute keys are never read.
    attribute_slope: exponent of the distance falloff of attribute reading.
    wrong_color_rate: probability that a colour that is read is a wrong one.
    score_floor / score_ceiling: score range of the faintest and the clearest detections.
    score_noise: standard deviation of the Gaussian noise added to scores.
    seed: seed of the detector's random generator.
    """

    recall_half_pixels: float = 4.0
    recall_slope: float = 2.5
    max_recall: float = 0.97
    min_pixels: int = 1
    object_confusion: float = 0.08
    furniture_confusion: float = 0.03
    color_half_distance: float = 4.0
    material_half_distance: float = 2.5
    detail_half_distance: float = 1.5
    attribute_slope: float = 4.0
    wrong_color_rate: float = 0.03
    score_floor: float = 0.25
    score_ceiling: float = 0.95
    score_noise: float = 0.05
    seed: int = 0

    def __post_init__(self) -> None:
        if self.recall_half_pixels <= 0 or self.recall_slope <= 0 or self.attribute_slope <= 0:
            raise InputError(f"detector half-points and slopes must be positive: {self}")
        probabilities = (
            self.max_recall,
            self.object_confusion,
            self.furniture_confusion,
            self.wrong_color_rate,
        )
        if not all(0.0 <= p <= 1.0 for p in probabilities):
            raise InputError(f"detector rates must lie in [0, 1]: {self}")
        if any(d <= 0 for d in self.attribute_half_distances.values()):
            raise InputError(f"attribute half distances must be positive: {self}")

    @property
    def attribute_half_distances(self) -> dict[str, float]:
        """Half-reading distance (m) per attribute key the detector can read."""
        return {
            "color": self.color_half_distance,
            "material": self.material_half_distance,
            "detail": self.detail_half_distance,
        }

    def visibility(self, pixels: int) -> float:
        """The logistic in ln(pixel count) shared by recall and score, in (0, 1)."""
        if pixels < max(self.min_pixels, 1):
            return 0.0
        z = self.recall_slope * math.log(pixels / self.recall_half_pixels)
        return 1.0 / (1.0 + math.exp(-z))

    def recall(self, pixels: int) -> float:
        """Probability of detecting an element that covers `pixels` visible pixels."""
        return self.max_recall * self.visibility(pixels)

    def read_probability(self, key: str, distance: float) -> float:
        """Probability of reading attribute `key` of an element at median depth `distance` m."""
        half = self.attribute_half_distances.get(key)
        if half is None:
            return 0.0
        return 1.0 / (1.0 + (max(distance, 0.0) / half) ** self.attribute_slope)


@dataclass(frozen=True, slots=True)
class _Truth:
    """What the detector may know of an element: its category and instance attributes."""

    category: str
    furniture: bool
    attributes: dict[str, str]


class SimulatedDetector:
    """A `world.robot.GroundTruthDetector` for `scene`: pass it as `SimRobot(..., detector=)`."""

    def __init__(self, scene: Scene, config: DetectorConfig | None = None) -> None:
        self.config = config or DetectorConfig()
        self._rng = np.random.default_rng(self.config.seed)
        truths = {("furniture", f.id): _Truth(f.category, True, {}) for f in scene.furniture}
        for obj in scene.objects:
            truths["object", obj.id] = _Truth(obj.category, False, dict(obj.attributes))
        self._truths = truths

    def detect(self, frame: Frame, instances: InstanceImage) -> list[Detection]:
        """The detections in `frame`, drawn from its instance image (see the module docstring)."""
        if instances.ids.shape != frame.depth.shape:
            raise InputError(
                f"instance image {instances.ids.shape} does not match depth {frame.depth.shape}"
            )
        visible = np.unique(instances.ids[instances.ids > 0])
        detections = []
        for instance_id in visible:
            element = instances.world.element(int(instance_id))
            if element is None or element.kind not in DETECTED_KINDS:
                continue
            truth = self._truths.get((element.kind, element.id))
            if truth is None:
                continue
            mask = instances.ids == instance_id
            detection = self._observe(truth, mask, frame.depth)
            if detection is not None:
                detections.append(detection)
        return detections

    def _observe(self, truth: _Truth, mask: np.ndarray, depth: np.ndarray) -> Detection | None:
        cfg, rng = self.config, self._rng
        pixels = int(mask.sum())
        if rng.random() >= cfg.recall(pixels):
            return None
        distance = float(np.nanmedian(depth[mask]))
        score = cfg.score_floor + (cfg.score_ceiling - cfg.score_floor) * cfg.visibility(pixels)
        score = float(np.clip(score + rng.normal(0.0, cfg.score_noise), 0.01, 0.99))
        return Detection(
            label=self._label(truth),
            score=score,
            mask=mask,
            attributes=self._attributes(truth, distance),
        )

    def _label(self, truth: _Truth) -> str:
        rate = self.config.furniture_confusion if truth.furniture else self.config.object_confusion
        alternatives = CONFUSIONS.get(truth.category, ())
        if alternatives and self._rng.random() < rate:
            return alternatives[int(self._rng.integers(len(alternatives)))]
        return truth.category

    def _attributes(self, truth: _Truth, distance: float) -> dict[str, str]:
        read = {}
        for key in sorted(truth.attributes):
            if self._rng.random() < self.config.read_probability(key, distance):
                read[key] = truth.attributes[key]
        if "color" in read and self._rng.random() < self.config.wrong_color_rate:
            others = [c for c in COLOURS if c != read["color"]]
            read["color"] = others[int(self._rng.integers(len(others)))]
        return read
