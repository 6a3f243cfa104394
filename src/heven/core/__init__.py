"""The shared vocabulary of HEVEN: value types, protocols and errors.

`heven.core` imports no other heven package; every other package may import it.
"""

from heven.core.categories import SIZE_CLASS_OF, SIZE_CLASSES, TARGET_CATEGORIES, size_class
from heven.core.clock import VirtualClock, WallClock
from heven.core.errors import ConfigError, HevenError, InputError, SceneFormatError
from heven.core.geometry import Box3D, Pose2D, wrap_angle
from heven.core.observation import (
    CameraIntrinsics,
    Detection,
    Frame,
    MotionResult,
    Observation,
    VelocityCommand,
)
from heven.core.protocols import Clock, Detector, Robot
from heven.core.units import STEP_ROTATION_RAD, STEP_TRANSLATION_M, motion_steps
from heven.core.vlm import (
    VLM,
    Candidate,
    Caption,
    ObjectView,
    ParsedQuery,
    Scores,
    Usage,
    Verification,
    VLMImage,
    listing,
)

__all__ = [
    "SIZE_CLASSES",
    "SIZE_CLASS_OF",
    "STEP_ROTATION_RAD",
    "STEP_TRANSLATION_M",
    "TARGET_CATEGORIES",
    "VLM",
    "Box3D",
    "CameraIntrinsics",
    "Candidate",
    "Caption",
    "Clock",
    "ConfigError",
    "Detection",
    "Detector",
    "Frame",
    "HevenError",
    "InputError",
    "MotionResult",
    "ObjectView",
    "Observation",
    "ParsedQuery",
    "Pose2D",
    "Robot",
    "SceneFormatError",
    "Scores",
    "Usage",
    "VLMImage",
    "VelocityCommand",
    "Verification",
    "VirtualClock",
    "WallClock",
    "listing",
    "motion_steps",
    "size_class",
    "wrap_angle",
]
