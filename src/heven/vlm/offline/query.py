"""Reading a search query: the target category (open vocabulary) and its visual attributes.

"find my small brown leather wallet with a zip" -> category "wallet",
{"color": "brown", "material": "leather", "detail": "with a zip"} (sizes are dropped: no
detector reads them).
Only the first sentence that says more than a request counts ("I lost my camera. Can you
help?"). The request before a possessive ("search the home for my ...") is dropped. The category is
the longest known name (or synonym) ending the head noun phrase, else its last word in
singular; words before the first clause word ("with", "in", "on", ...) form the head. A
"with ..." / "that ..." clause becomes detail; an "in ..." / "on ..." clause is a location
(dropped) when it names a place (a room, a piece of furniture, "the house"), else a detail
("in a clear case").
"""

from __future__ import annotations

import re
from collections.abc import Collection

from heven.vlm.offline.vocabulary import (
    CLAUSE_WORDS,
    COLORS,
    DETAIL_WORDS,
    FILLER,
    GENERIC_PLACES,
    MATERIALS,
    POSSESSIVES,
    SIZES,
    SYNONYMS,
    VERBS_AFTER_HEAD,
    normalize,
)


def singular(word: str) -> str:
    """A plural English noun in singular (a heuristic: boxes -> box, batteries -> battery)."""
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith(("sses", "shes", "ches", "xes")):
        return word[:-2]
    if word.endswith("s") and not word.endswith(("ss", "us", "is")):
        return word[:-1]
    return word


def canonical(name: str, known: Collection[str]) -> str | None:
    """The known category that `name` (normalized) or its singular denotes, if any."""
    for form in (name, " ".join(singular(w) for w in name.split())):
        if form in SYNONYMS:
            return SYNONYMS[form]
        if form in known:
            return form
    return None


def _category(words: list[str], known: Collection[str]) -> tuple[str, list[str]]:
    """(category, modifier words before it) of the head words."""
    for size in range(min(3, len(words)), 0, -1):
        found = canonical(" ".join(words[-size:]), known)
        if found:
            return found, words[:-size]
    return singular(words[-1]), words[:-1]


def parse_query_text(
    query: str, known: Collection[str], places: Collection[str] = ()
) -> tuple[str, dict[str, str]]:
    """(category, attributes) of `query`; attributes hold "color", "material", "detail" when
    the query names them. `known` holds the category names to prefer, `places` the room and
    furniture names that make a clause a location (both normalized)."""
    words = _first_sentence(query)
    owner = next((i for i, w in enumerate(words) if w in POSSESSIVES), None)
    if owner is not None and owner + 1 < len(words):
        words = words[owner + 1 :]
    head: list[str] = []
    clause: list[str] = []
    for index, word in enumerate(words):
        if word in VERBS_AFTER_HEAD and head:  # "my keys are gone"
            break
        if word in CLAUSE_WORDS and head:
            clause = words[index:]
            if word not in DETAIL_WORDS and _names_place(clause, places):
                rest = next((i for i, w in enumerate(clause) if w in DETAIL_WORDS), len(clause))
                clause = clause[rest:]  # "on the table with a fob": the detail after it
            break
        if word not in FILLER:
            head.append(word)
    colors = [w for w in head if w in COLORS]
    materials = [w for w in head if w in MATERIALS]
    nouns = [w for w in head if w not in COLORS and w not in MATERIALS and w not in SIZES]
    if not nouns:
        return (normalize(query) or query.strip().lower()), {}
    category, modifiers = _category(nouns, known)
    attributes: dict[str, str] = {}
    if colors and not all(c in ("dark", "light", "bright", "pale") for c in colors):
        attributes["color"] = " ".join(colors)
    if materials:
        attributes["material"] = " ".join(materials)
    detail = ", ".join(part for part in (" ".join(modifiers), " ".join(clause)) if part)
    if detail:
        attributes["detail"] = detail
    return category, attributes


def _first_sentence(query: str) -> list[str]:
    """The normalized words of the first sentence of `query` holding a non-filler word (all
    of it if none does)."""
    sentences = [normalize(part).split() for part in re.split(r"[.!?;]+", query)]
    return next((s for s in sentences if any(w not in FILLER for w in s)), normalize(query).split())


def _names_place(words: list[str], places: Collection[str]) -> bool:
    """Whether the clause `words` names a place: a generic one or one of `places`."""
    text = f" {' '.join(words)} "
    return any(w in GENERIC_PLACES for w in words) or any(f" {p} " in text for p in places)
