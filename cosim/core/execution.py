"""Running a built system: the execution owns the slaves, the run's state and its observers.

An :class:`Execution` is made of named records only: :class:`Member` (a slave,
its step multiple and the parameters to set), :class:`~cosim.core.exchange.Link`
(which scalars of one slave drive which of another) and an
:class:`~cosim.algorithms.base.Algorithm` object. It does not know
:class:`~cosim.system.System`, which builds it, nor how slaves were found.

Its parts, each in its own module:

* the time grid (:mod:`cosim.core.timegrid`): master time is an integer count
  ``n`` of base macro steps, the time of step ``n`` is ``t0 + n * h``;
* the exchange (:mod:`cosim.core.exchange`): links, publishing, versions;
* the recorder (:mod:`cosim.core.recorder`): the recorded columns, rows and
  the finite check;
* the step plan (:mod:`cosim.core.plan`) the algorithm steps with;
* this module: the life cycle (:meth:`Execution.start`, :meth:`Execution.run`,
  :meth:`Execution.terminate`), snapshots and the observers.
"""

from __future__ import annotations

import numbers
import time as _time
import uuid
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from components.errors import CosimError

from cosim.algorithms.base import Algorithm, MacroStep
from cosim.algorithms.ordering import feedthrough_links
from cosim.core.description import MemberDescription, RunDescription
from cosim.core.exchange import Exchange, Link
from cosim.core.initialisation import Initialization, initialise
from cosim.core.plan import StepPlan, planned_slave
from cosim.core.recorder import Recorder
from cosim.core.result import RunResult
from cosim.core.signals import deferred, signal_name
from cosim.core.timegrid import DEFAULT_MAX_STEPS, TimeGrid, seconds, step_count
from cosim.errors import ConfigurationError, ExecutionClosed, Interrupted, ObserverError, TerminationRequested, one_line
from cosim.observers.base import Observer, Table
from cosim.slaves.base import Slave

__all__ = ["Execution", "Member", "Link", "RunResult", "DEFAULT_MAX_STEPS"]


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
    max_steps : int
        The most base steps the run may have (:data:`DEFAULT_MAX_STEPS`); more is
        a :class:`~cosim.errors.ConfigurationError`.
    initialization : Initialization, optional
        How the slaves are initialised (:mod:`cosim.core.initialisation`; default:
        one after another in the connection graph's order).

    Attributes
    ----------
    name : str
    members : mapping of str to Member
        Read-only.
    links : tuple of Link
    algorithm : Algorithm
    grid : TimeGrid
    observers : list of Observer
        Given to every :meth:`run` besides the results table.
    n : int
        The base step the slaves are at.

    Raises
    ------
    ConfigurationError
        Times that are not finite numbers, not a whole number of steps or more
        than ``max_steps`` steps; an algorithm setting that does not fit the
        members (an order that does not list every member exactly once).
    """

    def __init__(self, members: Mapping[str, Member], links: Sequence[Link], algorithm: Algorithm, *,
                 start_time: float = 0.0, stop_time: float = 1.0, macro_step: float = 1e-3,
                 record: str | Sequence[str] = "outputs", record_every: int = 1, name: str = "system",
                 observers: Sequence[Observer] = (), max_steps: int = DEFAULT_MAX_STEPS,
                 initialization: Initialization | None = None) -> None:
        self.name = name
        self.initialization = Initialization.of(initialization)
        self.members: Mapping[str, Member] = MappingProxyType(dict(members))
        self.links = tuple(links)
        self.algorithm = algorithm
        self.observers = list(observers)
        n_steps, problem = step_count(start_time, stop_time, macro_step, max_steps)
        problems = [problem] if problem else []
        problems += algorithm.problems(list(self.members)) if isinstance(algorithm, Algorithm) else \
            [f"algorithm must be an Algorithm object, got {algorithm!r}"]
        if problems:
            raise ConfigurationError(problems, what=name)
        t0, h, t1 = seconds(start_time), seconds(macro_step), seconds(stop_time)
        assert t0 is not None and h is not None and t1 is not None  # step_count checked them
        self.grid = TimeGrid(t0, h, n_steps, t1)
        self._record_every = int(record_every)
        self._slaves = {n: m.slave for n, m in self.members.items()}
        multiples = {n: int(m.step_multiple) for n, m in self.members.items()}
        self._calls = {n: 0 for n in self.members}
        self._exchange = Exchange(self._slaves, multiples, self.links, n_steps)
        self._recorder = Recorder(self._slaves, self.links, self._exchange, record, name)
        self._exchange.finish()
        self.n = 0
        self._macro: MacroStep | None = None
        self._stats: dict[str, Any] = {}
        self._closed = False
        self._started_observers: list[Observer] = []
        self._recorded = -1  # the base step of the last recorded row
        self._terminated: TerminationRequested | None = None
        self._token = uuid.uuid4().hex  # marks this execution's snapshots

    # ------------------------------------------------------------ what it is
    @property
    def slaves(self) -> Mapping[str, Slave]:
        """The slaves by name (read-only mapping)."""
        return MappingProxyType(self._slaves)

    @property
    def columns(self) -> list[str]:
        """The numeric columns of the results (``component.variable``)."""
        return list(self._recorder.columns)

    @property
    def text_columns(self) -> list[str]:
        """The String columns of the results."""
        return list(self._recorder.text_columns)

    @property
    def started(self) -> bool:
        """Whether :meth:`start` has initialised the slaves."""
        return self._macro is not None

    @property
    def started_observers(self) -> list[Observer]:
        """The observers the last :meth:`run` started (their files exist)."""
        return list(self._started_observers)

    def description(self) -> RunDescription:
        """The run as observers see it (:class:`~cosim.core.description.RunDescription`)."""
        g = self.grid
        members = {n: MemberDescription(n, type(m.slave).__name__, str(getattr(m.slave, "model_name", "")),
                                        int(m.step_multiple), MappingProxyType(dict(m.parameters)),
                                        MappingProxyType(dict(m.slave.ports)),
                                        MappingProxyType(dict(m.slave.variables)))
                   for n, m in self.members.items()}
        return RunDescription(self.name, g.t0, g.stop_time, g.h, g.n_steps, self._record_every,
                              str(getattr(self.algorithm, "name", type(self.algorithm).__name__)),
                              tuple(self._recorder.columns), tuple(self._recorder.text_columns),
                              MappingProxyType(members), self.links)

    # ------------------------------------------------------------ start-up
    def start(self) -> None:
        """Set up, parameterise and initialise every slave, then start the algorithm (idempotent).

        Slaves leave initialisation one after another in the connection
        graph's order, each after its connected inputs were set from the
        outputs of those already initialised, so initial outputs are computed
        from connected values wherever the graph allows (not from start values);
        with ``initialization.cycles = "sweep"`` the inputs of each cycle's
        members are first swept to a fixed point (:mod:`cosim.core.initialisation`).

        Raises
        ------
        ConfigurationError
            Every slave that failed to set up or initialise, in one message
            (the slaves are then terminated).
        """
        self._check_open()
        if self._macro is not None:
            return
        with deferred():  # a signal now must not raise inside an FMU's start-up (cosim.core.signals)
            self._start()

    def _start(self) -> None:
        problems = []
        ready = []
        for name, member in self.members.items():
            try:
                member.slave.setup(self.grid.t0, self.grid.stop_time)
                member.slave.set_parameters(dict(member.parameters))
                member.slave.enter_initialization()
                ready.append(name)
            except CosimError as exc:
                problems.append(str(exc))
        started: dict[str, Any] = {}
        if not problems:
            problems = initialise(self._slaves, self.links, self._exchange, ready, self.initialization, started)
        if problems:
            self.terminate()
            raise ConfigurationError(problems, what=f"{self.name} initialisation")
        self._exchange.publish_all()
        links = (feedthrough_links(self._slaves, self.links)  # Jacobi: the moves of feedthrough sources first
                 if getattr(self.algorithm, "order_links", "all") == "feedthrough" else self.links)
        order = self.algorithm.order_for(list(self.members), links)
        plan = self._plan(order)
        self._stats = plan.stats
        self._stats.update(started)
        self._macro = self.algorithm.start(plan)

    def _plan(self, order: Sequence[str]) -> StepPlan:
        cannot = [n for n, s in self._slaves.items() if not s.can_get_set_state]
        ex = self._exchange
        planned = tuple(planned_slave(name, self._slaves[name], int(self.members[name].step_multiple), self.grid,
                                      self._calls, ex.version, ex.transfer_function(name)) for name in order)
        return StepPlan(planned, self.grid, self._exchange,
                        self._exchange.publish_function(), self._snapshot_function(cannot), self._restore_snapshot,
                        not cannot, ex.couplings)

    def _snapshot_function(self, cannot: list[str]) -> Callable[[], Any]:
        def save() -> Any:
            if cannot:
                raise ConfigurationError([f"{', '.join(cannot)} cannot save and restore its state (FMU state "
                                          "get/set), which this algorithm needs"], what=self.name)
            return ({n: s.get_state() for n, s in self._slaves.items()}, self._exchange.published_values())
        return save

    def _restore_snapshot(self, snap: Any) -> None:
        states, published = snap
        for n, st in states.items():
            self._slaves[n].set_state(st)
        self._exchange.restore_published(published)

    def _check_open(self) -> None:
        if self._closed:
            raise ExecutionClosed(f"execution {self.name!r} is terminated (its slaves are freed); "
                                  "build the system again (System.build) for a new run")

    # ------------------------------------------------------------ running
    def run(self, until_step: int | None = None, raise_errors: bool = True, table: bool = True) -> RunResult:
        """Run from the current step to the stop time (or to base step ``until_step``).

        The results table is an observer (:class:`cosim.observers.Table`) like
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
            Stop at the first macro step that reaches this base step (default:
            the stop time).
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
        if self.n >= self.grid.n_steps or self._terminated is not None:
            end = self._terminated.time if self._terminated is not None else self.grid.time_of(self.n)
            raise ConfigurationError([f"the run already reached its end at t={end:.9g} s; build the system "
                                      "again (System.build) for a fresh run"], what=self.name)
        if until_step is not None and until_step <= self.n:
            raise ConfigurationError([f"until_step={until_step} is not after the current step {self.n}"],
                                     what=self.name)
        t_wall = _time.perf_counter()
        keep = Table() if table else None
        observers = [*([keep] if keep is not None else []), *self.observers]
        error = self._loop(observers, self.grid.n_steps if until_step is None
                           else min(int(until_step), self.grid.n_steps))
        if keep is None:
            keep = Table()
        result = RunResult(self.columns, keep.times(), keep.values(len(self._recorder.columns)),
                           _time.perf_counter() - t_wall, self.n, error, dict(self._calls),
                           self._terminated, self.text_columns, keep.text(), dict(self._stats))
        if error is not None and raise_errors:
            self.terminate()
            raise error
        return result

    def _loop(self, observers: list[Observer], last: int) -> BaseException | None:
        """Start the observers, step to base step ``last``, finish the observers; the error, if any."""
        every = self._record_every
        started: list[Observer] = []
        self._started_observers = started
        error: BaseException | None = None
        description: RunDescription | None = None
        # SIGINT/SIGTERM/SIGHUP are only noted inside this block and acted on between macro
        # steps (never inside a slave's code: cosim.core.signals); observers finish inside it too
        stepping = False
        with deferred() as sig:
            try:
                self.start()
                sig.check()  # a signal during start-up: stop before any file is opened
                description = self.description()
                for ob in observers:
                    _observe(ob, "start", self.grid.time_of(self.n), ob.start, description)
                    started.append(ob)
                self._record(observers, self.n)
                check, record, macro = sig.check, self._record, self._macro
                assert macro is not None  # start() made it
                n = self.n  # not terminated here (run() refuses a terminated execution)
                while n < last:
                    check()
                    stepping = True
                    try:
                        n = macro(n)
                    except TerminationRequested as req:
                        # a normal end (FMI: fmi2Terminated): the row at the slave's last
                        # successful time is kept, as fmpy does
                        self.n = n + 1
                        self._terminated = req
                        self._exchange.publish_function()(self.n)
                        self._record(observers, self.n, t=req.time)
                        break
                    before, self.n = self.n, n
                    stepping = False
                    # a row at every record point reached or passed (every step taken, for a step
                    # of several base steps when record_every is 1) and at the end
                    if n // every != before // every or n >= last:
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
                where = f"at t={self.grid.time_of(self.n):.9g} s; results up to then were saved" if started \
                    else "before the first step; nothing was written"
                error = Interrupted(f"{self.name}: {how} {where}", signum=signum)
            except BaseException as exc:
                error = exc
            finally:
                for ob in started:
                    try:
                        _observe(ob, "finish", self.grid.time_of(self.n), ob.finish, description, error)
                    except Exception as exc:  # an observer failing must not hide the run's error
                        if error is None:
                            error = exc
        return error

    def _record(self, observers: Sequence[Observer], n: int, t: float | None = None) -> None:
        self._recorded = n
        t = self.grid.time_of(n) if t is None else t
        rec = self._recorder
        row = rec.read_row()
        text = rec.read_text()
        rec.check_finite(row, t)
        for ob in observers:
            try:
                ob.record(n, t, row, text)
            except CosimError:
                raise
            except Exception as exc:
                raise ObserverError(f"observer {type(ob).__name__} failed recording t={t:.9g} s: "
                                    f"{one_line(exc, with_type=True)}") from exc

    # ------------------------------------------------------------ state
    def save_state(self) -> dict[str, Any]:
        """Snapshot of every slave, the published values and the master's step counter.

        A snapshot belongs to this execution: its slaves' states cannot be given
        to another one's (:meth:`restore_state` refuses them).
        """
        self._check_open()
        return {"execution": self._token, "name": self.name, "n": self.n,
                "slaves": {n: s.get_state() for n, s in self._slaves.items()},
                "published": self._exchange.published_values()}

    def restore_state(self, snap: dict[str, Any]) -> None:
        """Restore a snapshot from :meth:`save_state` of this execution and move every input again.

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
        self._restore_snapshot((snap["slaves"], snap["published"]))
        self.n = snap["n"]
        for name in self.members:
            transfer = self._exchange.transfer_function(name)
            if transfer is not None:
                transfer()

    def terminate(self) -> None:
        """Terminate and free every slave (safe to call twice; a signal meanwhile is acted on
        afterwards); the execution cannot run after it."""
        self._closed = True
        with deferred():
            for s in self._slaves.values():
                try:
                    s.terminate()
                except Exception:
                    pass

    def __enter__(self) -> "Execution":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.terminate()


def _observe(ob: Observer, call: str, t: float, fn: Callable[..., None], *args: Any) -> None:
    """``fn(*args)`` (an observer's ``start`` or ``finish``), an unexpected failure as an ObserverError naming it."""
    try:
        fn(*args)
    except CosimError:
        raise
    except Exception as exc:
        raise ObserverError(f"observer {type(ob).__name__} failed in {call} at t={t:.9g} s: "
                            f"{one_line(exc, with_type=True)}") from exc
