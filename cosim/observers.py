"""Read-only observers of a run: the in-memory table, CSV, progress bar.

An observer has ``start(ex)``, ``record(n, t, row)`` (after every recorded
step, with the values of ``ex.columns``) and ``finish(ex, error)`` (always
called, also after an exception or Ctrl-C, so what was computed is saved).
The Rerun recorder lives in :mod:`cosim.rerun_observer`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

__all__ = ["Observer", "Table", "CSVWriter", "ProgressBar"]


class Observer:
    """Base observer: does nothing."""

    def start(self, ex: Any) -> None:
        """Called once before the first recorded row."""

    def record(self, n: int, t: float, row: np.ndarray) -> None:
        """Called after every recorded step."""

    def finish(self, ex: Any, error: BaseException | None) -> None:
        """Called once at the end, whatever happened."""


class Table(Observer):
    """The results table in memory: every recorded row, as :class:`cosim.execution.RunResult` returns it."""

    def __init__(self) -> None:
        self._times: list[float] = []
        self._rows: list[np.ndarray] = []
        self._text: list[tuple[str, ...]] = []
        self._ex: Any = None

    def start(self, ex: Any) -> None:
        self._times.clear()
        self._rows.clear()
        self._text.clear()
        self._ex = ex if getattr(ex, "text_columns", None) else None

    def record(self, n: int, t: float, row: np.ndarray) -> None:
        self._times.append(t)
        self._rows.append(row)
        if self._ex is not None:
            self._text.append(tuple(self._ex.text_row))

    def text(self) -> list[tuple[str, ...]]:
        """Recorded String values, one tuple per row (``ex.text_columns``)."""
        return list(self._text)

    def times(self) -> np.ndarray:
        """Recorded times (s)."""
        return np.array(self._times)

    def values(self, n_columns: int) -> np.ndarray:
        """Recorded rows, shape ``(n_rows, n_columns)``."""
        return np.array(self._rows) if self._rows else np.zeros((0, n_columns))


class CSVWriter(Observer):
    """Writes the results table as CSV: ``time`` then ``component.variable`` columns.

    Rows are streamed to the file and flushed every ``flush_every`` rows, so a
    run that fails or is interrupted leaves every row computed up to then.
    """

    def __init__(self, path: str | Path, flush_every: int = 200) -> None:
        self.path = Path(path)
        self.flush_every = flush_every
        self._f: TextIO | None = None
        self._k = 0

    def start(self, ex: Any) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "w", newline="")
        self._text = list(getattr(ex, "text_columns", []))
        self._ex = ex
        self._f.write(",".join(["time", *ex.columns, *self._text]) + "\n")

    def record(self, n: int, t: float, row: np.ndarray) -> None:
        assert self._f is not None
        parts = [repr(float(t)), *map(repr, row.tolist())]
        if self._text:  # String columns after the numbers, quoted as CSV wants
            parts += [_csv_text(x) for x in self._ex.text_row]
        self._f.write(",".join(parts) + "\n")
        self._k += 1
        if self._k % self.flush_every == 0:
            self._f.flush()

    def finish(self, ex: Any, error: BaseException | None) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None


def _csv_text(x: str) -> str:
    if any(ch in x for ch in ',"\n\r') or x != x.strip():
        return '"' + x.replace('"', '""') + '"'
    return x


class ProgressBar(Observer):
    """A one-line progress bar on a terminal (nothing when not a terminal)."""

    def __init__(self, stream: TextIO | None = None, force: bool = False, width: int = 30) -> None:
        # sys.stderr when the bar is made, not when this module was imported (pytest's capture
        # replaces and closes it between tests)
        self.stream = sys.stderr if stream is None else stream
        self.enabled = force or (hasattr(stream, "isatty") and stream.isatty())
        self.width = width
        self._last = 0.0

    def start(self, ex: Any) -> None:
        self._n = max(1, ex.n_steps)
        self._t0 = time.perf_counter()
        self._tstop = ex.time_of(ex.n_steps)

    def record(self, n: int, t: float, row: np.ndarray) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and n < self._n:
            return
        self._last = now
        frac = n / self._n
        bar = "#" * int(frac * self.width)
        el = now - self._t0
        eta = el / frac - el if frac > 0 else 0.0
        self.stream.write(f"\r[{bar:<{self.width}}] {100 * frac:5.1f}%  t={t:.4g}/{self._tstop:.4g} s  "
                          f"{el:5.1f} s elapsed, {eta:5.1f} s left ")
        self.stream.flush()

    def finish(self, ex: Any, error: BaseException | None) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
