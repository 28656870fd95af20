"""Running a built system: the execution that owns the slaves and moves values.

Master time is an integer count ``n`` of base macro steps; the time of step
``n`` is ``t0 + n * h`` (never accumulated). A slave with step multiple ``m``
steps at every ``n`` divisible by ``m``, over ``m * h`` (clipped at the stop
time); its outputs are published when master time reaches the end of that
step and held in between, so no slave or recorder ever sees a value before its
time (see :meth:`Execution.publish`).

An :class:`Execution` is made of named records only: :class:`Member` (a slave,
its step multiple and the parameters to set), :class:`Link` (which scalars of
one slave drive which of another), and an :class:`~cosim.algorithms.base.Algorithm`
object. It does not know :class:`~cosim.system.system.System`, which builds it
(:meth:`cosim.system.system.System.build`), nor how slaves were found.
"""

from __future__ import annotations

import math
import numbers
import uuid
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from components.errors import CosimError

from cosim.algorithms.base import Algorithm, graph_order
from cosim.errors import ConfigurationError, ExecutionClosed, Interrupted, NonFiniteError, TerminationRequested
from cosim.observers.base import Observer, Table
from cosim.core.signals import deferred, signal_name
from cosim.slaves.base import Slave

__all__ = ["Execution", "Member", "Link", "RunResult", "DEFAULT_MAX_STEPS", "step_count", "seconds"]

#: The most base macro steps a run may have unless told otherwise (``max_steps`` in ``[system]``,
#: ``--max-steps``, ``System(max_steps=...)``): 1e8 steps is about a day of the paper system.
DEFAULT_MAX_STEPS = 100_000_000


def seconds(x: Any) -> float | None:
    """``x`` as a float number of seconds, or None when it is not a real number.

    Python and numpy numbers are accepted (not booleans); a numpy float of less
    than double precision is taken at its shortest decimal, so ``np.float32(0.1)``
    is 0.1 s and not 0.10000000149 s.
    """
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        return None
    if isinstance(x, np.floating) and np.finfo(type(x)).bits < 64:
        return float(str(x))
    return float(x)


def step_count(start_time: float, stop_time: float, macro_step: float,
               max_steps: int = DEFAULT_MAX_STEPS) -> tuple[int, str | None]:
    """``(number of base steps, None)`` for valid times, else ``(0, the problem)``.

    The times must be finite, ``stop > start``, ``macro_step > 0``, the run a
    whole number (at least one) of macro steps, no more than ``max_steps`` of
    them, and the macro step large enough to move the time at ``start`` and
    ``stop`` (double precision).
    """
    h, t0, t1 = (seconds(x) for x in (macro_step, start_time, stop_time))
    if h is None or not math.isfinite(h) or h <= 0:
        return 0, f"macro step must be a number > 0 s, got {macro_step!r}"
    if t0 is None or t1 is None or not (math.isfinite(t0) and math.isfinite(t1)):
        return 0, f"start and stop time must be finite numbers, got {start_time!r} and {stop_time!r}"
    if t1 <= t0:
        return 0, f"stop time {t1!r} s must be after start time {t0!r} s"
    if isinstance(max_steps, (bool, np.bool_)) or not isinstance(max_steps, numbers.Integral) or max_steps < 1:
        return 0, f"max_steps must be an integer >= 1, got {max_steps!r}"
    n = (t1 - t0) / h
    if not math.isfinite(n) or n > max_steps + 0.5:
        return 0, (f"(stop time - start time) / macro step = {t1 - t0!r} s / {h!r} s = {n:.3g} steps, more than "
                   f"max_steps = {int(max_steps)} (raise max_steps in [system], --max-steps, or take a longer step)")
    if t0 + h == t0 or t1 + h == t1:
        return 0, (f"macro step {h!r} s is too small to advance the time near {max(abs(t0), abs(t1))!r} s "
                   "(double precision)")
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        return 0, f"stop time - start time = {t1 - t0!r} s is not a whole number of macro steps of {h!r} s"
    if round(n) < 1:
        return 0, f"macro step {h!r} s is longer than the run ({t1 - t0!r} s)"
    return int(round(n)), None


@dataclass
class Member:
    """One slave of an execution.

    Attributes
    ----------
    slave : Slave
    step_multiple : int
        The slave steps every this many base macro steps.
    parameters : dict
        Values set before initialisation (scalar FMI names or whole ports);
        structural parameters are already consumed by the resolver.
    """

    slave: Slave
    step_multiple: int = 1
    parameters: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Link:
    """Scalars ``source_scalars`` of slave ``source`` drive ``target_scalars`` of ``target``.

    ``convert`` (``"real"``, ``"integer"``, ``"boolean"``) converts numeric values on the
    way; ``text`` moves String values.
    """

    source: str
    source_scalars: tuple[str, ...]
    target: str
    target_scalars: tuple[str, ...]
    convert: str | None = None
    text: bool = False


def _converted(write: Callable[[np.ndarray], None], convert: str | None) -> Callable[[np.ndarray], None]:
    if convert == "integer":
        return lambda a: write(np.rint(a))
    if convert == "boolean":
        return lambda a: write((np.asarray(a) != 0).astype(float))
    return write


def _merged(links: Sequence[Link], slaves: Mapping[str, Slave]) -> list[Link]:
    """The links with every group of one source, one target and one way of moving merged into one.

    One get and one set per source/destination pair and macro step instead of
    one per connection. Numeric links merge only where the target scalars are
    of one FMI type (one set call); a scalar that two links would write stays
    in separate links (never happens in a checked system: one source per input).
    """
    groups: dict[tuple, list[Link]] = {}
    for link in links:
        dst = slaves[link.target].variables
        typ = "String" if link.text else {dst[s].type for s in link.target_scalars if s in dst}
        key = (link.source, link.target, link.convert, link.text,
               typ if isinstance(typ, str) else (next(iter(typ)) if len(typ) == 1 else id(link)))
        groups.setdefault(key, []).append(link)
    out = []
    for group in groups.values():
        if len(group) == 1:
            out.append(group[0])
            continue
        targets = [s for g in group for s in g.target_scalars]
        if len(set(targets)) != len(targets):
            out.extend(group)
            continue
        first = group[0]
        out.append(Link(first.source, tuple(s for g in group for s in g.source_scalars), first.target,
                        tuple(targets), first.convert, first.text))
    return out


@dataclass
class _Published:
    """Published view of a multi-rate slave's outputs: ``live`` read when its step ends."""

    live: Callable[[], np.ndarray]
    value: np.ndarray | None = None
    #: the scalars read (numeric ones: several readers of one slave are read in one call, see
    #: :meth:`Execution._publish_plan`)
    scalars: tuple[str, ...] = ()
    text: bool = False

    def refresh(self) -> None:
        self.value = self.live()


@dataclass
class _SharedRead:
    """The outputs of one source that several transfers move, read once per source version."""

    live: Callable[[], np.ndarray]
    seen: int | None = None  # the source version last read (None: read again)
    value: np.ndarray | None = None

    def slice(self, version: dict[str, int], name: str, start: int, stop: int) -> Callable[[], np.ndarray]:
        """A reader of elements ``start:stop`` of the shared read (a view, used at once by its transfer)."""
        def read() -> np.ndarray:
            v = version[name]
            if self.seen != v:
                self.value = self.live()
                self.seen = v
            return self.value[start:stop]
        return read


@dataclass(slots=True)
class _Transfer:
    """One link, compiled: read the (published) source, write the target.

    ``seen`` is the source version last moved (``None``: always move, the source
    may have direct feedthrough); ``live`` reads the source's current outputs
    (used at initialisation, before anything is published). A direct transfer
    (:meth:`cosim.slaves.base.Slave.direct_transfer`) has no ``read`` nor ``live``:
    ``write()`` moves the values.
    """

    source: str
    read: Callable[[], np.ndarray] | None
    write: Callable[..., None]
    live: Callable[[], np.ndarray] | None
    seen: int | None = None


def _combined_move(sources: list[str], reads: list[Callable[[], np.ndarray]], sizes: list[int],
                   write: Callable[[np.ndarray], None], seen: list[int | None],
                   version: dict[str, int]) -> Callable[[], None]:
    """One write of the outputs of several sources (see :meth:`Execution._combine_writes`).

    ``seen[k]`` is the version of ``sources[k]`` last moved (None: always move);
    nothing is moved when no part changed.
    """
    buf = np.empty(sum(sizes))
    parts = []
    start = 0
    for k, (src, read, size) in enumerate(zip(sources, reads, sizes)):
        parts.append((k, src, read, slice(start, start + size)))
        start += size

    def move() -> None:
        for k, src, _, _ in parts:
            s = seen[k]
            if s is None or version[src] != s:
                break
        else:
            return
        for _, _, read, sl in parts:
            buf[sl] = read()
        write(buf)
        for k, src, _, _ in parts:
            if seen[k] is not None:
                seen[k] = version[src]
    return move


def _no_publish(n: int) -> None:
    """The publish of a system without multi-rate slaves that something reads."""


@dataclass
class RunResult:
    """What a run returns: the recorded table and how it ended."""

    columns: list[str]
    time: np.ndarray
    values: np.ndarray
    wall_s: float
    steps: int
    error: BaseException | None = None
    calls: dict[str, int] = field(default_factory=dict)
    #: set when a slave requested termination: the run ended normally at its time
    terminated: TerminationRequested | None = None
    #: String columns (``component.variable``) and their values, one tuple per recorded row
    text_columns: list[str] = field(default_factory=list)
    text: list[tuple[str, ...]] = field(default_factory=list)

    def text_column(self, name: str) -> list[str]:
        """Values of one recorded String column."""
        try:
            i = self.text_columns.index(name)
        except ValueError:
            raise KeyError(f"no recorded String column {name!r}; they are: {', '.join(self.text_columns) or '(none)'}") from None
        return [row[i] for row in self.text]

    def column(self, name: str) -> np.ndarray:
        """Values of one recorded column (``component.variable``)."""
        try:
            return self.values[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no recorded column {name!r}; columns are: {', '.join(self.columns[:20])}"
                           + (" ..." if len(self.columns) > 20 else "")) from None


class Execution:
    """A built, checked system ready to run (usually made by :meth:`cosim.system.system.System.build`).

    Parameters
    ----------
    members : mapping of str to Member
        The slaves by name, in declaration order (initialisation follows the
        connection graph from there).
    links : sequence of Link
    algorithm : Algorithm
    start_time, stop_time, macro_step : float
        Seconds; the run has ``round((stop - start) / macro_step)`` base steps.
    record : 'outputs', 'connected' or list of str
        What the results table and observers get: every numeric output, only
        the connected ones, or the listed ``component.port`` /
        ``component.variable`` names.
    record_every : int
        Record every n-th base step (and the last).
    name : str
        For messages.
    observers : sequence of Observer
    max_steps : int
        The most base steps the run may have (:data:`DEFAULT_MAX_STEPS`); more is
        a :class:`~cosim.errors.ConfigurationError`.

    Raises
    ------
    ConfigurationError
        Times that are not finite numbers, not a whole number of steps or more
        than ``max_steps`` steps; an algorithm order that does not list every
        member exactly once.
    """

    def __init__(self, members: Mapping[str, Member], links: Sequence[Link], algorithm: Algorithm, *,
                 start_time: float = 0.0, stop_time: float = 1.0, macro_step: float = 1e-3,
                 record: str | Sequence[str] = "outputs", record_every: int = 1, name: str = "system",
                 observers: Sequence[Observer] = (), max_steps: int = DEFAULT_MAX_STEPS) -> None:
        self.name = name
        self.members = dict(members)
        self.names = list(self.members)
        self.slaves = {n: m.slave for n, m in self.members.items()}
        self.links = list(links)
        self.algorithm = algorithm
        self.observers = list(observers)
        self.record = record
        n_steps, problem = step_count(start_time, stop_time, macro_step, max_steps)
        problems = [problem] if problem else []
        problems += algorithm.order_problems(self.names) if isinstance(algorithm, Algorithm) else \
            [f"algorithm must be an Algorithm object, got {algorithm!r}"]
        if problems:
            raise ConfigurationError(problems, what=name)
        self.record_every = int(record_every)
        self.h = seconds(macro_step)
        self.t0 = seconds(start_time)
        self.stop_time = seconds(stop_time)
        self.n_steps = n_steps
        self.max_steps = int(max_steps)
        self.multiple = {n: int(m.step_multiple) for n, m in self.members.items()}
        self.calls = {n: 0 for n in self.members}
        self._compile()
        self.n = 0
        self.started = False
        self.closed = False
        #: the observers the last :meth:`run` started (their files exist)
        self.started_observers: list[Observer] = []
        self._recorded = -1  # the base step of the last recorded row
        self.terminated: TerminationRequested | None = None
        self._token = uuid.uuid4().hex  # marks this execution's snapshots

    # ------------------------------------------------------------ value movement
    def _reader(self, name: str, scalars: Sequence[str], text: bool = False,
                transfer: bool = False) -> Callable[[], Any]:
        """Reader of a slave's *published* outputs (``transfer``: its result is used at once, not kept).

        A slave stepping every base step publishes as it steps. A slave with step
        multiple ``m > 1`` that stepped at ``t_n`` holds its values at
        ``t_n+m`` internally from then on; they are published (visible to the
        other slaves and to the recorders) only when master time reaches
        ``t_n+m``, and until then the values of ``t_n`` are held.
        """
        slave = self.slaves[name]
        if self.multiple[name] == 1:
            return (slave.text_reader if text else slave.transfer_reader if transfer else slave.reader)(scalars)
        live = (slave.text_reader if text else slave.reader)(scalars)  # a new array: held until published
        pub = _Published(live, scalars=tuple(scalars), text=text)  # filled when the slaves are initialised
        self._published[name].append(pub)
        return lambda: pub.value

    def publish(self, n: int) -> None:
        """Publish the outputs of every multi-rate slave whose step ends at base step ``n``."""
        for name, m, refresh in self._publishing:
            if n % m == 0 or n == self.n_steps:
                refresh()
                self.version[name] += 1

    def publish_function(self) -> Callable[[int], None]:
        """:meth:`publish` as a function of ``n`` with its lookups done once (for the algorithms' macro steps)."""
        pubs = list(self._publishing)
        if not pubs:
            return _no_publish
        last, version = self.n_steps, self.version

        def publish(n: int) -> None:
            for name, m, refresh in pubs:
                if n % m == 0 or n == last:
                    refresh()
                    version[name] += 1
        return publish

    def _compile(self) -> None:
        self._published: dict[str, list[_Published]] = {n: [] for n in self.slaves}
        self._transfers: dict[str, list[_Transfer]] = {n: [] for n in self.slaves}
        self._shared: list[_SharedRead] = []
        links = _merged(self.links, self.slaves)
        self.version = {n: 0 for n in self.slaves}
        # a slave that can move values straight into the target (in-process components: port
        # to port, no array in between) does so where the master would read and write at once
        direct = {}
        for link in links:
            if not link.text and link.convert is None and self.multiple[link.source] == 1:
                move = self.slaves[link.source].direct_transfer(link.source_scalars, self.slaves[link.target],
                                                                link.target_scalars)
                if move is not None:
                    direct[id(link)] = move
        shared = self._shared_reads([link for link in links if id(link) not in direct])
        kept: list[Link] = []  # the links moved by a read and a write, in the order of their transfers
        for link in links:
            src = self.slaves[link.source]
            skip = src.no_feedthrough(link.source_scalars)
            if id(link) in direct:
                self._transfers[link.target].append(_Transfer(link.source, None, direct[id(link)], None,
                                                              -1 if skip else None))
                continue
            dst = self.slaves[link.target]
            write = (dst.text_writer(link.target_scalars) if link.text
                     else _converted(dst.writer(link.target_scalars), link.convert))
            read = shared.get(id(link)) or self._reader(link.source, link.source_scalars, link.text, transfer=True)
            self._transfers[link.target].append(_Transfer(
                link.source, read, write,
                (src.text_reader if link.text else src.transfer_reader)(link.source_scalars), -1 if skip else None))
            kept.append(link)
        # initialisation moves link by link (only from sources already initialised); stepping
        # moves the values several sources send one target in one write (one FMI set call)
        self._init_transfers = {n: list(trs) for n, trs in self._transfers.items()}
        self._combined_seen: list[list[int | None]] = []
        self._combine_writes(kept)
        cols, text = self._recorded_columns()
        self.columns = [f"{c}.{v}" for c, v in cols]
        # String columns: not in the numeric table, in RunResult.text and the CSV (after the numbers)
        self.text_columns = [f"{c}.{v}" for c, v in text]
        self._text_readers = []
        by_text: dict[str, list[str]] = {}
        for c, v in text:
            by_text.setdefault(c, []).append(v)
        for c, names in by_text.items():
            self._text_readers.append(self._reader(c, names, text=True))
        self.text_row: list[str] = []
        self._col_slaves = []
        by_slave: dict[str, list[tuple[int, str]]] = {}
        for i, (c, v) in enumerate(cols):
            by_slave.setdefault(c, []).append((i, v))
        for c, items in by_slave.items():
            idx = np.array([i for i, _ in items])
            if np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
                idx = slice(int(idx[0]), int(idx[0]) + len(idx))  # a view: no gather or scatter per row
            # read_row copies the values into the row at once: the reader's own buffer will do
            self._col_slaves.append((c, idx, self._reader(c, [v for _, v in items], transfer=True),
                                     [v for _, v in items]))
        # connected outputs are checked for NaN even when not recorded (the recorded ones are in the row)
        recorded = set(cols)
        self._checks = []
        for link in self.links:
            if link.text:
                continue
            extra = [sc for sc in link.source_scalars if (link.source, sc) not in recorded]
            if extra:
                self._checks.append((link.source, extra, self._reader(link.source, extra)))
        # the multi-rate slaves something reads (publish's loop, in declaration order)
        self._publishing = [(n, self.multiple[n], self._publish_plan(n)) for n, pubs in self._published.items()
                            if pubs]

    def _publish_plan(self, name: str) -> Callable[[], None]:
        """The function publishing slave ``name``: its numeric readers in one read, then each takes its part.

        One call (one FMI get per type) instead of one per reader; every
        published value is a new array, as each reader's own read gives.
        """
        pubs = self._published[name]
        numeric = [p for p in pubs if not p.text]
        if len(numeric) < 2:
            def refresh_each() -> None:
                for pub in pubs:
                    pub.refresh()
            return refresh_each
        union = list(dict.fromkeys(sc for p in numeric for sc in p.scalars))
        pos = {sc: i for i, sc in enumerate(union)}
        read_all = self.slaves[name].transfer_reader(union)
        parts = [(p, np.array([pos[sc] for sc in p.scalars], dtype=np.intp)) for p in numeric]
        others = [p for p in pubs if p.text]

        def refresh() -> None:
            values = read_all()
            for pub, idx in parts:
                pub.value = values[idx]  # a gather: a new array
            for pub in others:
                pub.refresh()
        return refresh

    def _combine_writes(self, links: Sequence[Link]) -> None:
        """Replace, in the stepping transfers, the links of several sources into one target by one write.

        Only numeric links without conversion from sources stepping every base
        step, into target scalars of one FMI type (each written once): each
        source is read into its part of one buffer, then one writer sets all of
        them. The values moved are the same; a part whose source has not
        changed since the last move is set again with the value it already has
        when another part changed (never happens in a Gauss-Seidel or Jacobi
        step: every such source steps between two moves).
        """
        by_target: dict[str, list[tuple[Link, _Transfer]]] = {}
        for name, trs in self._transfers.items():
            ours = [tr for tr in trs if tr.read is not None]
            mine = [link for link in links if link.target == name]
            by_target[name] = list(zip(mine, ours))
        for name, pairs in by_target.items():
            group = [(link, tr) for link, tr in pairs
                     if not link.text and link.convert is None and self.multiple[link.source] == 1]
            if len(group) < 2:
                continue
            dst = self.slaves[name]
            scalars = [sc for link, _ in group for sc in link.target_scalars]
            types = {dst.variables[sc].type for sc in scalars if sc in dst.variables}
            if len(set(scalars)) != len(scalars) or len(types) != 1 or \
                    not types <= {"Real", "Integer", "Enumeration", "Boolean"}:
                continue
            try:
                write = dst.writer(scalars)
            except CosimError:
                continue
            seen = [tr.seen for _, tr in group]
            self._combined_seen.append(seen)
            move = _combined_move([link.source for link, _ in group], [tr.read for _, tr in group],
                                  [len(link.target_scalars) for link, _ in group], write, seen, self.version)
            members = {id(tr) for _, tr in group}
            trs = self._transfers[name]
            at = next(k for k, tr in enumerate(trs) if id(tr) in members)
            rest = [tr for tr in trs if id(tr) not in members]
            rest.insert(min(at, len(rest)), _Transfer(group[0][0].source, None, move, None, None))
            self._transfers[name] = rest

    def _shared_reads(self, links: Sequence[Link]) -> dict[int, Callable[[], np.ndarray]]:
        """One read per source and version for the numeric links of a source read by several targets.

        A source stepping every base step and without direct feedthrough changes
        its outputs only when it steps (its version): the outputs that several
        transfers need are read once per version, in one call, and each
        transfer takes its slice (by ``id(link)``).
        """
        by_source: dict[str, list[Link]] = {}
        for link in links:
            if not link.text and self.multiple[link.source] == 1:
                by_source.setdefault(link.source, []).append(link)
        out: dict[int, Callable[[], np.ndarray]] = {}
        for name, group in by_source.items():
            src = self.slaves[name]
            if len(group) < 2 or not src.no_feedthrough([sc for g in group for sc in g.source_scalars]):
                continue
            cache = _SharedRead(src.transfer_reader([sc for g in group for sc in g.source_scalars]))
            self._shared.append(cache)
            start = 0
            for link in group:
                stop = start + len(link.source_scalars)
                out[id(link)] = cache.slice(self.version, name, start, stop)
                start = stop
        return out

    def _recorded_columns(self) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
        """``(numeric columns, String columns)`` as ``(component, scalar)``."""
        cols: list[tuple[str, str]] = []
        rec = self.record
        if rec == "outputs":
            for name, s in self.slaves.items():
                for pi in s.ports.values():
                    if pi.causality == "output":
                        cols += [(name, sc) for sc in pi.scalars]
        elif rec == "connected":
            seen = set()
            for link in self.links:
                for sc in link.source_scalars:
                    if (link.source, sc) not in seen:
                        seen.add((link.source, sc))
                        cols.append((link.source, sc))
        else:
            problems = []
            for r in rec:
                comp, _, var = r.partition(".")
                s = self.slaves.get(comp)
                if s is None:
                    problems.append(f"record {r!r}: no component {comp!r}; components are: {', '.join(self.slaves)}")
                elif var in s.ports:
                    cols += [(comp, sc) for sc in s.ports[var].scalars]
                elif var in s.variables:
                    cols.append((comp, var))
                else:
                    problems.append(f"record {r!r}: {comp} has no variable {var!r}; ports are: {', '.join(s.ports)}")
            if problems:
                raise ConfigurationError(problems, what=self.name)
        is_text = [self.slaves[c].variables[v].type == "String" if v in self.slaves[c].variables else False
                   for c, v in cols]
        return ([cv for cv, t in zip(cols, is_text) if not t], [cv for cv, t in zip(cols, is_text) if t])

    def transfer_to(self, name: str) -> None:
        """Set every connected input of slave ``name`` from its source's outputs.

        A value is not moved again when its source has not stepped since the
        last move and declares no direct feedthrough (its outputs then cannot
        have changed): multi-rate sources cost nothing between their steps.
        """
        transfer = self.transfer_function(name)
        if transfer is not None:
            transfer()

    def transfer_function(self, name: str) -> Callable[[], None] | None:
        """:meth:`transfer_to` for slave ``name`` as a function of no argument (None: it has no inputs to move).

        For algorithms that call it every macro step (the built-in ones): the
        lookups are done once here.
        """
        trs = self._transfers[name]
        if not trs:
            return None
        version = self.version

        def transfer() -> None:
            for tr in trs:
                seen = tr.seen
                if seen is None:
                    read = tr.read
                    if read is None:
                        tr.write()
                    else:
                        tr.write(read())
                else:
                    v = version[tr.source]
                    if v != seen:
                        read = tr.read
                        if read is None:
                            tr.write()
                        else:
                            tr.write(read())
                        tr.seen = v
        return transfer

    def step_function(self, name: str) -> Callable[[int], None]:
        """:meth:`step_slave` for slave ``name`` as a function of the base step ``n`` (same times, counts, versions).

        For algorithms that call it every macro step (the built-in ones): the
        lookups are done once here.
        """
        do_step = self.slaves[name].do_step
        m, t0, h, last = self.multiple[name], self.t0, self.h, self.n_steps
        calls, version = self.calls, self.version
        if m == 1:
            def step_unit(n: int) -> None:
                do_step(t0 + n * h, h if n < last else min(1, last - n) * h)
                calls[name] += 1
                version[name] += 1
            return step_unit

        def step(n: int) -> None:
            do_step(t0 + n * h, min(m, last - n) * h)
            calls[name] += 1  # multi-rate slaves change version when they publish
        return step

    def plan(self, order: Sequence[str]) -> list[tuple[int, Callable[[], None] | None, Callable[[int], None]]]:
        """``(step multiple, transfer function or None, step function)`` of each slave of ``order``.

        See :meth:`transfer_function` and :meth:`step_function`; slave ``name``
        is due at base step ``n`` when ``n % multiple == 0`` (:meth:`due`).
        """
        return [(self.multiple[name], self.transfer_function(name), self.step_function(name)) for name in order]

    def _invalidate_transfers(self) -> None:
        for cache in self._shared:
            cache.seen = None
        for seen in self._combined_seen:
            for k, v in enumerate(seen):
                if v is not None:
                    seen[k] = -1
        for trs in self._transfers.values():
            for tr in trs:
                if tr.seen is not None:
                    tr.seen = -1

    def time_of(self, n: int) -> float:
        """Master time of base step ``n`` (integer count, never accumulated)."""
        return self.t0 + n * self.h

    def due(self, name: str, n: int) -> bool:
        """Whether slave ``name`` starts a step at base step ``n``."""
        return n % self.multiple[name] == 0

    def step_slave(self, name: str, n: int) -> None:
        """Step slave ``name`` from base step ``n`` over its multiple (clipped at the stop time)."""
        m = self.multiple[name]
        steps = min(m, self.n_steps - n)
        self.slaves[name].do_step(self.time_of(n), steps * self.h)
        self.calls[name] += 1
        if m == 1:
            self.version[name] += 1  # multi-rate slaves change version when they publish

    def read_row(self) -> np.ndarray:
        """Current values of every recorded column."""
        row = np.empty(len(self.columns))
        for _, idx, read, _ in self._col_slaves:
            row[idx] = read()
        return row

    def _check_finite(self, row: np.ndarray, t: float) -> None:
        """Raise :class:`NonFiniteError` naming slave, output and time if a recorded or connected value is not finite."""
        # a finite sum means every value is finite (a NaN or an infinity makes the sum NaN or
        # infinite); a sum that overflows falls through to the search below, which finds nothing
        if math.isfinite(row.sum()) and all(math.isfinite(read().sum()) for _, _, read in self._checks):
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

    # ------------------------------------------------------------ running
    def initialize(self) -> None:
        """Set up, parameterise and initialise every slave (idempotent).

        Slaves leave initialisation one after another in the connection
        graph's order, each after its connected inputs were set from the
        outputs of those already initialised, so initial outputs are computed
        from connected values wherever the graph allows (not from start values).
        """
        self._check_open()
        if self.started:
            return
        with deferred():  # a signal now must not raise inside an FMU's start-up (cosim.core.signals)
            self._initialize()

    def _initialize(self) -> None:
        problems = []
        ready = []
        for name, member in self.members.items():
            try:
                member.slave.setup(self.t0, self.stop_time)
                member.slave.set_parameters(dict(member.parameters))
                member.slave.enter_initialization()
                ready.append(name)
            except CosimError as exc:
                problems.append(str(exc))
        if not problems:
            done: set[str] = set()
            for name in graph_order(ready, self.links):
                try:
                    for tr in self._init_transfers[name]:
                        if tr.source in done:
                            tr.write() if tr.live is None else tr.write(tr.live())
                    self.slaves[name].initialize()
                    done.add(name)
                except CosimError as exc:
                    problems.append(str(exc))
        if problems:
            self.terminate()
            raise ConfigurationError(problems, what=f"{self.name} initialisation")
        for _, _, refresh in self._publishing:
            refresh()
        self.algorithm.initialize(self)
        self.started = True

    def _check_open(self) -> None:
        if self.closed:
            raise ExecutionClosed(f"execution {self.name!r} is terminated (its slaves are freed); "
                                  "build the system again (System.build) for a new run")

    def run(self, until_step: int | None = None, raise_errors: bool = True, table: bool = True) -> RunResult:
        """Run from the current step to the stop time (or to base step ``until_step``).

        The results table is an observer (:class:`cosim.observers.base.Table`) like
        the CSV and Rerun ones. Observers are finished whatever happens, so
        results and recordings up to a failure or a Ctrl-C are saved; then the
        error is raised (unless ``raise_errors`` is false, when it is stored in
        the result).

        A later call continues where the previous one stopped (its table starts
        with the row of the step it starts from); once the stop time is reached,
        running again is an error, not a one-row result.

        Parameters
        ----------
        until_step : int, optional
            Stop at this base step (default: the stop time).
        raise_errors : bool
            Raise a failure (default) or return it in :attr:`RunResult.error`.
        table : bool
            Keep every recorded row in memory and return them in the result
            (default). ``False`` streams the rows to the observers only (CSV,
            Rerun), so memory stays bounded however long the run; the result
            then has no rows.

        Raises
        ------
        ExecutionClosed
            After :meth:`terminate`.
        ConfigurationError
            When the run is already at its stop time or ``until_step`` is not a
            step after the current one.
        """
        self._check_open()
        if until_step is not None and (isinstance(until_step, (bool, np.bool_))
                                       or not isinstance(until_step, numbers.Integral)):
            raise ConfigurationError([f"until_step must be an integer base step, got {until_step!r}"],
                                     what=self.name)
        if self.n >= self.n_steps or self.terminated is not None:
            end = self.terminated.time if self.terminated is not None else self.time_of(self.n)
            raise ConfigurationError([f"the run already reached its end at t={end:.9g} s; build the system "
                                      "again (System.build) for a fresh run"], what=self.name)
        if until_step is not None and until_step <= self.n:
            raise ConfigurationError([f"until_step={until_step} is not after the current step {self.n}"],
                                     what=self.name)
        t_wall = _time.perf_counter()
        every = self.record_every
        last = self.n_steps if until_step is None else min(int(until_step), self.n_steps)
        keep = Table() if table else None
        observers = [*([keep] if keep is not None else []), *self.observers]
        started: list[Observer] = []
        self.started_observers = started
        error: BaseException | None = None
        # SIGINT/SIGTERM/SIGHUP are only noted inside this block and acted on between macro
        # steps (never inside a slave's code: cosim.core.signals); observers finish inside it too
        stepping = False
        with deferred() as sig:
            try:
                self.initialize()
                sig.check()  # a signal during start-up: stop before any file is opened
                for ob in observers:
                    ob.start(self)
                    started.append(ob)
                self._record(observers, self.n)
                check, record = sig.check, self._record
                macro = self.algorithm.macro_step(self)
                n = self.n  # self.terminated is None here (run() refuses a terminated execution)
                while n < last:
                    check()
                    stepping = True
                    try:
                        macro(n)
                    except TerminationRequested as req:
                        # a normal end (FMI: fmi2Terminated): the row at the slave's last
                        # successful time is kept, as fmpy does
                        self.n = n + 1
                        self.terminated = req
                        self.publish(self.n)
                        self._record(observers, self.n, t=req.time)
                        break
                    self.n = n = n + 1
                    stepping = False
                    if n % every == 0 or n == last:
                        record(observers, n)
            except KeyboardInterrupt as exc:
                signum = getattr(exc, "signum", 2)
                if started and not stepping and self._recorded != self.n:
                    # between steps every slave is at step n: keep that row too (record_every > 1)
                    try:
                        self._record(observers, self.n)
                    except Exception:
                        pass
                if signum == 2:
                    sig.take()  # the error carries it; SIGTERM/SIGHUP stay pending for the caller
                how = "interrupted" if signum == 2 else f"stopped by {signal_name(signum)}"
                where = f"at t={self.time_of(self.n):.9g} s; results up to then were saved" if started \
                    else "before the first step; nothing was written"
                error = Interrupted(f"{self.name}: {how} {where}", signum=signum)
            except BaseException as exc:
                error = exc
            finally:
                for ob in started:
                    try:
                        ob.finish(self, error)
                    except Exception as exc:  # an observer failing must not hide the run's error
                        if error is None:
                            error = exc
        if keep is None:
            keep = Table()
        result = RunResult(self.columns, keep.times(), keep.values(len(self.columns)),
                           _time.perf_counter() - t_wall, self.n, error, dict(self.calls),
                           self.terminated, list(self.text_columns), keep.text())
        if error is not None and raise_errors:
            self.terminate()
            raise error
        return result

    def _record(self, observers: Sequence[Observer], n: int, t: float | None = None) -> None:
        self._recorded = n
        t = self.time_of(n) if t is None else t
        row = self.read_row()
        if self._text_readers:
            self.text_row = [x for read in self._text_readers for x in read()]
        self._check_finite(row, t)
        for ob in observers:
            ob.record(n, t, row)

    def save_state(self) -> dict[str, Any]:
        """Snapshot of every slave, the published values and the master's step counter.

        A snapshot belongs to this execution: its slaves' states cannot be given
        to another one's (:meth:`restore_state` refuses them).
        """
        self._check_open()
        return {"execution": self._token, "name": self.name, "n": self.n,
                "slaves": {n: s.get_state() for n, s in self.slaves.items()},
                "published": {n: [pub.value.copy() for pub in pubs] for n, pubs in self._published.items()}}

    def restore_state(self, snap: dict[str, Any]) -> None:
        """Restore a snapshot from :meth:`save_state` of this execution.

        Raises
        ------
        ConfigurationError
            A snapshot of another execution (another system, or another build of
            the same one) or not a snapshot at all.
        """
        self._check_open()
        if not isinstance(snap, dict) or not {"execution", "n", "slaves", "published"} <= set(snap):
            raise ConfigurationError([f"restore_state: expected a snapshot from save_state(), got "
                                      f"{type(snap).__name__}"], what=self.name)
        if snap["execution"] != self._token:
            raise ConfigurationError([f"restore_state: the snapshot is of execution {snap.get('name')!r} "
                                      f"(another build), not of this one; slave states only go back into "
                                      "the slaves that saved them"], what=self.name)
        for n, st in snap["slaves"].items():
            self.slaves[n].set_state(st)
        for n, values in snap["published"].items():
            for pub, v in zip(self._published[n], values):
                pub.value = v.copy()
        self.n = snap["n"]
        self._invalidate_transfers()
        for name in self.names:
            self.transfer_to(name)

    def terminate(self) -> None:
        """Terminate and free every slave (safe to call twice; a signal meanwhile is acted on
        afterwards); the execution cannot run after it."""
        self.closed = True
        with deferred():
            for s in self.slaves.values():
                try:
                    s.terminate()
                except Exception:
                    pass

    def __enter__(self) -> "Execution":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.terminate()
