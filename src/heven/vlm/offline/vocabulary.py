"""Words the offline model reads queries and texts with: colours, materials, filler words,
category synonyms, and the splitting of a description into phrases."""

from __future__ import annotations

import re

COLORS = frozenset(
    [
        "black",
        "white",
        "grey",
        "gray",
        "silver",
        "gold",
        "golden",
        "red",
        "pink",
        "orange",
        "yellow",
        "green",
        "blue",
        "navy",
        "purple",
        "violet",
        "brown",
        "beige",
        "tan",
        "cream",
        "khaki",
        "maroon",
        "teal",
        "turquoise",
        "cyan",
        "magenta",
        "rose",
        "mint",
        "olive",
        "lime",
        "burgundy",
        "wine",
        "coral",
        "peach",
        "lavender",
        "lilac",
        "plum",
        "ivory",
        "charcoal",
        "bronze",
        "copper",
        "mustard",
        "rust",
        "taupe",
        "multicoloured",
        "multicolored",
        "dark",
        "light",
        "bright",
        "pale",
    ]
)
SHADES = frozenset({"dark", "light", "bright", "pale"})
MATERIALS = frozenset(
    [
        "leather",
        "faux",
        "synthetic",
        "vegan",
        "metal",
        "metallic",
        "plastic",
        "wooden",
        "wood",
        "fabric",
        "cloth",
        "cotton",
        "wool",
        "woolen",
        "canvas",
        "denim",
        "nylon",
        "paper",
        "cardboard",
        "glass",
        "ceramic",
        "rubber",
        "steel",
        "aluminium",
        "aluminum",
        "suede",
        "silk",
        "straw",
        "felt",
        "linen",
        "polyester",
        "leatherette",
        "titanium",
        "carbon",
        "bamboo",
        "cork",
        "acrylic",
        "resin",
        "porcelain",
        "brass",
        "velvet",
    ]
)
FILLER = frozenset(
    [
        "a",
        "an",
        "the",
        "my",
        "our",
        "your",
        "his",
        "her",
        "their",
        "its",
        "this",
        "that",
        "these",
        "those",
        "please",
        "find",
        "where",
        "is",
        "are",
        "was",
        "were",
        "can",
        "could",
        "you",
        "i",
        "me",
        "we",
        "look",
        "looking",
        "for",
        "search",
        "searching",
        "locate",
        "get",
        "bring",
        "show",
        "help",
        "lost",
        "missing",
        "misplaced",
        "left",
        "have",
        "has",
        "put",
        "some",
        "one",
        "pair",
        "of",
        "to",
        "go",
        "see",
        "seen",
        "it",
        "up",
    ]
)
#: Words whose next word starts the head noun phrase: the owner's ("search the home for my").
POSSESSIVES = frozenset(["my", "our", "your", "his", "her", "their"])

#: Size words: a query may say them, but no detector reads them; the parser drops them.
SIZES = frozenset(["small", "little", "tiny", "big", "large", "huge", "old", "new", "mini"])

#: Verbs that end the head noun phrase when they follow it; what comes after is dropped.
VERBS_AFTER_HEAD = frozenset(["is", "are", "was", "were", "has", "have", "had", "went", "got"])

#: Place words that make an "in ..." / "on ..." clause a location, besides room and furniture
#: names.
GENERIC_PLACES = frozenset(
    ["home", "house", "apartment", "flat", "room", "floor", "place", "somewhere", "here"]
)

#: Spellings of a category mapped to the benchmark's name for it (plain English synonyms).
SYNONYMS: dict[str, str] = {
    "phone": "cellphone",
    "cell phone": "cellphone",
    "mobile": "cellphone",
    "mobile phone": "cellphone",
    "smartphone": "cellphone",
    "smart phone": "cellphone",
    "iphone": "cellphone",
    "key": "keys",
    "keyring": "keys",
    "key ring": "keys",
    "keychain": "keys",
    "car keys": "keys",
    "house keys": "keys",
    "wristwatch": "watch",
    "smartwatch": "watch",
    "billfold": "wallet",
    "rucksack": "backpack",
    "notebook computer": "laptop",
    "cap": "hat",
}
#: Furniture names mapped to the Housekeep receptacle they are a kind of (plain English: a
#: desk is a table, a dresser a chest of drawers). Housekeep's 32 receptacle names lack them,
#: and MiniLM's nearest name is often not furniture at all ("dresser": carpet, "desk": office
#: chair); a phrase found here is matched as the receptacle it maps to.
FURNITURE: dict[str, str] = {
    "desk": "table",
    "side table": "table",
    "end table": "table",
    "bedside table": "table",
    "nightstand": "table",
    "night stand": "table",
    "dining table": "table",
    "kitchen table": "table",
    "writing desk": "table",
    "dresser": "chest",
    "chest of drawers": "chest",
    "drawers": "chest",
    "wardrobe": "top cabinet",
    "cupboard": "bottom cabinet",
    "sideboard": "bottom cabinet",
    "cabinet": "bottom cabinet",
    "tv stand": "console table",
    "tv cabinet": "console table",
    "media console": "console table",
    "shelving unit": "shelf",
    "bookshelf": "shelf",
    "bookcase": "shelf",
    "shelves": "shelf",
    "armchair": "sofa chair",
    "couch": "sofa",
    "ottoman": "stool",
    "bench": "stool",
    "vanity": "sink",
    "kitchen island": "counter",
    "countertop": "counter",
    "desk chair": "office chair",
}
#: Words that end the head noun phrase of a query and start its detail or location.
CLAUSE_WORDS = frozenset(
    [
        "with",
        "that",
        "which",
        "who",
        "having",
        "without",
        "on",
        "in",
        "near",
        "under",
        "by",
        "at",
        "from",
    ]
)
DETAIL_WORDS = frozenset({"with", "having", "without", "that", "which"})

_PHRASE_SPLIT = re.compile(r"\s*(?:[,;:.()\[\]\n|/]|\band\b|\bwith\b|\bon\b|\bof\b)\s*")
_NON_WORD = re.compile(r"[^a-z0-9' -]+")


def normalize(text: str) -> str:
    """Lower case, underscores as spaces, punctuation dropped, single spaces."""
    return " ".join(_NON_WORD.sub(" ", text.lower().replace("_", " ")).split())


def phrases(text: str) -> list[str]:
    """The noun phrases of a description, e.g. "table: mug, red book" -> [table, mug, red book].

    Filler words are removed and duplicates kept once, in order of appearance.
    """
    found: list[str] = []
    for piece in _PHRASE_SPLIT.split(text.lower().replace("_", " ")):
        words = [w for w in normalize(piece).split() if w not in FILLER and not w.isdigit()]
        phrase = " ".join(words)
        if phrase and phrase not in found:
            found.append(phrase)
    return found
