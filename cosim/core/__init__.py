"""The execution core: the time grid, value exchange, recording, the run loop, signals."""
