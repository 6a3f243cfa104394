"""What runs on the robot: it sees Observations and the VLM, never the world."""
