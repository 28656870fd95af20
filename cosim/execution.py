"""Running a built system: the algorithms and the execution that owns them.

Master time is an integer count ``n`` of base macro steps; the time of step
``n`` is ``t0 + n * h`` (never accumulated). A slave with step multiple ``m``
steps at every ``n`` divisible by ``m``, over ``m * h`` (clipped at the stop
time); its outputs are published when master time reaches the end of that
step and held in between, so no slave or recorder ever sees a value before its
time (see :meth:`Execution.publish`).

* :class:`Jacobi`: every due slave steps from the same inputs (values at
  ``t_n``); values move after all have stepped.
* :class:`GaussSeidel`: slaves step one after another in a fixed order; each
  takes its inputs just before stepping, so it sees the outputs at ``t_{n+1}``
  of those before it.

Both are replaceable objects with ``initialize(ex)`` and ``step(ex, n)``, so
iterative or extrapolating algorithms can join later.
"""

from __future__ import annotations

import math
import time as _time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from components.errors import CosimError

from .errors import ConfigurationError, Interrupted, NonFiniteError
from .slaves import Slave

if TYPE_CHECKING:
    from .system import System

__all__ = ["Execution", "Algorithm", "Jacobi", "GaussSeidel", "RunResult", "graph_order"]


class Algorithm(ABC):
    """A co-simulation algorithm: how slaves are stepped and values moved."""

    name = "algorithm"

    def initialize(self, ex: "Execution") -> None:
        """Called once after the slaves are initialised (default: move all values)."""
        for s in ex.slave_list:
            ex.transfer_to(s.name)

    @abstractmethod
    def step(self, ex: "Execution", n: int) -> None:
        """Advance the system from base step ``n`` to ``n + 1`` (ending with ``ex.publish(n + 1)``)."""


class Jacobi(Algorithm):
    """Fixed-step Jacobi: all due slaves step in parallel from the same inputs."""

    name = "jacobi"

    def step(self, ex: "Execution", n: int) -> None:
        for s in ex.slave_list:
            if n % ex.multiple[s.name] == 0:
                ex.step_slave(s, n)
        ex.publish(n + 1)
        for s in ex.slave_list:
            if (n + 1) % ex.multiple[s.name] == 0:
                ex.transfer_to(s.name)


class GaussSeidel(Algorithm):
    """Fixed-step Gauss-Seidel in a given order (default: from the connection graph)."""

    name = "gauss-seidel"

    def __init__(self, order: Sequence[str] | None = None) -> None:
        self.order = list(order) if order else None

    def initialize(self, ex: "Execution") -> None:
        if self.order is None:
            self.order = graph_order([s.name for s in ex.slave_list], ex.links)
        self._slaves = [ex.slaves[n] for n in self.order]
        super().initialize(ex)

    def step(self, ex: "Execution", n: int) -> None:
        for s in self._slaves:
            if n % ex.multiple[s.name] == 0:
                ex.transfer_to(s.name)
                ex.step_slave(s, n)
        ex.publish(n + 1)


def graph_order(names: Sequence[str], links: Sequence[tuple]) -> list[str]:
    """A Gauss-Seidel order from the connection graph.

    Kahn's topological sort of "source feeds target"; when only cycles remain,
    the slave with the fewest not-yet-updated sources goes next (ties by
    declaration order), which breaks each feedback loop once.
    """
    deps = {n: set() for n in names}
    for scomp, _, dcomp, _ in links:
        if scomp != dcomp:
            deps[dcomp].add(scomp)
    done: list[str] = []
    left = list(names)
    while left:
        ready = [n for n in left if deps[n] <= set(done)]
        if not ready:
            ready = [min(left, key=lambda n: (len(deps[n] - set(done)), left.index(n)))]
        nxt = ready[0]
        done.append(nxt)
        left.remove(nxt)
    return done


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

    def column(self, name: str) -> np.ndarray:
        """Values of one recorded column (``component.variable``)."""
        try:
            return self.values[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no recorded column {name!r}; columns are: {', '.join(self.columns[:20])}"
                           + (" ..." if len(self.columns) > 20 else "")) from None


class Execution:
    """A built, checked system ready to run (create it with :meth:`System.build`)."""

    def __init__(self, system: "System", slaves: dict[str, Slave], links: list[tuple],
                 observers: list[Any]) -> None:
        self.system = system
        self.slaves = slaves
        self.slave_list = list(slaves.values())
        self.links = links
        self.observers = list(observers)
        self.h = float(system.macro_step)
        self.t0 = float(system.start_time)
        self.n_steps = int(round((system.stop_time - system.start_time) / self.h))
        self.multiple = {n: system.components[n].step_multiple for n in slaves}
        self.calls = {n: 0 for n in slaves}
        if system.algorithm == "jacobi":
            self.algorithm: Algorithm = Jacobi()
        else:
            self.algorithm = GaussSeidel(system.order)
        self._compile()
        self.n = 0
        self.started = False

    # ------------------------------------------------------------ value movement
    def _reader(self, name: str, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """Reader of a slave's *published* outputs.

        A slave stepping every base step publishes as it steps. A slave with step
        multiple ``m > 1`` that stepped at ``t_n`` holds its values at
        ``t_n+m`` internally from then on; they are published (visible to the
        other slaves and to the recorders) only when master time reaches
        ``t_n+m``, and until then the values of ``t_n`` are held.
        """
        live = self.slaves[name].reader(scalars)
        if self.multiple[name] == 1:
            return live
        slot = [live, None]  # filled when the slaves are initialised
        self._pub[name].append(slot)
        return lambda: slot[1]

    def publish(self, n: int) -> None:
        """Publish the outputs of every multi-rate slave whose step ends at base step ``n``."""
        for name, slots in self._pub.items():
            if slots and (n % self.multiple[name] == 0 or n == self.n_steps):
                for slot in slots:
                    slot[1] = slot[0]()
                self.version[name] += 1

    def _compile(self) -> None:
        self._pub: dict[str, list[list]] = {n: [] for n in self.slaves}
        # each transfer: [source, published reader, writer, source version last moved
        # (None: always move), live reader (for initialisation)]
        self._transfers: dict[str, list[list]] = {n: [] for n in self.slaves}
        for scomp, sscal, dcomp, dscal in self.links:
            skip = self.slaves[scomp].no_feedthrough(sscal)
            self._transfers[dcomp].append([scomp, self._reader(scomp, sscal),
                                           self.slaves[dcomp].writer(dscal), -1 if skip else None,
                                           self.slaves[scomp].reader(sscal)])
        self.version = {n: 0 for n in self.slaves}
        # recorded columns
        cols: list[tuple[str, str]] = []
        rec = self.system.record
        if rec == "outputs":
            for s in self.slave_list:
                for pi in s.ports.values():
                    if pi.causality == "output" and pi.type in ("Real", "Integer", "Boolean"):
                        cols += [(s.name, sc) for sc in pi.scalars]
        elif rec == "connected":
            seen = set()
            for scomp, sscal, _, _ in self.links:
                for sc in sscal:
                    if (scomp, sc) not in seen:
                        seen.add((scomp, sc))
                        cols.append((scomp, sc))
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
                raise ConfigurationError(problems, what=self.system.name)
        self.columns = [f"{c}.{v}" for c, v in cols]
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
        for scomp, sscal, _, _ in self.links:
            extra = [sc for sc in sscal if (scomp, sc) not in recorded]
            if extra:
                self._checks.append((scomp, extra, self._reader(scomp, extra)))

    def transfer_to(self, name: str) -> None:
        """Set every connected input of slave ``name`` from its source's outputs.

        A value is not moved again when its source has not stepped since the
        last move and declares no direct feedthrough (its outputs then cannot
        have changed): multi-rate sources cost nothing between their steps.
        """
        version = self.version
        for tr in self._transfers[name]:
            src, read, write, seen, _ = tr
            if seen is not None:
                v = version[src]
                if v == seen:
                    continue
                write(read())
                tr[3] = v
            else:
                write(read())

    def _invalidate_transfers(self) -> None:
        for trs in self._transfers.values():
            for tr in trs:
                if tr[3] is not None:
                    tr[3] = -1

    def time_of(self, n: int) -> float:
        """Master time of base step ``n`` (integer count, never accumulated)."""
        return self.t0 + n * self.h

    def step_slave(self, s: Slave, n: int) -> None:
        """Step slave ``s`` from base step ``n`` over its multiple (clipped at the stop time)."""
        m = self.multiple[s.name]
        steps = min(m, self.n_steps - n)
        s.do_step(self.time_of(n), steps * self.h)
        self.calls[s.name] += 1
        if m == 1:
            self.version[s.name] += 1  # multi-rate slaves change version when they publish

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
        for spec in self.system.components.values():
            s = self.slaves[spec.name]
            try:
                s.setup(self.t0, float(self.system.stop_time))
                params = dict(spec.parameters)
                if hasattr(s, "component"):
                    params = {k: v for k, v in params.items() if k not in type(s.component).structural_defaults}
                else:
                    params = {k: v for k, v in params.items() if not _is_structural(spec, k)}
                s.set_parameters(params)
                ready.append(spec.name)
            except CosimError as exc:
                problems.append(str(exc))
        if not problems:
            done: set[str] = set()
            for name in graph_order(ready, self.links):
                try:
                    for src, _, write, _, live in self._transfers[name]:
                        if src in done:
                            write(live())
                    self.slaves[name].initialize()
                    done.add(name)
                except CosimError as exc:
                    problems.append(str(exc))
        if problems:
            self.terminate()
            raise ConfigurationError(problems, what=f"{self.system.name} initialisation")
        for name, slots in self._pub.items():
            for slot in slots:
                slot[1] = slot[0]()
        self.algorithm.initialize(self)
        self.started = True

    def run(self, until_step: int | None = None, raise_errors: bool = True) -> RunResult:
        """Run to the stop time (or to base step ``until_step``) and return the results.

        Observers are finished whatever happens, so results and recordings up
        to a failure or a Ctrl-C are saved; then the error is raised (unless
        ``raise_errors`` is false, when it is stored in the result).
        """
        t_wall = _time.perf_counter()
        every = self.system.record_every
        last = self.n_steps if until_step is None else min(until_step, self.n_steps)
        times: list[float] = []
        rows: list[np.ndarray] = []
        error: BaseException | None = None
        try:
            self.initialize()
            for ob in self.observers:
                ob.start(self)
            row = self.read_row()
            self._check_finite(row, self.time_of(self.n))
            times.append(self.time_of(self.n))
            rows.append(row)
            for ob in self.observers:
                ob.record(self.n, times[-1], row)
            while self.n < last:
                n = self.n
                self.algorithm.step(self, n)
                self.n = n + 1
                if self.n % every == 0 or self.n == last:
                    t = self.time_of(self.n)
                    row = self.read_row()
                    self._check_finite(row, t)
                    times.append(t)
                    rows.append(row)
                    for ob in self.observers:
                        ob.record(self.n, t, row)
        except KeyboardInterrupt:
            error = Interrupted(f"{self.system.name}: interrupted at t={self.time_of(self.n):.9g} s; "
                                "results up to then were saved")
        except BaseException as exc:
            error = exc
        finally:
            for ob in self.observers:
                try:
                    ob.finish(self, error)
                except Exception as exc:  # an observer failing must not hide the run's error
                    if error is None:
                        error = exc
        result = RunResult(self.columns, np.array(times),
                           np.array(rows) if rows else np.zeros((0, len(self.columns))),
                           _time.perf_counter() - t_wall, self.n, error, dict(self.calls))
        if error is not None and raise_errors:
            self.terminate()
            raise error
        return result

    def save_state(self) -> dict[str, Any]:
        """Snapshot of every slave and the master's step counter."""
        return {"n": self.n, "slaves": {n: s.get_state() for n, s in self.slaves.items()},
                "published": {n: [slot[1].copy() for slot in slots] for n, slots in self._pub.items()}}

    def restore_state(self, snap: dict[str, Any]) -> None:
        """Restore a snapshot from :meth:`save_state`."""
        for n, st in snap["slaves"].items():
            self.slaves[n].set_state(st)
        for n, values in snap["published"].items():
            for slot, v in zip(self._pub[n], values):
                slot[1] = v.copy()
        self.n = snap["n"]
        self._invalidate_transfers()
        for s in self.slave_list:
            self.transfer_to(s.name)

    def terminate(self) -> None:
        """Terminate and free every slave."""
        for s in self.slave_list:
            try:
                s.terminate()
            except Exception:
                pass

    def __enter__(self) -> "Execution":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.terminate()


def _is_structural(spec: Any, key: str) -> bool:
    if spec.model is None or spec.fmu is not None:
        return False
    from components.catalog import load_class

    return key in load_class(spec.model).structural_defaults
