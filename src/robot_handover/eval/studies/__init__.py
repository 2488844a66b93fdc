"""Studies that reproduce the papers' experiments as batch runs."""
