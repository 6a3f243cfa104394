"""VLM backends behind core's protocol."""
