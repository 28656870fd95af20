"""Helpers the parts of the master share: zip archives read safely, framed pipes to worker processes."""
