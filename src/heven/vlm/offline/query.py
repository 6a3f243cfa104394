"""Reading a search query: the target category (open vocabulary) and its visual attributes.

"find my small brown leather wallet with a zip" -> category "wallet",
{"color": "brown", "material": "leather", "detail": "small, with a zip"}.
The category is the longest known name (or synonym) ending the head noun phrase, else its
last word in singular; words before the first clause word ("with", "in", "on", ...) form the
head, a "with ..." / "that ..." clause becomes detail, a location clause is dropped.
"""

from __future__ import annotations

from collections.abc import Collection

from heven.vlm.offline.vocabulary import (
    CLAUSE_WORDS,
    COLORS,
    DETAIL_WORDS,
    FILLER,
    MATERIALS,
    SYNONYMS,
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


def parse_query_text(query: str, known: Collection[str]) -> tuple[str, dict[str, str]]:
    """(category, attributes) of `query`; attributes hold "color", "material", "detail" when
    the query names them. `known` holds the category names to prefer (normalized)."""
    words = normalize(query).split()
    head: list[str] = []
    clause: list[str] = []
    for index, word in enumerate(words):
        if word in CLAUSE_WORDS and head:
            clause = words[index:] if word in DETAIL_WORDS else []
            break
        if word not in FILLER:
            head.append(word)
    colors = [w for w in head if w in COLORS]
    materials = [w for w in head if w in MATERIALS]
    nouns = [w for w in head if w not in COLORS and w not in MATERIALS]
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
