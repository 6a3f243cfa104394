"""Baselines run on the same perception, VLM, verification and controller as HEVEN. The
flat-memory baseline is a configuration of the search engine (`heven.bench.methods`); the
no-memory baseline explores by frontiers and verifies what it sees (`no_memory`)."""

from heven.agent.baselines.no_memory import NoMemoryConfig, NoMemoryPlanner

__all__ = ["NoMemoryConfig", "NoMemoryPlanner"]
