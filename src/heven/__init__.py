"""HEVEN: hierarchical scene memory for VLM-driven small-object search on mobile robots."""

__version__ = "0.1.0"
