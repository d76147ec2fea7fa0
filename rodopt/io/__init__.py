"""Reading and writing runs on disk."""
