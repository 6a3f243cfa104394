"""The offline VLM: MiniLM sentence embeddings plus Housekeep placement commonsense."""
