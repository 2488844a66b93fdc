"""Studies that reproduce the papers\x27 experiments."""
