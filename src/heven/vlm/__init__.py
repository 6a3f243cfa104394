"""VLM backends behind core's protocol: an offline default (MiniLM + Housekeep commonsense),
any OpenAI-compatible endpoint, record/replay, and fault injection, all under one client with
deadlines, bounded retries and token/latency accounting.

    from heven.vlm import make_vlm
    vlm = make_vlm("offline")
    vlm.score("my keys", [Candidate("a", "kitchen"), Candidate("b", "bedroom")])
"""

from heven.vlm.client import ChatVLM
from heven.vlm.config import (
    ClientConfig,
    FaultConfig,
    OfflineConfig,
    OpenAIConfig,
    ReplayConfig,
    VLMConfig,
    load_vlm_config,
)
from heven.vlm.factory import make_backend, make_vlm

__all__ = [
    "ChatVLM",
    "ClientConfig",
    "FaultConfig",
    "OfflineConfig",
    "OpenAIConfig",
    "ReplayConfig",
    "VLMConfig",
    "load_vlm_config",
    "make_backend",
    "make_vlm",
]
