"""Configuration of the VLM layer: one frozen dataclass per component, loadable from TOML.

A TOML file has an optional top-level `backend = "offline"` and one table per component:
`[client]`, `[offline]`, `[openai]`, `[replay]`, `[faults]`. Unknown keys are errors.
The OpenAI-compatible endpoint also reads HEVEN_VLM_BASE_URL, HEVEN_VLM_MODEL and
HEVEN_VLM_API_KEY (or OPENAI_API_KEY) from the environment when the config leaves them unset.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from heven.core import ConfigError
from heven.vlm.latency import LatencyModel

BACKENDS: tuple[str, ...] = ("offline", "openai", "replay", "faulty")


@dataclass(frozen=True)
class ClientConfig:
    """Deadlines and retries around every call.

    deadline_s: a call's answer (or its failure) arrives within this many seconds, retries
        included. attempt_timeout_s: the longest one attempt may take. max_attempts: attempts
        per call. Backoff before retry n (0-based) is
        min(backoff_max_s, backoff_base_s * 2**n) times a jitter factor in [0.5, 1.5) drawn
        from a Generator seeded with `seed`. image_detail: "low", "high" or "auto".
    """

    deadline_s: float = 30.0
    attempt_timeout_s: float = 12.0
    max_attempts: int = 4
    backoff_base_s: float = 0.5
    backoff_max_s: float = 8.0
    seed: int = 0
    image_detail: str = "low"

    def __post_init__(self) -> None:
        if self.deadline_s <= 0 or self.attempt_timeout_s <= 0 or self.max_attempts < 1:
            raise ConfigError(
                "client: deadline_s and attempt_timeout_s must be > 0, max_attempts >= 1"
            )
        if self.image_detail not in ("low", "high", "auto"):
            raise ConfigError(f"client: image_detail {self.image_detail!r} not low|high|auto")


@dataclass(frozen=True)
class OfflineConfig:
    """The offline model: MiniLM embeddings + Housekeep placement commonsense.

    placements: "packaged" for the table shipped in heven/vlm/data, or the path of a Housekeep
        `placements.csv` to derive it from at load time.
    misplaced_weight: weight of a "misplaced" vote relative to a "correct" one (lost objects
        turn up in plausible-but-untidy places too).
    neighbours: Housekeep objects pooled for an object Housekeep lacks; neighbour_temperature
        the softmax temperature over their cosine similarities.
    match_temperature: softmax temperature matching a phrase to room / receptacle names.
    prior_weight, context_weight, similarity_weight, recall_weight: logit weights of the
        retrieved placement prior, the placement overlap of listed objects with the target,
        the query-candidate embedding similarity, and the recall of a seen target object.
    score_temperature: temperature of the final softmax over candidates.
    recall_similarity: cosine similarity above which a phrase names the target category.
    verify_threshold: confidence at or above which `verify` says is_target.
    threads: onnxruntime intra-op threads of the embedding model.
    latency: the latency model charged per call.
    """

    placements: str = "packaged"
    misplaced_weight: float = 0.5
    neighbours: int = 10
    neighbour_temperature: float = 0.1
    match_temperature: float = 0.05
    prior_weight: float = 3.0
    context_weight: float = 2.0
    similarity_weight: float = 2.0
    recall_weight: float = 6.0
    score_temperature: float = 1.0
    recall_similarity: float = 0.8
    verify_threshold: float = 0.5
    threads: int = 1
    latency: LatencyModel = field(default_factory=LatencyModel)


@dataclass(frozen=True)
class OpenAIConfig:
    """An OpenAI-compatible chat-completions endpoint (OpenAI, vLLM, Ollama, llama.cpp).

    base_url None means OpenAI's own; api_key None reads the environment; structured_output
    "auto" tries json_schema and falls back to json_object if the server refuses it.
    """

    base_url: str | None = None
    model: str | None = None
    api_key: str | None = field(default=None, repr=False)
    structured_output: str = "auto"
    temperature: float = 0.0

    def __post_init__(self) -> None:
        if self.structured_output not in ("auto", "json_schema", "json_object"):
            raise ConfigError(
                f"openai: structured_output {self.structured_output!r} "
                "not auto|json_schema|json_object"
            )

    def resolved(self) -> OpenAIConfig:
        """This config with unset fields read from the environment."""
        env = os.environ
        return dataclasses.replace(
            self,
            base_url=self.base_url or env.get("HEVEN_VLM_BASE_URL") or None,
            model=self.model or env.get("HEVEN_VLM_MODEL") or "gpt-4o",
            api_key=self.api_key or env.get("HEVEN_VLM_API_KEY") or env.get("OPENAI_API_KEY"),
        )


@dataclass(frozen=True)
class ReplayConfig:
    """A cassette of answers. mode: "record", "replay" or "replay_or_record"; inner: the
    backend that answers what the cassette lacks ("offline" or "openai")."""

    cassette: str = "vlm-cassette.jsonl"
    mode: str = "replay"
    inner: str = "offline"

    def __post_init__(self) -> None:
        if self.mode not in ("record", "replay", "replay_or_record"):
            raise ConfigError(f"replay: mode {self.mode!r} not record|replay|replay_or_record")


@dataclass(frozen=True)
class FaultConfig:
    """Fault injection rates per attempt (each in [0, 1], summing to at most 1), the seed of
    their Generator, the extra seconds of a slow answer, and the wrapped backend."""

    timeout: float = 0.05
    http_429: float = 0.05
    http_500: float = 0.05
    malformed_json: float = 0.05
    unknown_id: float = 0.05
    slow: float = 0.05
    slow_extra_s: float = 5.0
    seed: int = 0
    inner: str = "offline"

    @property
    def rates(self) -> dict[str, float]:
        kinds = ("timeout", "http_429", "http_500", "malformed_json", "unknown_id", "slow")
        return {kind: getattr(self, kind) for kind in kinds}

    def __post_init__(self) -> None:
        rates = self.rates.values()
        if any(r < 0 for r in rates) or sum(rates) > 1.0 + 1e-9:
            raise ConfigError("faults: rates must be >= 0 and sum to at most 1")


@dataclass(frozen=True)
class VLMConfig:
    """Everything `make_vlm` needs; `backend` is the default backend name."""

    backend: str = "offline"
    client: ClientConfig = field(default_factory=ClientConfig)
    offline: OfflineConfig = field(default_factory=OfflineConfig)
    openai: OpenAIConfig = field(default_factory=OpenAIConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    faults: FaultConfig = field(default_factory=FaultConfig)

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ConfigError(f"backend {self.backend!r} is not one of {', '.join(BACKENDS)}")


def _build(cls: type, values: Any, where: str) -> Any:
    if not isinstance(values, dict):
        raise ConfigError(f"{where}: expected a table, got {type(values).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in values.items():
        if key not in fields:
            raise ConfigError(f"{where}: unknown field {key!r}")
        spec = fields[key]
        default = spec.default_factory() if callable(spec.default_factory) else spec.default
        if dataclasses.is_dataclass(default):
            value = _build(type(default), value, f"{where}.{key}")
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except TypeError as error:
        raise ConfigError(f"{where}: {error}") from None


def vlm_config_from_dict(values: dict[str, Any], source: str = "config") -> VLMConfig:
    """A VLMConfig from nested plain values (e.g. parsed TOML)."""
    return _build(VLMConfig, values, source)


def load_vlm_config(path: str | os.PathLike | None) -> VLMConfig:
    """A VLMConfig from a TOML file (the defaults when `path` is None); raises ConfigError
    naming the file and field."""
    if path is None:
        return VLMConfig()
    path = Path(path)
    try:
        values = tomllib.loads(path.read_text())
    except OSError as error:
        raise ConfigError(f"{path}: cannot read ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None
    return vlm_config_from_dict(values, str(path))
