"""Hardware- and world-free stand-ins for tests: an analytic box world and a kinematic robot."""
