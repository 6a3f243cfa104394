"""The procedural scene generator: multi-room homes and single rooms of controlled complexity.

    from heven.world.generation import generate_scene, generate_scenes, SUITES
    scene = generate_scene("multi-room", seed=42)            # id "multi-room-s42-0000"
    for scene in generate_scenes("single-room", 10, seed=7, SingleRoomConfig(spatial_entropy=0.3)):
        ...

Same suite, seed, index and config give the same scene, byte for byte. docs/generation.md
describes the layouts, furniture and object placement, and the spatial-entropy control.
"""

from heven.world.generation.config import MultiRoomConfig, PlacementConfig, SingleRoomConfig
from heven.world.generation.entropy import entropy_nats, normalized_entropy
from heven.world.generation.scenes import (
    GENERATOR_VERSION,
    SUITES,
    GenerationError,
    generate_scene,
    generate_scenes,
)

__all__ = [
    "GENERATOR_VERSION",
    "SUITES",
    "GenerationError",
    "MultiRoomConfig",
    "PlacementConfig",
    "SingleRoomConfig",
    "entropy_nats",
    "generate_scene",
    "generate_scenes",
    "normalized_entropy",
]
