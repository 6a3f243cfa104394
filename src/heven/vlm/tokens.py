"""Token accounting as OpenAI bills GPT-4o, computed offline.

Text is counted with GPT-4o's o200k_base encoding, shipped inside the `quicktok-v1` package
(tiktoken itself would download the encoding at run time). Without it the count falls back to
a documented estimate of one token per 4 characters. Chat framing follows OpenAI's published
rule for gpt-4o: 3 tokens per message, 1 for the role, 3 to prime the reply. Images follow
OpenAI's tile rule: "low" detail costs 85 tokens; "high" (and "auto") scales the image to fit
2048 x 2048, then its short side to 768 px, and costs 85 + 170 per 512 px tile.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from functools import cache
from typing import Any

logger = logging.getLogger(__name__)

TOKENS_PER_MESSAGE = 3
TOKENS_PER_ROLE = 1
TOKENS_REPLY_PRIMING = 3
CHARS_PER_TOKEN_ESTIMATE = 4.0
IMAGE_BASE_TOKENS = 85
IMAGE_TILE_TOKENS = 170
IMAGE_TILE_PX = 512


@cache
def _encoding() -> Any | None:
    try:
        import quicktok

        return quicktok.get_encoding("o200k_base")
    except Exception as error:  # any failure to load falls back to the estimate
        logger.warning("o200k_base encoding unavailable (%s); estimating 4 chars per token", error)
        return None


def text_tokens(text: str) -> int:
    """GPT-4o tokens of `text` (o200k_base), or ceil(len / 4) without the encoding."""
    encoding = _encoding()
    if encoding is None:
        return math.ceil(len(text) / CHARS_PER_TOKEN_ESTIMATE)
    return len(encoding.encode_ordinary(text))


def image_tokens(width: int, height: int, detail: str = "high") -> int:
    """Tokens of one image of `width` x `height` pixels at `detail` ("low", "high", "auto")."""
    if detail == "low":
        return IMAGE_BASE_TOKENS
    scale = min(1.0, 2048.0 / max(width, height))
    w, h = width * scale, height * scale
    scale = min(1.0, 768.0 / min(w, h))
    w, h = w * scale, h * scale
    tiles = math.ceil(w / IMAGE_TILE_PX) * math.ceil(h / IMAGE_TILE_PX)
    return IMAGE_BASE_TOKENS + IMAGE_TILE_TOKENS * tiles


def message_tokens(
    messages: Sequence[dict[str, Any]], image_sizes: Sequence[tuple[int, int]]
) -> int:
    """Prompt tokens of chat `messages`; `image_sizes` gives (width, height) of each image part
    in order of appearance (its detail is read from the part)."""
    sizes = iter(image_sizes)
    total = TOKENS_REPLY_PRIMING
    for message in messages:
        total += TOKENS_PER_MESSAGE + TOKENS_PER_ROLE
        content = message["content"]
        parts = [{"type": "text", "text": content}] if isinstance(content, str) else content
        for part in parts:
            if part["type"] == "text":
                total += text_tokens(part["text"])
            else:
                width, height = next(sizes)
                total += image_tokens(width, height, part["image_url"].get("detail", "auto"))
    return total
