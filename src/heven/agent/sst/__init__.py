"""heven.agent.sst."""
