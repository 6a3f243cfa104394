"""Reading a model's JSON answer: validation, repair, or rejection.

A model may wrap its JSON in prose or code fences, invent ids, skip candidates, or return NaN
or negative scores. What can be repaired is repaired (and reported); what cannot raises
`MalformedAnswer`, which the client treats like a failed attempt.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from heven.core import HevenError

MAX_CAPTION_WORDS = 40


class MalformedAnswer(HevenError):
    """The model's answer is not usable JSON of the expected shape."""


def parse_json_object(text: str) -> dict[str, Any]:
    """The JSON object in `text`, tolerating code fences and prose around it."""
    start, end = text.find("{"), text.rfind("}")
    if start < 0 or end <= start:
        raise MalformedAnswer("the answer holds no JSON object")
    try:
        value = json.loads(text[start : end + 1])
    except json.JSONDecodeError as error:
        raise MalformedAnswer(f"the answer is not valid JSON ({error.msg})") from None
    if not isinstance(value, dict):
        raise MalformedAnswer("the answer is not a JSON object")
    return value


def _as_score(value: object) -> float | None:
    """`value` as a finite non-negative number, or None if it is not one."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        return None
    try:
        number = float(value)
    except ValueError:
        return None
    return number if math.isfinite(number) and number >= 0.0 else None


def _score_entries(answer: dict[str, Any]) -> list[tuple[object, object]]:
    raw = answer.get("scores")
    if isinstance(raw, dict):
        return list(raw.items())
    if isinstance(raw, list):
        return [(e.get("id"), e.get("score")) for e in raw if isinstance(e, dict)]
    raise MalformedAnswer("the answer has no 'scores' list")


def repair_scores(
    answer: dict[str, Any], offered_ids: Sequence[str]
) -> tuple[dict[str, float], tuple[str, ...]]:
    """Normalized scores for exactly `offered_ids`, and the repairs made to get them.

    Ids not offered are dropped; a NaN, infinite, negative or non-numeric score becomes 0; a
    duplicate keeps its highest score; a missing candidate gets 0; the scores are renormalized
    to sum to 1 (uniform if all are 0). An answer with no usable score is rejected.
    """
    offered = set(offered_ids)
    repairs: list[str] = []
    found: dict[str, float] = {}
    for raw_id, raw_score in _score_entries(answer):
        key = str(raw_id)
        if key not in offered:
            repairs.append(f"dropped unknown id {key!r}")
            continue
        score = _as_score(raw_score)
        if score is None:
            repairs.append(f"replaced bad score {raw_score!r} of {key!r} by 0")
            score = 0.0
        if key in found:
            repairs.append(f"merged duplicate id {key!r}")
        found[key] = max(score, found.get(key, 0.0))
    if not found:
        raise MalformedAnswer("the answer scores none of the offered candidates")
    for key in offered_ids:
        if key not in found:
            repairs.append(f"filled missing candidate {key!r} with 0")
            found[key] = 0.0
    total = sum(found.values())
    if total <= 0.0:
        repairs.append("all scores were 0: uniform")
        return {key: 1.0 / len(offered_ids) for key in offered_ids}, tuple(repairs)
    return {key: found[key] / total for key in offered_ids}, tuple(repairs)


def read_verification(answer: dict[str, Any]) -> tuple[bool, float]:
    """(is_target, confidence in [0, 1]) from a verify answer."""
    is_target = answer.get("is_target")
    if isinstance(is_target, str) and is_target.lower() in ("true", "false"):
        is_target = is_target.lower() == "true"
    if not isinstance(is_target, bool):
        raise MalformedAnswer("the answer has no boolean 'is_target'")
    confidence = _as_score(answer.get("confidence"))
    if confidence is None:
        raise MalformedAnswer("the answer has no finite non-negative 'confidence'")
    return is_target, min(confidence, 1.0)


def read_caption(answer: dict[str, Any]) -> str:
    """The caption of a caption answer, cut to MAX_CAPTION_WORDS words."""
    caption = answer.get("caption")
    if not isinstance(caption, str) or not caption.strip():
        raise MalformedAnswer("the answer has no non-empty 'caption'")
    return " ".join(caption.split()[:MAX_CAPTION_WORDS])


def read_parsed_query(answer: dict[str, Any]) -> tuple[str, dict[str, str]]:
    """(category, attributes) of a parse_query answer; empty attributes are left out."""
    category = answer.get("category")
    if not isinstance(category, str) or not category.strip():
        raise MalformedAnswer("the answer has no non-empty 'category'")
    attributes = {
        key: value.strip()
        for key in ("color", "material", "detail")
        if isinstance(value := answer.get(key), str) and value.strip()
    }
    return category.strip().lower(), attributes
