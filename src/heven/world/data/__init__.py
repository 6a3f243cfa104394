"""Data files of heven.world (see docs/assets.md)."""
