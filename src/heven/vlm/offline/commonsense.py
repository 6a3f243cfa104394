"""Where things are kept and left, retrieved from Housekeep through MiniLM embeddings.

An object Housekeep annotated gets its own votes; any other object (keys, a wallet, a
cellphone) gets the votes of its nearest Housekeep objects in embedding space, weighted by a
softmax over cosine similarity. A phrase of a candidate's text (a room or furniture name from
an open-vocabulary detector) is matched softly to Housekeep's rooms and receptacles the same
way, and taken to name an object, a room or a receptacle by the kind of name nearest to it.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from heven.vlm.offline.embedder import MiniLMEmbedder
from heven.vlm.offline.placements import PlacementTable
from heven.vlm.offline.vocabulary import normalize

#: A phrase's best cosine similarity to a room or receptacle name maps to a match weight
#: that rises linearly from 0 at MATCH_FLOOR to 1 at MATCH_FULL.
MATCH_FLOOR = 0.45
MATCH_FULL = 0.75


def _softmax(logits: np.ndarray, temperature: float, axis: int = -1) -> np.ndarray:
    z = logits / temperature
    z = np.exp(z - z.max(axis=axis, keepdims=True))
    return z / z.sum(axis=axis, keepdims=True)


def _group_max(values: np.ndarray, groups: np.ndarray, size: int) -> np.ndarray:
    """(size,) maximum of the per-pair `values` (P,) over each group's pairs (0 if none)."""
    out = np.zeros(size)
    np.maximum.at(out, groups, values)
    return out


def _unit_sum(values: np.ndarray) -> np.ndarray:
    total = values.sum()
    return values / total if total > 0 else np.full_like(values, 1.0 / len(values))


@dataclass(frozen=True, slots=True)
class Placement:
    """Where an object is: a distribution over Housekeep's pairs (P,), and per room (R,) and
    receptacle (Q,) the best of its pairs, scaled to sum to 1 (a room is as plausible as its
    most plausible receptacle, however many receptacle types it has)."""

    pairs: np.ndarray
    rooms: np.ndarray
    receptacles: np.ndarray


#: What a phrase names: the kind of Housekeep name it is nearest to.
OBJECT, ROOM, RECEPTACLE = 0, 1, 2


@dataclass(frozen=True, slots=True)
class PhraseMatch:
    """Soft matches of N phrases: rooms (N, R), receptacles (N, Q), each row scaled by its
    match weight in [0, 1]; kind (N,) int, OBJECT, ROOM or RECEPTACLE, whichever kind of
    Housekeep name the phrase is nearest to."""

    rooms: np.ndarray
    receptacles: np.ndarray
    kind: np.ndarray


class Commonsense:
    """Placement priors for any object name and soft room/receptacle matches for phrases."""

    def __init__(
        self,
        table: PlacementTable,
        embedder: MiniLMEmbedder,
        misplaced_weight: float,
        neighbours: int,
        neighbour_temperature: float,
        match_temperature: float,
    ) -> None:
        self.table = table
        self.embedder = embedder
        self.neighbours = neighbours
        self.neighbour_temperature = neighbour_temperature
        self.match_temperature = match_temperature
        self.object_names = [normalize(o) for o in table.objects]
        self.room_names = [normalize(r) for r in table.rooms]
        self.receptacle_names = [normalize(q) for q in table.receptacles]
        self._weights = table.weights(misplaced_weight)
        self._pair_room, self._pair_receptacle = table.pairs[:, 0], table.pairs[:, 1]
        self._objects = embedder.embed(self.object_names)
        self._rooms = embedder.embed(self.room_names)
        self._receptacles = embedder.embed(self.receptacle_names)

    def vocabulary(self) -> list[str]:
        """All names the table knows: objects, rooms, receptacles (normalized)."""
        return self.object_names + self.room_names + self.receptacle_names

    def placement(self, name: str, exclude: Collection[str] = ()) -> Placement:
        """Where `name` is found, from its nearest Housekeep objects (none in `exclude`)."""
        return self.placements(self.embedder.embed([normalize(name)]), exclude)[0]

    def placements(self, vectors: np.ndarray, exclude: Collection[str] = ()) -> list[Placement]:
        """Placement of each of (N, 384) embeddings."""
        similarity = vectors @ self._objects.T
        if exclude:
            banned = [i for i, n in enumerate(self.object_names) if n in set(exclude)]
            similarity[:, banned] = -np.inf
        k = min(self.neighbours, similarity.shape[1])
        nearest = np.argpartition(-similarity, k - 1, axis=1)[:, :k]
        chosen = np.take_along_axis(similarity, nearest, axis=1)
        mix = _softmax(chosen, self.neighbour_temperature)
        pairs = np.einsum("nk,nkp->np", mix, self._weights[nearest])
        totals = pairs.sum(axis=1, keepdims=True)
        pairs = np.where(totals > 0, pairs / np.maximum(totals, 1e-12), 1.0 / pairs.shape[1])
        rooms, receptacles = len(self.room_names), len(self.receptacle_names)
        return [
            Placement(
                p,
                _unit_sum(_group_max(p, self._pair_room, rooms)),
                _unit_sum(_group_max(p, self._pair_receptacle, receptacles)),
            )
            for p in pairs
        ]

    def match(self, vectors: np.ndarray) -> PhraseMatch:
        """Soft room and receptacle matches of (N, 384) phrase embeddings."""
        to_rooms = vectors @ self._rooms.T
        to_receptacles = vectors @ self._receptacles.T
        to_objects = vectors @ self._objects.T

        def weighted(similarity: np.ndarray) -> np.ndarray:
            best = similarity.max(axis=1, keepdims=True)
            weight = np.clip((best - MATCH_FLOOR) / (MATCH_FULL - MATCH_FLOOR), 0.0, 1.0)
            return _softmax(similarity, self.match_temperature) * weight

        best = np.stack([to_objects.max(axis=1), to_rooms.max(axis=1), to_receptacles.max(axis=1)])
        return PhraseMatch(weighted(to_rooms), weighted(to_receptacles), best.argmax(axis=0))
