"""heven.agent.search."""
