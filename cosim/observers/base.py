"""Read-only observers of a run: the in-memory table, CSV, progress bar.

An observer has ``start(run)`` (``run`` is the
:class:`~cosim.core.description.RunDescription`), ``record(n, t, row, text)``
(after every recorded step: the values of ``run.columns`` and the String
values of ``run.text_columns``) and ``finish(run, error)`` (always called,
also after an exception or Ctrl-C, so what was computed is saved). Observers
only read: they never change the run. The Rerun recorder lives in
:mod:`cosim.observers.rerun`.
"""

from __future__ import annotations

import csv
import io
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO, TextIO

import numpy as np

from cosim.errors import OutputError

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from cosim.core.description import RunDescription

try:  # a core dependency; without it the writer falls back to repr (same values, slower)
    import orjson as _orjson
except ImportError:  # pragma: no cover - only on a host without the package
    _orjson = None  # type: ignore[assignment]

__all__ = ["Observer", "Table", "CSVWriter", "ProgressBar", "format_block"]


class Observer:
    """Base observer: does nothing (see the module docstring for the calls)."""

    def start(self, run: "RunDescription") -> None:
        """Called once before the first recorded row, with what the run is."""

    def record(self, n: int, t: float, row: np.ndarray, text: tuple[str, ...] = ()) -> None:
        """Called after every recorded step: base step ``n``, time ``t`` (s), the numeric row and the String values.

        ``row`` is the observer's to read during the call only (copy what is kept).
        """

    def finish(self, run: "RunDescription | None", error: BaseException | None) -> None:
        """Called once at the end, whatever happened (``error``: why the run stopped, or None)."""


class Table(Observer):
    """The results table in memory: every recorded row, as :class:`cosim.core.execution.RunResult` returns it.

    Rows are kept in numpy blocks of ``block`` rows (no Python object per row).
    """

    def __init__(self, block: int = 4096) -> None:
        self.block = max(1, int(block))
        self._blocks: list[np.ndarray] = []
        self._k = 0
        self._text: list[tuple[str, ...]] = []
        self._keep_text = False

    def start(self, run: "RunDescription") -> None:
        self._blocks = []
        self._k = self.block
        self._width = 1 + len(run.columns)
        self._text.clear()
        self._keep_text = bool(run.text_columns)

    def record(self, n: int, t: float, row: np.ndarray, text: tuple[str, ...] = ()) -> None:
        if self._k == self.block:
            self._blocks.append(np.empty((self.block, self._width)))
            self._k = 0
        b = self._blocks[-1]
        b[self._k, 0] = t
        b[self._k, 1:] = row
        self._k += 1
        if self._keep_text:
            self._text.append(tuple(text))

    def _all(self) -> np.ndarray | None:
        if not self._blocks:
            return None
        return np.concatenate(self._blocks[:-1] + [self._blocks[-1][:self._k]])

    def text(self) -> list[tuple[str, ...]]:
        """Recorded String values, one tuple per row (``run.text_columns``)."""
        return list(self._text)

    def times(self) -> np.ndarray:
        """Recorded times (s)."""
        a = self._all()
        return a[:, 0].copy() if a is not None else np.zeros(0)

    def values(self, n_columns: int) -> np.ndarray:
        """Recorded rows, shape ``(n_rows, n_columns)``."""
        a = self._all()
        return a[:, 1:] if a is not None else np.zeros((0, n_columns))


def _text_lines(rows: list[tuple[str, ...]]) -> list[bytes]:
    """Each tuple of String values as one RFC 4180 CSV line (the csv module quotes), CRLF ended."""
    sio = io.StringIO()
    w = csv.writer(sio, lineterminator="\r\n")  # RFC 4180: CRLF; CR and LF in fields get quoted
    ends = [0]
    for r in rows:
        w.writerow(r)
        ends.append(sio.tell())
    text = sio.getvalue()
    return [text[a:b].encode("utf-8") for a, b in zip(ends, ends[1:])]


def format_block(block: np.ndarray, text: list[tuple[str, ...]] | None = None, *, fast: bool = True) -> bytes:
    """A block of rows as CSV lines: numbers, then the String values (quoted as RFC 4180 says), CRLF.

    Parameters
    ----------
    block : numpy.ndarray
        Shape ``(rows, columns)``, float64: one CSV line per row.
    text : list of tuple of str, optional
        One tuple of String values per row, written after the numbers.
    fast : bool
        Format the numbers with orjson (compiled, the whole row in one call); ``False``, or a
        host without orjson, or a block with a NaN or an infinity (which orjson cannot write),
        formats them with Python's ``repr``.

    Returns
    -------
    bytes
        UTF-8 text, every line ended by CRLF. Every number is the shortest decimal that reads
        back to the same double (``float(text) == value`` bit for bit, -0.0 included); an
        integer keeps its ``.0``. The two paths may differ in the exponent form only (orjson
        ``0.00001``, ``1e-7``, ``1e+16``; repr ``1e-05``, ``1e-07``, ``1e+16``), which every
        reader of decimal floats reads as the same double. NaN and infinities (the master
        refuses non-finite rows before they get here) are written ``nan``, ``inf``, ``-inf``.
    """
    block = np.ascontiguousarray(block, dtype=np.float64)
    if block.ndim != 2:
        raise ValueError(f"format_block: expected a 2-D block of rows, got shape {block.shape}")
    if fast and _orjson is not None and np.isfinite(block).all():
        opt = _orjson.OPT_SERIALIZE_NUMPY
        dumps = _orjson.dumps
        nums = [dumps(r, option=opt)[1:-1] for r in block]  # "[a,b,c]" -> "a,b,c"
    else:
        nums = [",".join(map(repr, r)).encode() for r in block.tolist()]
    if text is None:
        return b"\r\n".join(nums) + b"\r\n" if nums else b""
    if len(text) != len(nums):
        raise ValueError(f"format_block: {len(nums)} rows of numbers but {len(text)} rows of String values")
    return b"".join([n + b"," + t for n, t in zip(nums, _text_lines(text))])


def _reason(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc)


class CSVWriter(Observer):
    """Writes the results table as CSV: ``time`` then ``component.variable`` columns.

    Fields are quoted as RFC 4180 says (the :mod:`csv` module: a field with a
    comma, a quote or a line break is quoted, quotes doubled), so any variable
    name or String value reads back the same; lines end with CRLF, as RFC 4180
    says (so a CR inside a field is quoted too). Numbers are
    written in the shortest form that reads back to the same double
    (:func:`format_block`: orjson's compiled formatter, one call per row).

    Rows are collected in a numpy block of ``flush_every`` rows, which is
    formatted at once and flushed: a run that fails, is
    interrupted or killed leaves every block written up to then
    (:attr:`saved_until` is the time of the last row on disk). A file that
    cannot be written (unwritable place, disk full) raises
    :class:`~cosim.errors.OutputError` naming it and what it holds; a regular
    file is then cut back to its last whole block, so it stays a valid table
    up to :attr:`saved_until`.
    """

    def __init__(self, path: str | Path, flush_every: int = 200) -> None:
        self.path = Path(path)
        self.flush_every = max(1, int(flush_every))
        self._f: BinaryIO | None = None
        self._k = 0
        #: time of the last row written to disk (None before the first block)
        self.saved_until: float | None = None
        #: the write error, once the file could not be written
        self.failed: BaseException | None = None

    @property
    def target(self) -> str:
        """The file, for messages."""
        return str(self.path)

    def held(self) -> str:
        """What the file holds after a write error (for messages)."""
        return (f"{self.path} is partial: rows up to t={self.saved_until:.9g} s" if self.saved_until is not None
                else f"{self.path} holds no rows")

    def _error(self, exc: BaseException, doing: str) -> OutputError:
        self.failed = exc
        out = OutputError(f"cannot {doing} the CSV file {self.path}: {_reason(exc)} ({self.held()})")
        out.errno = getattr(exc, "errno", None)
        return out

    def start(self, run: "RunDescription") -> None:
        self._text = list(run.text_columns)
        self._buf = np.empty((self.flush_every, 1 + len(run.columns)))
        self._tbuf: list[tuple[str, ...]] = []
        self._k = 0
        self.saved_until, self.failed = None, None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._good = 0
            self._f = open(self.path, "wb")
            self._f.write(_text_lines([("time", *run.columns, *self._text)])[0])
            self._f.flush()
            self._good = self._f.tell()
        except (OSError, csv.Error) as exc:
            self._close_quietly()
            raise self._error(exc, "write") from None

    def record(self, n: int, t: float, row: np.ndarray, text: tuple[str, ...] = ()) -> None:
        if self._f is None:
            return
        self._buf[self._k, 0] = t
        self._buf[self._k, 1:] = row
        if self._text:
            self._tbuf.append(tuple(text))
        self._k += 1
        if self._k == self.flush_every:
            self._write()

    def _write(self) -> None:
        if not self._k or self._f is None:
            return
        block = self._buf[:self._k]
        try:
            # String columns after the numbers (the csv module quotes them)
            self._f.write(format_block(block, self._tbuf if self._text else None))
            self._f.flush()
            self._good = self._f.tell()
        except (OSError, csv.Error) as exc:
            self._close_quietly()
            raise self._error(exc, "write") from None
        self.saved_until = float(block[-1, 0])
        self._k = 0
        self._tbuf = []

    def _close_quietly(self) -> None:
        """Drop the file after a write error, cut back to the last whole block."""
        f, self._f = self._f, None
        if f is None:
            return
        try:
            regular = os.path.isfile(self.path)
            if regular:
                f.raw.truncate(self._good)  # type: ignore[attr-defined]  # bytes left in the buffer are dropped with it
        except (OSError, AttributeError):
            pass
        try:
            f.close()
        except OSError:
            pass
        if regular:
            try:
                os.truncate(self.path, self._good)  # close() may have flushed a last partial row
            except OSError:
                pass

    def finish(self, run: "RunDescription | None", error: BaseException | None) -> None:
        if self._f is None:
            return
        self._write()
        f, self._f = self._f, None
        try:
            f.close()
        except OSError as exc:
            raise self._error(exc, "close") from None


class ProgressBar(Observer):
    """A one-line progress bar on a terminal (nothing when not a terminal)."""

    def __init__(self, stream: TextIO | None = None, force: bool = False, width: int = 30) -> None:
        # sys.stderr when the bar is made, not when this module was imported (pytest's capture
        # replaces and closes it between tests)
        self.stream = sys.stderr if stream is None else stream
        self.enabled = force or (hasattr(self.stream, "isatty") and self.stream.isatty())
        self.width = width
        self._last = 0.0

    def start(self, run: "RunDescription") -> None:
        self._n = max(1, run.n_steps)
        self._t0 = time.perf_counter()
        self._tstop = run.time_of(run.n_steps)

    def record(self, n: int, t: float, row: np.ndarray, text: tuple[str, ...] = ()) -> None:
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

    def finish(self, run: "RunDescription | None", error: BaseException | None) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
