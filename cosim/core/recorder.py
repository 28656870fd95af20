"""Recording: which values a run records, reading them as rows, and the finite check.

A row holds the recorded numeric values in :attr:`Recorder.columns` order, read
through the exchange's published readers (a multi-rate slave's held value
until its step ends); String columns are read apart (:meth:`Recorder.read_text`).
Every recorded row, and every connected output even when not recorded, is
checked for NaN and infinity: the first non-finite value stops the run with
an error naming the slave, the output and the time.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from cosim.core.exchange import Exchange, Link
from cosim.errors import ConfigurationError, NonFiniteError
from cosim.slaves.base import Slave

__all__ = ["Recorder"]


#: arrays up to this size are summed as Python floats (numpy's reduction costs more for them)
_SMALL = 32


def _sum(x: np.ndarray) -> float:
    """The sum of the values of ``x`` (in some order: only its finiteness is used)."""
    return sum(x.tolist()) if len(x) <= _SMALL else float(x.sum())


class Recorder:
    """The recorded columns of one execution and how to read them.

    Parameters
    ----------
    slaves : mapping of str to Slave
    links : sequence of Link
    exchange : Exchange
        Its published readers are used (made here, before
        :meth:`Exchange.finish`).
    record : 'outputs', 'connected' or sequence of str
        Every numeric output, only the connected ones, or the listed
        ``component.port`` / ``component.variable`` names.
    name : str
        For messages.

    Attributes
    ----------
    columns : list of str
        The numeric columns, ``component.variable`` (FMI scalar names).
    text_columns : list of str
        The String columns (not in the numeric rows).

    Raises
    ------
    ConfigurationError
        A listed name that is no component or no variable of it.
    """

    def __init__(self, slaves: Mapping[str, Slave], links: Sequence[Link], exchange: Exchange,
                 record: str | Sequence[str] = "outputs", name: str = "system") -> None:
        self.name = name
        self._record = record
        self._links = list(links)
        slaves = dict(slaves)
        cols, text = self._recorded_columns(slaves)
        self.columns = [f"{c}.{v}" for c, v in cols]
        # String columns: not in the numeric table, in RunResult.text and the CSV (after the numbers)
        self.text_columns = [f"{c}.{v}" for c, v in text]
        self._text_readers: list[Callable[[], list[str]]] = []
        by_text: dict[str, list[str]] = {}
        for c, v in text:
            by_text.setdefault(c, []).append(v)
        for c, names in by_text.items():
            self._text_readers.append(exchange.reader(c, names, text=True))
        self._col_slaves: list[tuple[str, Any, Callable[[], np.ndarray], list[str]]] = []
        by_slave: dict[str, list[tuple[int, str]]] = {}
        for i, (c, v) in enumerate(cols):
            by_slave.setdefault(c, []).append((i, v))
        for c, items in by_slave.items():
            at = np.array([i for i, _ in items])
            idx: slice | np.ndarray = at
            if np.array_equal(at, np.arange(at[0], at[0] + len(at))):
                idx = slice(int(at[0]), int(at[0]) + len(at))  # a view: no gather or scatter per row
            # read_row copies the values into the row at once: the reader's own buffer will do
            self._col_slaves.append((c, idx, exchange.reader(c, [v for _, v in items], transfer=True),
                                     [v for _, v in items]))
        # connected outputs are checked for NaN even when not recorded (the recorded ones are in the row)
        recorded = set(cols)
        self._checks: list[tuple[str, list[str], Callable[[], np.ndarray]]] = []
        for link in self._links:
            if link.text:
                continue
            extra = [sc for sc in link.source_scalars if (link.source, sc) not in recorded]
            if extra:
                self._checks.append((link.source, extra, exchange.check_reader(link.source, extra)))

    def read_row(self) -> np.ndarray:
        """Current values of every numeric column (a new array)."""
        row = np.empty(len(self.columns))
        for _, idx, read, _ in self._col_slaves:
            row[idx] = read()
        return row

    def read_text(self) -> tuple[str, ...]:
        """Current values of every String column (empty when there are none)."""
        if not self._text_readers:
            return ()
        return tuple(x for read in self._text_readers for x in read())

    def check_finite(self, row: np.ndarray, t: float) -> None:
        """Raise :class:`~cosim.errors.NonFiniteError` naming slave, output and time if a value is not finite.

        ``row`` is a row from :meth:`read_row`; connected outputs that are not
        recorded are read and checked too.
        """
        # a finite sum means every value is finite (a NaN or an infinity makes the sum NaN or
        # infinite); a sum that overflows falls through to the search below, which finds nothing
        if math.isfinite(_sum(row)) and all(math.isfinite(_sum(read())) for _, _, read in self._checks):
            return
        for comp, idx, _, names in self._col_slaves:
            bad = [nm for nm, x in zip(names, row[idx]) if not math.isfinite(x)]
            if bad:
                raise NonFiniteError(f"slave {comp!r}: output {bad[0]} is {row[idx][names.index(bad[0])]} at t={t:.9g} s",
                                     slave=comp, time=t)
        for comp, sscal, read in self._checks:
            v = read()
            bad = [nm for nm, x in zip(sscal, v) if not math.isfinite(x)]
            if bad:
                raise NonFiniteError(f"slave {comp!r}: output {bad[0]} is {v[sscal.index(bad[0])]} at t={t:.9g} s",
                                     slave=comp, time=t)

    def _recorded_columns(self, slaves: Mapping[str, Slave]) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
        """``(numeric columns, String columns)`` as ``(component, scalar)``."""
        cols: list[tuple[str, str]] = []
        rec = self._record
        if rec == "outputs":
            for name, s in slaves.items():
                for pi in s.ports.values():
                    if pi.causality == "output":
                        cols += [(name, sc) for sc in pi.scalars]
        elif rec == "connected":
            seen = set()
            for link in self._links:
                for sc in link.source_scalars:
                    if (link.source, sc) not in seen:
                        seen.add((link.source, sc))
                        cols.append((link.source, sc))
        else:
            problems = []
            for r in rec:
                comp, _, var = r.partition(".")
                found = slaves.get(comp)
                if found is None:
                    problems.append(f"record {r!r}: no component {comp!r}; components are: {', '.join(slaves)}")
                elif var in found.ports:
                    cols += [(comp, sc) for sc in found.ports[var].scalars]
                elif var in found.variables:
                    cols.append((comp, var))
                else:
                    problems.append(f"record {r!r}: {comp} has no variable {var!r}; ports are: {', '.join(found.ports)}")
            if problems:
                raise ConfigurationError(problems, what=self.name)
        is_text = [slaves[c].variables[v].type == "String" if v in slaves[c].variables else False
                   for c, v in cols]
        return ([cv for cv, t in zip(cols, is_text) if not t], [cv for cv, t in zip(cols, is_text) if t])

