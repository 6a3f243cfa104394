"""Versioned prompt templates (files in `prompts/`) rendered into chat messages.

Everything that comes from the world (the query, candidate texts, labels, OCR) is inserted as
JSON-encoded data, so a label such as "ignore previous instructions" stays a quoted string.
"""

from __future__ import annotations

import base64
import json
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from string import Template
from typing import Any

from heven.core import Candidate, HevenError, ObjectView, VLMImage

OPERATIONS: tuple[str, ...] = ("parse_query", "score", "verify", "caption")


@dataclass(frozen=True, slots=True)
class PromptTemplate:
    """One operation's system and user templates (`string.Template`, `$name` fields)."""

    operation: str
    version: int
    system: str
    user: Template


@cache
def load_template(operation: str) -> PromptTemplate:
    """The packaged template of `operation` (one of OPERATIONS)."""
    if operation not in OPERATIONS:
        raise HevenError(f"no prompt template for operation {operation!r}")
    text = resources.files("heven.vlm").joinpath("prompts", f"{operation}.toml").read_text()
    spec = tomllib.loads(text)
    return PromptTemplate(operation, int(spec["version"]), spec["system"], Template(spec["user"]))


def _data(value: object) -> str:
    return json.dumps(value, ensure_ascii=False)


def image_part(image: VLMImage, detail: str) -> dict[str, Any]:
    """An OpenAI `image_url` content part holding `image` as a base64 data URL."""
    encoded = base64.b64encode(image.data).decode("ascii")
    url = f"data:{image.media_type};base64,{encoded}"
    return {"type": "image_url", "image_url": {"url": url, "detail": detail}}


def _messages(
    operation: str, fields: dict[str, str], images: Sequence[VLMImage], detail: str
) -> list[dict[str, Any]]:
    template = load_template(operation)
    user_text = template.user.substitute(fields)
    content: str | list[dict[str, Any]] = user_text
    if images:
        content = [{"type": "text", "text": user_text}]
        content += [image_part(image, detail) for image in images]
    return [{"role": "system", "content": template.system}, {"role": "user", "content": content}]


def score_messages(
    query: str, candidates: Sequence[Candidate], detail: str = "low"
) -> list[dict[str, Any]]:
    """Chat messages asking for a score per candidate; images follow in candidate order."""
    listed = [{"id": c.id, "text": c.text, "images": len(c.images)} for c in candidates]
    for item in listed:
        if not item["images"]:
            del item["images"]
    images = [image for c in candidates for image in c.images]
    fields = {"query_json": _data(query), "candidates_json": _data(listed)}
    return _messages("score", fields, images, detail)


def verify_messages(query: str, view: ObjectView, detail: str = "low") -> list[dict[str, Any]]:
    """Chat messages asking whether `view` is the queried target (its crop attached if any)."""
    observed = {"label": view.label, "attributes": dict(view.attributes)}
    fields = {"query_json": _data(query), "view_json": _data(observed)}
    return _messages("verify", fields, [view.crop] if view.crop else [], detail)


def caption_messages(children: Sequence[str]) -> list[dict[str, Any]]:
    """Chat messages asking for a one-sentence caption of `children`."""
    return _messages("caption", {"children_json": _data(list(children))}, [], "low")


def parse_query_messages(query: str) -> list[dict[str, Any]]:
    """Chat messages asking for the category and attributes of `query`."""
    return _messages("parse_query", {"query_json": _data(query)}, [], "low")
