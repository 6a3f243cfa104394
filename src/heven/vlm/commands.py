"""The logic of `heven vlm score|verify|caption`: pure functions returning JSON-ready dicts.

The CLI only parses arguments, calls one of these, and prints the dict (or, without --json, a
readable form of it). Bad input raises `InputError` naming the file, field and reason.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from heven.core import Candidate, InputError, ObjectView, Usage, VLMImage
from heven.vlm.config import load_vlm_config
from heven.vlm.factory import make_vlm

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _usage(usage: Usage) -> dict[str, Any]:
    return {"input_tokens": usage.input_tokens, "output_tokens": usage.output_tokens}


def _read_json(path: str | Path) -> Any:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise InputError(f"{path}: cannot read ({error.strerror})") from None
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: not valid JSON ({error.msg}, line {error.lineno})") from None


def load_candidates(path: str | Path) -> list[Candidate]:
    """Candidates from a JSON file holding a list of {"id": ..., "text": ...}."""
    data = _read_json(path)
    if not isinstance(data, list) or not data:
        raise InputError(f"{path}: expected a non-empty JSON list of {{id, text}} objects")
    candidates = []
    for index, item in enumerate(data):
        if not isinstance(item, dict):
            raise InputError(f"{path}: [{index}]: expected an object with id and text")
        if not isinstance(item.get("id"), str | int) or isinstance(item.get("id"), bool):
            raise InputError(f"{path}: [{index}].id: must be a string or an integer")
        if not isinstance(item.get("text"), str):
            raise InputError(f"{path}: [{index}].text: must be a string")
        candidates.append(Candidate(str(item["id"]), item["text"]))
    if len({c.id for c in candidates}) != len(candidates):
        raise InputError(f"{path}: ids: must be unique")
    return candidates


def load_png(path: str | Path) -> VLMImage:
    """A PNG file as a VLMImage (its size read from the IHDR chunk)."""
    try:
        data = Path(path).read_bytes()
    except OSError as error:
        raise InputError(f"{path}: cannot read ({error.strerror})") from None
    if not data.startswith(PNG_SIGNATURE) or data[12:16] != b"IHDR":
        raise InputError(f"{path}: not a PNG image")
    width, height = struct.unpack(">II", data[16:24])
    return VLMImage(data, width, height, "image/png")


def parse_attributes(pairs: Sequence[str]) -> dict[str, str]:
    """{"color": "brown"} from ["color=brown"]."""
    attributes = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise InputError(f"attribute {pair!r}: expected KEY=VALUE, e.g. color=brown")
        attributes[key.strip()] = value.strip()
    return attributes


def score_command(
    query: str, candidates_file: str, backend: str | None = None, config_file: str | None = None
) -> dict[str, Any]:
    """`heven vlm score`: {"scores": {id: p}, "usage": {...}, "latency_s": x} (+ "error")."""
    candidates = load_candidates(candidates_file)
    result = make_vlm(backend, load_vlm_config(config_file)).score(query, candidates)
    out: dict[str, Any] = {
        "scores": dict(result.scores),
        "usage": _usage(result.usage),
        "latency_s": result.usage.latency_s,
    }
    if result.repairs:
        out["repairs"] = list(result.repairs)
    if result.error:
        out["error"] = result.error
    return out


def verify_command(
    query: str,
    label: str,
    attributes: Sequence[str] = (),
    crop_file: str | None = None,
    backend: str | None = None,
    config_file: str | None = None,
) -> dict[str, Any]:
    """`heven vlm verify`: {"is_target", "confidence", "usage", "latency_s"} (+ "error")."""
    crop = load_png(crop_file) if crop_file else None
    view = ObjectView(label, parse_attributes(attributes), crop)
    result = make_vlm(backend, load_vlm_config(config_file)).verify(query, view)
    out: dict[str, Any] = {
        "is_target": result.is_target,
        "confidence": result.confidence,
        "usage": _usage(result.usage),
        "latency_s": result.usage.latency_s,
    }
    if result.error:
        out["error"] = result.error
    return out


def caption_command(
    children_file: str, backend: str | None = None, config_file: str | None = None
) -> dict[str, Any]:
    """`heven vlm caption` over a JSON list of child texts: {"caption", "usage", "latency_s"}."""
    children = _read_json(children_file)
    if not isinstance(children, list) or not all(isinstance(c, str) for c in children):
        raise InputError(f"{children_file}: expected a JSON list of strings")
    result = make_vlm(backend, load_vlm_config(config_file)).caption(children)
    out: dict[str, Any] = {
        "caption": result.text,
        "usage": _usage(result.usage),
        "latency_s": result.usage.latency_s,
    }
    if result.error:
        out["error"] = result.error
    return out
