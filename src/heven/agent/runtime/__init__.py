"""heven.agent.runtime."""
