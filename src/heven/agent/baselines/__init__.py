"""heven.agent.baselines."""
