"""Small helpers shared by the parts of the master (pipes to worker processes)."""
