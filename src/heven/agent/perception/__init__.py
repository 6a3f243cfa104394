"""The agent's perception: detections of posed depth frames fused into a map of 3D objects.

`objects.ObjectMap` is the entry point; `backproject` holds the geometry, `embedding` the
features, `real` (optional extra heven[real]) the adapters for real RGB-D frames.
"""

from heven.agent.perception.backproject import BoxEstimateConfig, backproject, estimate_box
from heven.agent.perception.objects import FusionConfig, FusionStats, MapObject, ObjectMap

__all__ = [
    "BoxEstimateConfig",
    "FusionConfig",
    "FusionStats",
    "MapObject",
    "ObjectMap",
    "backproject",
    "estimate_box",
]
