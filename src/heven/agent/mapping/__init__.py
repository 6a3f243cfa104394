"""heven.agent.mapping."""
