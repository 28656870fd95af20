"""Running a built system: the execution that owns the slaves and moves values.

Master time is an integer count ``n`` of base macro steps; the time of step
``n`` is ``t0 + n * h`` (never accumulated). A slave with step multiple ``m``
steps at every ``n`` divisible by ``m``, over ``m * h`` (clipped at the stop
time); its outputs are published when master time reaches the end of that
step and held in between, so no slave or recorder ever sees a value before its
time (see :meth:`Execution.publish`).

An :class:`Execution` is made of named records only: :class:`Member` (a slave,
its step multiple and the parameters to set), :class:`Link` (which scalars of
one slave drive which of another), and an :class:`~cosim.algorithms.Algorithm`
object. It does not know :class:`~cosim.system.System`, which builds it
(:meth:`cosim.system.System.build`), nor how slaves were found.
"""

from __future__ import annotations

import math
import signal
import threading
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from components.errors import CosimError

from .algorithms import Algorithm, graph_order
from .errors import ConfigurationError, Interrupted, NonFiniteError, TerminationRequested
from .observers import Observer, Table
from .slaves import Slave

__all__ = ["Execution", "Member", "Link", "RunResult"]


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


@dataclass
class _Transfer:
    """One link, compiled: read the (published) source, write the target.

    ``seen`` is the source version last moved (``None``: always move, the source
    may have direct feedthrough); ``live`` reads the source's current outputs
    (used at initialisation, before anything is published).
    """

    source: str
    read: Callable[[], np.ndarray]
    write: Callable[[np.ndarray], None]
    live: Callable[[], np.ndarray]
    seen: int | None = None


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


class _DeferredInterrupt:
    """Ctrl-C during a run takes effect between macro steps, not inside a step or an observer.

    In the main thread with Python's default SIGINT handler, the first SIGINT
    only sets :attr:`pending`, which the run loop checks after every step; so
    no slave is interrupted mid-step and no observer mid-row (an interrupted
    recorder used to write a batch twice). A second SIGINT raises at once, for
    a step that never returns. Anywhere else nothing changes.
    """

    def __init__(self) -> None:
        self.pending = False
        self._old: Any = None

    def __enter__(self) -> "_DeferredInterrupt":
        if threading.current_thread() is threading.main_thread() \
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.pending:
            raise KeyboardInterrupt
        self.pending = True

    def check(self) -> None:
        """Raise :class:`KeyboardInterrupt` if a Ctrl-C arrived since the last check."""
        if self.pending:
            raise KeyboardInterrupt

    def __exit__(self, *exc: Any) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


class Execution:
    """A built, checked system ready to run (usually made by :meth:`cosim.system.System.build`).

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
    """

    def __init__(self, members: Mapping[str, Member], links: Sequence[Link], algorithm: Algorithm, *,
                 start_time: float = 0.0, stop_time: float = 1.0, macro_step: float = 1e-3,
                 record: str | Sequence[str] = "outputs", record_every: int = 1, name: str = "system",
                 observers: Sequence[Observer] = ()) -> None:
        self.name = name
        self.members = dict(members)
        self.names = list(self.members)
        self.slaves = {n: m.slave for n, m in self.members.items()}
        self.links = list(links)
        self.algorithm = algorithm
        self.observers = list(observers)
        self.record = record
        self.record_every = int(record_every)
        self.h = float(macro_step)
        self.t0 = float(start_time)
        self.stop_time = float(stop_time)
        self.n_steps = int(round((self.stop_time - self.t0) / self.h))
        self.multiple = {n: int(m.step_multiple) for n, m in self.members.items()}
        self.calls = {n: 0 for n in self.members}
        self._compile()
        self.n = 0
        self.started = False
        self.terminated: TerminationRequested | None = None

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
        pub = _Published(live)  # filled when the slaves are initialised
        self._published[name].append(pub)
        return lambda: pub.value

    def publish(self, n: int) -> None:
        """Publish the outputs of every multi-rate slave whose step ends at base step ``n``."""
        for name, pubs in self._published.items():
            if pubs and (n % self.multiple[name] == 0 or n == self.n_steps):
                for pub in pubs:
                    pub.refresh()
                self.version[name] += 1

    def _compile(self) -> None:
        self._published: dict[str, list[_Published]] = {n: [] for n in self.slaves}
        self._transfers: dict[str, list[_Transfer]] = {n: [] for n in self.slaves}
        self._shared: list[_SharedRead] = []
        links = _merged(self.links, self.slaves)
        self.version = {n: 0 for n in self.slaves}
        shared = self._shared_reads(links)
        for link in links:
            src = self.slaves[link.source]
            skip = src.no_feedthrough(link.source_scalars)
            dst = self.slaves[link.target]
            write = (dst.text_writer(link.target_scalars) if link.text
                     else _converted(dst.writer(link.target_scalars), link.convert))
            read = shared.get(id(link)) or self._reader(link.source, link.source_scalars, link.text, transfer=True)
            self._transfers[link.target].append(_Transfer(
                link.source, read, write,
                (src.text_reader if link.text else src.transfer_reader)(link.source_scalars), -1 if skip else None))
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
            self._col_slaves.append((c, idx, self._reader(c, [v for _, v in items]),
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
        version = self.version
        for tr in self._transfers[name]:
            if tr.seen is not None:
                v = version[tr.source]
                if v == tr.seen:
                    continue
                tr.write(tr.read())
                tr.seen = v
            else:
                tr.write(tr.read())

    def _invalidate_transfers(self) -> None:
        for cache in self._shared:
            cache.seen = None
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
        if np.all(np.isfinite(row)) and all(np.all(np.isfinite(read())) for _, _, read in self._checks):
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
        if self.started:
            return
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
                    for tr in self._transfers[name]:
                        if tr.source in done:
                            tr.write(tr.live())
                    self.slaves[name].initialize()
                    done.add(name)
                except CosimError as exc:
                    problems.append(str(exc))
        if problems:
            self.terminate()
            raise ConfigurationError(problems, what=f"{self.name} initialisation")
        for pubs in self._published.values():
            for pub in pubs:
                pub.refresh()
        self.algorithm.initialize(self)
        self.started = True

    def run(self, until_step: int | None = None, raise_errors: bool = True) -> RunResult:
        """Run to the stop time (or to base step ``until_step``) and return the results.

        The results table is an observer (:class:`cosim.observers.Table`) like
        the CSV and Rerun ones. Observers are finished whatever happens, so
        results and recordings up to a failure or a Ctrl-C are saved; then the
        error is raised (unless ``raise_errors`` is false, when it is stored in
        the result).
        """
        t_wall = _time.perf_counter()
        every = self.record_every
        last = self.n_steps if until_step is None else min(until_step, self.n_steps)
        table = Table()
        observers = [table, *self.observers]
        started: list[Observer] = []
        error: BaseException | None = None
        guard = _DeferredInterrupt()
        try:
            with guard:
                self.initialize()
                for ob in observers:
                    ob.start(self)
                    started.append(ob)
                self._record(observers, self.n)
                while self.n < last and self.terminated is None:
                    guard.check()
                    n = self.n
                    try:
                        self.algorithm.step(self, n)
                    except TerminationRequested as req:
                        # a normal end (FMI: fmi2Terminated): the row at the slave's last
                        # successful time is kept, as fmpy does
                        self.n = n + 1
                        self.terminated = req
                        self.publish(self.n)
                        self._record(observers, self.n, t=req.time)
                        break
                    self.n = n + 1
                    if self.n % every == 0 or self.n == last:
                        self._record(observers, self.n)
        except KeyboardInterrupt:
            error = Interrupted(f"{self.name}: interrupted at t={self.time_of(self.n):.9g} s; "
                                "results up to then were saved")
        except BaseException as exc:
            error = exc
        finally:
            for ob in started:
                try:
                    ob.finish(self, error)
                except Exception as exc:  # an observer failing must not hide the run's error
                    if error is None:
                        error = exc
        result = RunResult(self.columns, table.times(), table.values(len(self.columns)),
                           _time.perf_counter() - t_wall, self.n, error, dict(self.calls),
                           self.terminated, list(self.text_columns), table.text())
        if error is not None and raise_errors:
            self.terminate()
            raise error
        return result

    def _record(self, observers: Sequence[Observer], n: int, t: float | None = None) -> None:
        t = self.time_of(n) if t is None else t
        row = self.read_row()
        if self._text_readers:
            self.text_row = [x for read in self._text_readers for x in read()]
        self._check_finite(row, t)
        for ob in observers:
            ob.record(n, t, row)

    def save_state(self) -> dict[str, Any]:
        """Snapshot of every slave, the published values and the master's step counter."""
        return {"n": self.n, "slaves": {n: s.get_state() for n, s in self.slaves.items()},
                "published": {n: [pub.value.copy() for pub in pubs] for n, pubs in self._published.items()}}

    def restore_state(self, snap: dict[str, Any]) -> None:
        """Restore a snapshot from :meth:`save_state`."""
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
        """Terminate and free every slave."""
        for s in self.slaves.values():
            try:
                s.terminate()
            except Exception:
                pass

    def __enter__(self) -> "Execution":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.terminate()
