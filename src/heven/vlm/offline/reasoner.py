"""The offline model's four operations, computed from embeddings and retrieved commonsense.

score(): the logit of a candidate is
    prior_weight * prior + context_weight * context + similarity_weight * similarity
    + recall_weight * recall
and the scores are a softmax of the logits over the candidates, where
- prior: how plausible the room and the receptacles the candidate's text names are for
  the target. Each phrase's fit is the retrieved placement relative to the target's most
  plausible room or receptacle; the text's receptacle fit is the chance that one of its
  receptacles holds the target, their fits taken as independent chances (1 - prod(1 - fit):
  a room with a dresser and a side table beats one with only the side table); its room fit
  is its best room phrase's; the two are averaged when both are named,
- context: the best overlap (cosine) between the placement of an object the candidate
  lists and the target's placement (a wallet is left where keys are left),
- similarity: cosine between the target's and the candidate's text embeddings,
- recall: whether the candidate lists an object of the target's category (the SST holds a
  previously seen instance), scaled down when it contradicts the query's attributes.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from heven.core import TARGET_CATEGORIES, listing
from heven.vlm.config import OfflineConfig
from heven.vlm.offline.commonsense import OBJECT, RECEPTACLE, ROOM, Commonsense
from heven.vlm.offline.query import canonical, parse_query_text
from heven.vlm.offline.vocabulary import (
    CLAUSE_WORDS,
    FILLER,
    FURNITURE,
    SHADES,
    normalize,
    phrases,
)

MAX_CAPTION_ENTITIES = 4
MAX_CAPTION_OBJECTS = 6
#: How a caption says how many it left out ("... and 2 more").
_LEFT_OUT = re.compile(r"\s+and \d+ more\b")
#: A label's cosine similarity to the queried category maps to a category confidence that
#: rises linearly from 0 at VERIFY_FLOOR to 1 at VERIFY_FULL.
VERIFY_FLOOR = 0.5
VERIFY_FULL = 0.85
#: Factors on the verification confidence per queried attribute.
ATTRIBUTE_MATCH, ATTRIBUTE_UNREAD, ATTRIBUTE_MISMATCH, DETAIL_MISMATCH = 1.0, 0.85, 0.2, 0.7


@dataclass(frozen=True, slots=True)
class CandidateEvidence:
    """The four terms of a candidate's logit, each in [0, 1] (similarity in [-1, 1])."""

    prior: float
    context: float
    similarity: float
    recall: float


def _attribute_words(value: str) -> set[str]:
    """The content words of an attribute value ("with a zip" -> {zip}; shades dropped)."""
    return {
        w
        for w in normalize(value).split()
        if w not in SHADES and w not in FILLER and w not in CLAUSE_WORDS
    }


def _agree(wanted: str, seen: str) -> bool:
    """Whether what was seen shows what was asked for: every content word of the wanted value
    is in the seen one ("blue" in "navy blue"; not "rose gold" in "gold", nor "in a clear
    case" in "in a leather case")."""
    a, b = _attribute_words(wanted), _attribute_words(seen)
    return bool(a) and a <= b


class OfflineReasoner:
    """parse_query, score, verify and caption without a generative model."""

    def __init__(self, commonsense: Commonsense, config: OfflineConfig) -> None:
        self.commonsense = commonsense
        self.config = config
        self.known = frozenset(commonsense.object_names) | frozenset(TARGET_CATEGORIES)
        self.places = frozenset(commonsense.room_names) | frozenset(commonsense.receptacle_names)

    def parse_query(self, query: str) -> tuple[str, dict[str, str]]:
        return parse_query_text(query, self.known, self.places)

    def evidence(
        self, query: str, texts: Sequence[str], exclude: Collection[str] = ()
    ) -> list[CandidateEvidence]:
        """The logit terms of each candidate text; `exclude` holds Housekeep objects left out
        of retrieval (for held-out evaluation)."""
        category, attributes = self.parse_query(query)
        lists = [phrases(text) for text in texts]
        unique = list(dict.fromkeys([category] + [p for ps in lists for p in ps]))
        vectors = self.commonsense.embedder.embed(unique)
        row = {p: i for i, p in enumerate(unique)}
        target_vector = vectors[0]
        match = self.commonsense.match(
            self.commonsense.embedder.embed([FURNITURE.get(p, p) for p in unique])
        )
        objects = np.flatnonzero(match.kind == OBJECT)
        target, *members = self.commonsense.placements(vectors[np.r_[0, objects]], exclude)
        unit = target.pairs / np.linalg.norm(target.pairs)
        overlap = np.zeros(len(unique))
        overlap[objects] = [m.pairs @ unit / np.linalg.norm(m.pairs) for m in members]
        room_fit = match.rooms @ target.rooms / max(target.rooms.max(), 1e-12)
        receptacle_fit = (
            match.receptacles @ target.receptacles / max(target.receptacles.max(), 1e-12)
        )
        to_target = vectors @ target_vector
        wanted = set().union(*(_attribute_words(v) for v in attributes.values()))
        results = []
        for text, listed in zip(texts, lists, strict=True):
            idx = [row[p] for p in listed]
            rooms = [room_fit[i] for i in idx if match.kind[i] == ROOM]
            receptacles = [receptacle_fit[i] for i in idx if match.kind[i] == RECEPTACLE]
            fits = [max(rooms)] if rooms else []
            if receptacles:  # one of them holds it: each fit taken as an independent chance
                fits.append(1.0 - float(np.prod(1.0 - np.clip(receptacles, 0.0, 1.0))))
            context = max((float(overlap[i]) for i in idx if unique[i] != category), default=0.0)
            mean = vectors[idx].mean(axis=0) if idx else np.zeros_like(target_vector)
            similarity = float(mean @ target_vector / max(np.linalg.norm(mean), 1e-12))
            recall = self._recall(category, listed, to_target[idx], text, wanted)
            results.append(
                CandidateEvidence(
                    float(np.mean(fits)) if fits else 0.0, context, similarity, recall
                )
            )
        return results

    def _recall(
        self, category: str, listed: list[str], similarity: np.ndarray, text: str, wanted: set[str]
    ) -> float:
        """1 when a listed phrase names the target category, scaled by attribute agreement."""
        threshold = self.config.recall_similarity
        named = [
            1.0
            if canonical(" ".join(p.split()[-2:]), self.known) == category
            or canonical(p.split()[-1], self.known) == category
            else float(np.clip((s - threshold) / (1.0 - threshold), 0.0, 1.0))
            for p, s in zip(listed, similarity, strict=True)
        ]
        best = max(named, default=0.0)
        if not wanted or best == 0.0:
            return best
        present = len(wanted & set(normalize(text).split())) / len(wanted)
        return best * (0.6 + 0.4 * present)

    def score(self, query: str, texts: Sequence[str], exclude: Collection[str] = ()) -> np.ndarray:
        """Probabilities (N,) of finding the query's target in each candidate text."""
        c = self.config
        logits = np.array(
            [
                c.prior_weight * e.prior
                + c.context_weight * e.context
                + c.similarity_weight * e.similarity
                + c.recall_weight * e.recall
                for e in self.evidence(query, texts, exclude)
            ]
        )
        z = np.exp((logits - logits.max()) / c.score_temperature)
        return z / z.sum()

    def verify(self, query: str, label: str, attributes: dict[str, str]) -> tuple[bool, float]:
        """(is_target, confidence) that an object labelled `label` with the attributes the
        detector read is the query's target; unread attributes lower confidence a little,
        contradicting ones a lot. A wanted detail may be shown by any seen attribute (the
        query's "magnesium" is a material the parser did not know)."""
        category, wanted = self.parse_query(query)
        seen_category, seen = self.parse_query(label) if label.strip() else ("", {})
        seen = {**seen, **{k: v for k, v in attributes.items() if isinstance(v, str) and v}}
        if seen_category == category:
            confidence = 1.0
        else:
            a, b = self.commonsense.embedder.embed([category, seen_category or "object"])
            confidence = float(np.clip((a @ b - VERIFY_FLOOR) / (VERIFY_FULL - VERIFY_FLOOR), 0, 1))
        for key, value in wanted.items():
            if key not in seen:
                confidence *= ATTRIBUTE_UNREAD
            elif _agree(value, " ".join(seen.values()) if key == "detail" else seen[key]):
                confidence *= ATTRIBUTE_MATCH
            else:
                confidence *= DETAIL_MISMATCH if key == "detail" else ATTRIBUTE_MISMATCH
        return confidence >= self.config.verify_threshold, confidence

    @staticmethod
    def caption(children: Sequence[str]) -> str:
        """A short deterministic summary: the children's key entities, then their objects. A
        child is a pillar's text ("table: mug, book") or an area's caption ("table, chair with
        mug, book and 2 more"): its entities come before ":" or " with ", its objects after;
        a count of the ones left out is no object."""
        entities: list[str] = []
        objects: list[str] = []
        for child in children:
            text = _LEFT_OUT.sub("", child)
            head, colon, members = text.partition(":")
            if not colon:
                head, _, members = text.partition(" with ")
            entities += [p for p in phrases(head) if p not in entities]
            objects += [p for p in phrases(members) if p not in objects and p not in entities]
        if not entities:
            return "empty"
        text = listing(entities, MAX_CAPTION_ENTITIES)
        if objects:
            text += " with " + listing(objects, MAX_CAPTION_OBJECTS)
        return text
