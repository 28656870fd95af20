"""Helpers the rest of the master shares that belong to no one part of it (zip archives read safely)."""
