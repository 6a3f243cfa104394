"""`make_vlm(name, config)`: a ready `core.VLM` for a backend name."""

from __future__ import annotations

from heven.core import VLM, ConfigError
from heven.vlm.backend import ChatBackend
from heven.vlm.client import ChatVLM
from heven.vlm.config import BACKENDS, VLMConfig

#: Backends that answer by themselves, which replay and faulty may wrap.
LEAF_BACKENDS: tuple[str, ...] = ("offline", "openai")


def make_backend(name: str, config: VLMConfig) -> ChatBackend:
    """The chat backend called `name` (one of BACKENDS), built from `config`."""
    if name == "offline":
        from heven.vlm.offline.backend import OfflineBackend

        return OfflineBackend(config.offline)
    if name == "openai":
        from heven.vlm.openai_backend import OpenAIBackend

        return OpenAIBackend(config.openai)
    if name == "replay":
        from heven.vlm.replay import ReplayBackend

        inner = _leaf(config.replay.inner, "replay.inner")
        model = _model_name(inner, config)
        return ReplayBackend(
            config.replay, model, lambda: make_backend(inner, config), inner == "openai"
        )
    if name == "faulty":
        from heven.vlm.faulty import FaultyBackend

        inner = config.faults.inner
        if inner not in BACKENDS or inner == "faulty":
            raise ConfigError(f"faults.inner {inner!r} is not offline, openai or replay")
        return FaultyBackend(make_backend(inner, config), config.faults)
    raise ConfigError(f"unknown VLM backend {name!r} (known: {', '.join(BACKENDS)})")


def _model_name(name: str, config: VLMConfig) -> str:
    """The model name backend `name` answers with, known without building it."""
    if name == "offline":
        from heven.vlm.offline.backend import MODEL_NAME

        return MODEL_NAME
    return str(config.openai.resolved().model)


def _leaf(name: str, field: str) -> str:
    if name not in LEAF_BACKENDS:
        raise ConfigError(f"{field} {name!r} is not one of {', '.join(LEAF_BACKENDS)}")
    return name


def make_vlm(name: str | None = None, config: VLMConfig | None = None) -> VLM:
    """A VLM on backend `name` (default: `config.backend`) with the client's deadlines."""
    config = config or VLMConfig()
    return ChatVLM(make_backend(name or config.backend, config), config.client)
