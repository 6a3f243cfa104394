"""The benchmark: episodes, metrics, runner and reports. Wires world, agent and vlm together."""
