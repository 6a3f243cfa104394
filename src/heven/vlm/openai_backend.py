"""Any OpenAI-compatible chat-completions endpoint (OpenAI, vLLM, Ollama, llama.cpp server).

Answers are requested as structured output (`response_format` json_schema); a server that
refuses it (HTTP 400, or a 422/500 naming response_format) is asked again, and from then on,
for a plain JSON object. The SDK's own retries
are off: the client (`ChatVLM`) retries with its deadline. The API key is passed to the SDK
only, never logged, repr'd or written.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import openai

from heven.core import ConfigError
from heven.vlm.backend import BackendError, ChatAnswer, ChatRequest
from heven.vlm.config import OpenAIConfig
from heven.vlm.tokens import message_tokens, text_tokens

logger = logging.getLogger(__name__)

#: A local server without authentication still needs some key for the SDK.
PLACEHOLDER_KEY = "no-key"


class OpenAIBackend:
    """A `ChatBackend` on an OpenAI-compatible endpoint."""

    realtime = True

    def __init__(self, config: OpenAIConfig | None = None) -> None:
        self.config = (config or OpenAIConfig()).resolved()
        if self.config.base_url is None and not self.config.api_key:
            raise ConfigError("openai: no API key (set HEVEN_VLM_API_KEY or OPENAI_API_KEY)")
        self._client = openai.OpenAI(
            api_key=self.config.api_key or PLACEHOLDER_KEY,
            base_url=self.config.base_url,
            max_retries=0,
        )
        self._structured = self.config.structured_output != "json_object"

    @property
    def model(self) -> str:
        return str(self.config.model)

    def _response_format(self, request: ChatRequest) -> dict[str, Any]:
        if not self._structured:
            return {"type": "json_object"}
        schema = {"name": f"heven_{request.operation}", "schema": request.schema, "strict": True}
        return {"type": "json_schema", "json_schema": schema}

    def complete(self, request: ChatRequest, timeout_s: float) -> ChatAnswer:
        started = time.monotonic()
        try:
            response = self._create_with_fallback(request, timeout_s, started)
        except openai.OpenAIError as error:
            raise _backend_error(error) from None
        except ValueError as error:  # a 200 whose body is not JSON (e.g. cut in half)
            raise BackendError("protocol", f"unreadable response body ({error})", True) from None
        latency = time.monotonic() - started
        choices = getattr(response, "choices", None) or []
        text = (choices[0].message.content if choices else None) or ""
        usage = getattr(response, "usage", None)
        input_tokens = getattr(usage, "prompt_tokens", None)
        output_tokens = getattr(usage, "completion_tokens", None)
        if input_tokens is None or output_tokens is None:
            input_tokens = message_tokens(request.messages, request.image_sizes)
            output_tokens = text_tokens(text)
        return ChatAnswer(text, int(input_tokens), int(output_tokens), latency)

    def _create_with_fallback(self, request: ChatRequest, timeout_s: float, started: float) -> Any:
        """The response; a server refusing json_schema is asked again for json_object."""
        try:
            return self._create(request, timeout_s)
        except openai.APIStatusError as error:
            auto = self._structured and self.config.structured_output == "auto"
            if not (auto and _refuses_schema(error)):
                raise
            logger.info("%s refused json_schema output; using json_object", self.model)
            self._structured = False
            return self._create(request, timeout_s - (time.monotonic() - started))

    def _create(self, request: ChatRequest, timeout_s: float) -> Any:
        if timeout_s <= 0:
            raise BackendError("timeout", "no time left for the request", True)
        return self._client.chat.completions.create(
            model=self.model,
            messages=request.messages,
            temperature=self.config.temperature,
            max_tokens=request.max_output_tokens,
            response_format=self._response_format(request),
            timeout=timeout_s,
        )


def _refuses_schema(error: openai.APIStatusError) -> bool:
    """Whether an HTTP error rejects the json_schema response format: a 400 (OpenAI style),
    or a 422/500 naming response_format (llama-cpp-python answers 500 with its validation
    error)."""
    return error.status_code == 400 or (
        error.status_code in (422, 500) and "response_format" in str(error)
    )


def _reason(error: openai.OpenAIError) -> str:
    return type(error).__name__ + (f" {error.status_code}" if hasattr(error, "status_code") else "")


def _backend_error(error: openai.OpenAIError) -> BackendError:
    """The attempt failure of an SDK error: timeouts, 429, 5xx and broken connections are
    retryable; other HTTP errors (bad request, authentication) are not."""
    if isinstance(error, openai.APITimeoutError):
        return BackendError("timeout", "the server did not answer in time", True)
    if isinstance(error, openai.APIConnectionError):
        return BackendError("connection", str(error.__cause__ or error)[:200], True)
    if isinstance(error, openai.APIStatusError):
        status = error.status_code
        retryable = status == 429 or status >= 500
        return BackendError(f"http_{status}", _reason(error), retryable)
    return BackendError("protocol", f"{type(error).__name__}: {str(error)[:200]}", True)
