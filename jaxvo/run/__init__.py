"""The application layer: host loops over sequences (online adaptation, its checkpoints)."""
