"""heven.agent.perception."""
