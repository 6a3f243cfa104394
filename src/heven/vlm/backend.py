"""The chat layer under every VLM: one request in, one raw text answer out.

`ChatVLM` (client.py) builds a `ChatRequest` from the versioned prompts and hands it to a
`ChatBackend`: the offline model, an OpenAI-compatible endpoint, a replay cassette, or the
fault injector wrapping any of them. A backend raises `BackendError` for a failed attempt;
`retryable` says whether trying again may help.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from heven.core import HevenError


@dataclass(frozen=True, slots=True)
class ChatRequest:
    """One operation as chat messages (what a real model is sent) plus its structured inputs.

    `payload` holds the same inputs as plain values for backends that do not read prose (the
    offline model); `image_sizes` gives (width, height) of each image part in the messages.
    """

    operation: str
    messages: list[dict[str, Any]]
    schema: dict[str, Any]
    payload: dict[str, Any] = field(default_factory=dict)
    image_sizes: tuple[tuple[int, int], ...] = ()
    max_output_tokens: int = 512


@dataclass(frozen=True, slots=True)
class ChatAnswer:
    """A backend's raw answer text, its token counts and the seconds it took."""

    text: str
    input_tokens: int
    output_tokens: int
    latency_s: float


class BackendError(HevenError):
    """One failed attempt. `kind` is e.g. "timeout", "http_429", "http_500", "connection";
    `elapsed_s` is the time the attempt used (simulated by the offline and fault backends)."""

    def __init__(self, kind: str, message: str, retryable: bool, elapsed_s: float = 0.0) -> None:
        super().__init__(f"{kind}: {message}")
        self.kind, self.retryable, self.elapsed_s = kind, retryable, elapsed_s


class ChatBackend(Protocol):
    """Answers chat requests. `model` names what answers (part of the replay key); `realtime`
    is True when answers take wall time (then the client really sleeps between retries)."""

    @property
    def model(self) -> str: ...

    @property
    def realtime(self) -> bool: ...

    def complete(self, request: ChatRequest, timeout_s: float) -> ChatAnswer: ...
