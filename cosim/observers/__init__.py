"""Observers: read-only hooks of a run (the in-memory table, CSV, progress, the Rerun recorder).

The Rerun recorder (:mod:`cosim.observers.rerun`) is imported on its own: it loads rerun-sdk.
"""

from cosim.observers.base import CSVWriter, Observer, ProgressBar, Table, format_block

__all__ = ["Observer", "Table", "CSVWriter", "ProgressBar", "format_block"]
