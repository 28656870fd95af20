"""The co-simulation master: systems, slaves, algorithms, observers, CLI."""
