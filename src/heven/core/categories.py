"""Target categories of the benchmark and their size classes (paper Sec. 4.2, Fig. 10)."""

from heven.core.errors import InputError

SIZE_CLASSES: tuple[str, ...] = ("large", "medium", "small")

SIZE_CLASS_OF: dict[str, str] = {
    "backpack": "large",
    "bag": "large",
    "laptop": "large",
    "book": "medium",
    "hat": "medium",
    "wallet": "medium",
    "camera": "medium",
    "cellphone": "small",
    "watch": "small",
    "keys": "small",
}

TARGET_CATEGORIES: tuple[str, ...] = tuple(SIZE_CLASS_OF)


def size_class(category: str) -> str:
    """Size class ("large", "medium" or "small") of a target category."""
    try:
        return SIZE_CLASS_OF[category]
    except KeyError:
        known = ", ".join(TARGET_CATEGORIES)
        raise InputError(f"unknown target category {category!r} (known: {known})") from None
