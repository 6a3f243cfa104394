"""The simulated world: ground truth that only the simulation and the metrics may read."""
