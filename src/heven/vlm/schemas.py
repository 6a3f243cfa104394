"""JSON schemas of the model's answers, one per operation (OpenAI strict structured output)."""

from __future__ import annotations

from typing import Any

SCORE_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "scores": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {"id": {"type": "string"}, "score": {"type": "number"}},
                "required": ["id", "score"],
                "additionalProperties": False,
            },
        }
    },
    "required": ["scores"],
    "additionalProperties": False,
}

VERIFY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {"is_target": {"type": "boolean"}, "confidence": {"type": "number"}},
    "required": ["is_target", "confidence"],
    "additionalProperties": False,
}

CAPTION_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {"caption": {"type": "string"}},
    "required": ["caption"],
    "additionalProperties": False,
}

PARSE_QUERY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "category": {"type": "string"},
        "color": {"type": "string"},
        "material": {"type": "string"},
        "detail": {"type": "string"},
    },
    "required": ["category", "color", "material", "detail"],
    "additionalProperties": False,
}

SCHEMAS: dict[str, dict[str, Any]] = {
    "score": SCORE_SCHEMA,
    "verify": VERIFY_SCHEMA,
    "caption": CAPTION_SCHEMA,
    "parse_query": PARSE_QUERY_SCHEMA,
}
