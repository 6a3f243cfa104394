"""A scripted `heven.core.VLM`: fixed answers and latencies, failures on demand, a call log."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from heven.core import Caption, ObjectView, ParsedQuery, Scores, Usage, Verification


@dataclass
class ScriptedVLM:
    """scores: candidate text -> relevance (normalised over the offered candidates; a text
    not listed gets `default_score`). targets: labels whose verification is positive (the
    confirmed ones are those whose attributes include all of `target_attributes`).
    fail: operations that fail every call ("score", "verify", "parse_query"). latency: s per
    call. Every call is appended to `calls` as (operation, detail)."""

    category: str = "wallet"
    scores: Mapping[str, float] = field(default_factory=dict)
    default_score: float = 0.01
    targets: Sequence[str] = ("wallet",)
    target_attributes: Mapping[str, str] = field(default_factory=dict)
    fail: Sequence[str] = ()
    latency: float = 1.0
    tokens: int = 100
    calls: list[tuple[str, object]] = field(default_factory=list)

    def _usage(self) -> Usage:
        return Usage(self.tokens, 10, 0, self.latency)

    def parse_query(self, query: str) -> ParsedQuery:
        self.calls.append(("parse_query", query))
        if "parse_query" in self.fail:
            return ParsedQuery(query, "", {}, self._usage(), "parse_query failed: scripted")
        return ParsedQuery(query, self.category, {}, self._usage())

    def score(self, query: str, candidates) -> Scores:
        self.calls.append(("score", tuple(c.id for c in candidates)))
        if "score" in self.fail:
            return Scores({}, self._usage(), "score failed: scripted")
        raw = {c.id: self.scores.get(c.text, self.default_score) for c in candidates}
        total = sum(raw.values())
        return Scores({k: v / total for k, v in raw.items()}, self._usage())

    def verify(self, query: str, view: ObjectView) -> Verification:
        self.calls.append(("verify", view.label))
        if "verify" in self.fail:
            return Verification(False, 0.0, self._usage(), "verify failed: scripted")
        attributes_match = all(
            view.attributes.get(k) == v for k, v in self.target_attributes.items()
        )
        positive = view.label in self.targets and attributes_match
        return Verification(positive, 0.9 if positive else 0.1, self._usage())

    def caption(self, children: Sequence[str]) -> Caption:
        self.calls.append(("caption", tuple(children)))
        return Caption(", ".join(children), self._usage())
