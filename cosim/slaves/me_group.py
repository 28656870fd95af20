"""Directly connected model-exchange FMUs integrated as one system: :class:`MEGroupSlave`.

Separate model-exchange members exchange values only at macro-step boundaries, with the
inputs held over each step: a loop between them is first order in the macro step, like any
co-simulation. A group is one member to the master: one state vector (the FMUs' states
concatenated), all the FMUs' derivatives and event indicators, one
:class:`~cosim.slaves.me_solver.EventIntegrator`, and the connections inside the group
evaluated at every right-hand side and every event-indicator evaluation (each output read
and written to its inputs before the derivatives are asked for). The group is then exact
inside the step, to the solver's tolerance, as the monolithic model.

Grouping is opt-in: name the members of a group in a system (``System.group``, a system
file's ``[groups.NAME]`` table: :mod:`cosim.system.groups`), or build the group from its
model-exchange slaves and its inner connections and give it to
:meth:`cosim.system.System.add` as ``component=`` (a slave object runs as itself). A group
can be reopened in a worker process (:meth:`MEGroupSlave.reopen_spec`: all its FMUs in one
worker) when every member can. Its ports are the members' ports named ``member.port`` (connected
from outside as ``group.member.port``), except the inputs fed inside the group. Events are
the members' together: an event in one FMU is an event iteration of every FMU (each
``update_discrete`` called until none asks for more and the inner connections no longer
change a value), the next time event is the earliest announced.

Inner connections with direct feedthrough are evaluated in passes, as many as there are
members, so a chain of feedthrough is settled; an algebraic loop inside a group is not
solved (connect such FMUs as separate members under the implicit algorithm).
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any, Callable, Sequence

import numpy as np

from cosim.errors import ConfigurationError, FMUError, SlaveStepError, TerminationRequested
from cosim.slaves.base import Slave
from cosim.slaves.me_solver import EventInfo, EventIntegrator, SolverFailure, SolverOptions, Terminated

__all__ = ["MEGroupSlave"]


class _Inner:
    """One connection inside the group: a reader of the source output and a writer of the target input."""

    def __init__(self, read: Callable[[], np.ndarray], write: Callable[[np.ndarray], None]) -> None:
        self.read, self.write = read, write
        self.last: np.ndarray | None = None

    def transfer(self) -> bool:
        """Copy the value; whether it differs from the last one copied."""
        v = self.read()
        changed = self.last is None or not np.array_equal(v, self.last)
        if changed:
            self.write(v)
            self.last = v
        return changed


def _reopened(spec: tuple[str, tuple]) -> Any:
    """The slave a member's reopen spec ``(class path, arguments)`` describes."""
    import importlib

    module, _, qual = spec[0].rpartition(".")
    cls = getattr(importlib.import_module(module), qual)
    if not (isinstance(cls, type) and issubclass(cls, Slave)):
        raise FMUError(f"model-exchange group: {spec[0]!r} is not a Slave class")
    return cls(*spec[1])


class MEGroupSlave(Slave):
    """Model-exchange FMUs directly connected to one another, integrated as one system (module docstring).

    Parameters
    ----------
    name : str
        Instance name of the group in the system.
    members : dict of str to Slave
        The group's model-exchange slaves (:class:`~cosim.slaves.me.FMU2MESlave` or
        :class:`~cosim.slaves.me.FMU3MESlave`), by their names inside the group; not yet set up.
        A member may also be given by its :meth:`~cosim.slaves.base.Slave.reopen_spec`
        ``(class path, arguments)``, as a worker process reopens the group.
    connections : sequence of (str, str)
        Inner connections ``("a.y", "b.u")``: an output of one member to an input of another.
    solver : dict, optional
        The group's solver options (:class:`~cosim.slaves.me_solver.SolverOptions`); the
        members' own options are not used.

    Raises
    ------
    ConfigurationError
        A member that is not model exchange, or an inner connection naming an unknown
        member or port (one line naming the group).
    """

    kind = "model-exchange group"

    def __init__(self, name: str, members: dict[str, Any], connections: Sequence[tuple[str, str]] = (),
                 solver: dict[str, Any] | None = None) -> None:
        self.name = name
        self.members = {k: _reopened(m) if isinstance(m, tuple) else m for k, m in members.items()}
        self._solver_table = None if solver is None else dict(solver)
        self.model_name = "+".join(getattr(m, "model_name", k) for k, m in self.members.items())
        problems = [f"{name}: member {k!r} is not a model-exchange slave" for k, m in self.members.items()
                    if not hasattr(m, "_me_init")]
        self.inner = [(str(a), str(b)) for a, b in connections]
        fed: set[tuple[str, str]] = set()
        for src, dst in self.inner:
            for ref, causality in ((src, "output"), (dst, "input")):
                m, _, port = ref.partition(".")
                p = self.members[m].ports.get(port) if m in self.members else None
                if p is None or p.causality != causality:
                    problems.append(f"{name}: inner connection {src} -> {dst}: {ref!r} is not an {causality} "
                                    f"of a member ({', '.join(self.members)})")
            m, _, port = dst.partition(".")
            fed.add((m, port))
        try:
            self.solver = SolverOptions.from_table(solver, name)
        except ValueError as exc:
            problems.append(str(exc))
        if problems:
            raise ConfigurationError(problems)
        self.ports = {f"{k}.{p}": dataclasses.replace(info, name=f"{k}.{p}", scalars=[f"{k}.{s}" for s in info.scalars])
                      for k, m in self.members.items() for p, info in m.ports.items() if (k, p) not in fed}
        self.variables = {f"{k}.{v}": dataclasses.replace(info, name=f"{k}.{v}")
                          for k, m in self.members.items() for v, info in m.variables.items()}
        self._order = list(self.members.values())
        self.nx = sum(m.nx for m in self._order)
        self.nz = sum(m.nz for m in self._order)
        self._xs = np.cumsum([0] + [m.nx for m in self._order])
        self._links: list[_Inner] = []
        self._integrator: EventIntegrator | None = None
        self._end_request: Terminated | None = None

    # -- scalars ------------------------------------------------------------------------------
    def _split(self, scalars: Sequence[str]) -> list[tuple[str, list[int], list[str]]]:
        """``(member, positions in scalars, the member's scalar names)`` for each member named."""
        by: dict[str, tuple[list[int], list[str]]] = {}
        for i, s in enumerate(scalars):
            m, _, rest = s.partition(".")
            if m not in self.members:
                raise FMUError(f"slave {self.name!r}: {s!r} names no member ({', '.join(self.members)})")
            by.setdefault(m, ([], []))[0].append(i)
            by[m][1].append(rest)
        return [(m, pos, names) for m, (pos, names) in by.items()]

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """The members' readers, the values in the order of ``scalars``."""
        parts = [(np.array(pos), self.members[m].reader(names)) for m, pos, names in self._split(scalars)]
        n = len(scalars)

        def read() -> np.ndarray:
            out = np.empty(n)
            for pos, r in parts:
                out[pos] = r()
            return out
        return read

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        """The members' writers, each given its part of the array."""
        parts = [(np.array(pos), self.members[m].writer(names)) for m, pos, names in self._split(scalars)]

        def write(a: np.ndarray) -> None:
            a = np.asarray(a, dtype=float)
            for pos, w in parts:
                w(a[pos])
        return write

    # -- life cycle ---------------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        """Set up every member; plan the inner connections."""
        self._t0 = float(start_time)
        for m in self._order:
            m.tolerance = self.tolerance
            m.setup(start_time, stop_time)
        self._links = []
        for src, dst in self.inner:
            a, _, pa = src.partition(".")
            b, _, pb = dst.partition(".")
            self._links.append(_Inner(self.members[a].reader(self.members[a].ports[pa].scalars),
                                      self.members[b].writer(self.members[b].ports[pb].scalars)))

    def set_parameters(self, values: dict[str, Any]) -> None:
        """Parameters named ``member.name``, each set on its member."""
        by: dict[str, dict[str, Any]] = {}
        for key, v in values.items():
            m, _, rest = key.partition(".")
            if m not in self.members:
                raise FMUError(f"slave {self.name!r}: parameter {key!r} names no member ({', '.join(self.members)})")
            by.setdefault(m, {})[rest] = v
        for m, vals in by.items():
            self.members[m].set_parameters(vals)

    def enter_initialization(self) -> None:
        """Every member into initialisation mode."""
        for m in self._order:
            m.enter_initialization()

    def exit_initialization(self) -> None:
        """Every member out of initialisation mode (into event mode), the inner connections, the first event iteration."""
        for m in self._order:
            super(type(m).__mro__[1], m).exit_initialization()  # the FMU's exit, not the member's own integrator
        self.propagate()
        self._integrator = EventIntegrator(self, self.solver, self._t0)
        try:
            self._integrator.event_iteration(self._t0, enter=False)
        except Terminated as end:
            self._end_request = end
        except SolverFailure as exc:
            raise FMUError(f"slave {self.name!r}: initialisation at t={self._t0:.9g} s failed: {exc}") from None

    def do_step(self, t: float, h: float) -> None:
        """Integrate the group from ``t`` to ``t + h``, the inner connections evaluated at every solver call."""
        integ = self._integrator
        if integ is None:
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s before initialisation",
                                 slave=self.name, time=t)
        try:
            if self._end_request is not None:
                raise self._end_request
            integ.t = t
            integ.inputs_changed()
            integ.advance(t + h)
        except SolverFailure as exc:
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {exc}",
                                 slave=self.name, time=t) from None
        except Terminated as end:
            raise TerminationRequested(f"slave {self.name!r} requested termination at t={end.time:.9g} s "
                                       f"(terminateSimulation from {end.where})", slave=self.name, time=end.time) from None
        except FMUError as exc:
            detail = re.sub(r"^slave '[^']*': ", "", str(exc))
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed at t={integ.t:.9g} s: {detail}",
                                 slave=self.name, time=t) from None

    def terminate(self) -> None:
        """Terminate every member (never raises)."""
        self._integrator = None
        for m in self._order:
            m.terminate()

    def reopen_spec(self) -> tuple[str, tuple] | None:
        """``(this class's path, (name, the members' reopen specs, inner connections, solver options))``;
        None when a member cannot be reopened."""
        specs = {k: m.reopen_spec() for k, m in self.members.items()}
        if any(s is None for s in specs.values()):
            return None
        cls = type(self)
        return f"{cls.__module__}.{cls.__qualname__}", (self.name, specs, list(self.inner), self._solver_table)

    # -- state ------------------------------------------------------------------------------
    @property
    def can_get_set_state(self) -> bool:
        """Whether every member can get and set its state."""
        return all(m.can_get_set_state for m in self._order)

    def get_state(self) -> Any:
        """Every member's FMU state, the inner connections' last values and the group integrator's snapshot."""
        integ = self._integrator
        return ([m.get_state() for m in self._order], [link.last for link in self._links],
                integ.snapshot() if integ is not None else None)

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`."""
        states, lasts, snap = state
        for m, s in zip(self._order, states):
            m.set_state(s)
        for link, last in zip(self._links, lasts):
            link.last = last
        if self._integrator is not None and snap is not None:
            self._integrator.restore(snap)

    # -- MEModel over the members -------------------------------------------------------------
    def propagate(self) -> bool:
        """Evaluate the inner connections (passes until nothing changes, at most one per member); whether any changed."""
        changed_any = False
        for _ in range(max(1, len(self._order))):
            changed = False
            for link in self._links:
                changed = link.transfer() or changed
            changed_any = changed_any or changed
            if not changed:
                break
        return changed_any

    def set_time(self, t: float) -> None:
        """``SetTime`` on every member."""
        for m in self._order:
            m.set_time(t)

    def set_states(self, x: np.ndarray) -> None:
        """Each member's part of ``x``."""
        for m, a, b in zip(self._order, self._xs[:-1], self._xs[1:]):
            if m.nx:
                m.set_states(x[a:b])

    def _cat(self, what: str, n: str) -> np.ndarray:
        parts = [getattr(m, what)() for m in self._order if getattr(m, n)]
        return np.concatenate(parts) if parts else np.zeros(0)

    def get_states(self) -> np.ndarray:
        """The members' states, concatenated."""
        return self._cat("get_states", "nx")

    def nominals(self) -> np.ndarray:
        """The members' state nominals, concatenated."""
        return self._cat("nominals", "nx")

    def derivatives(self) -> np.ndarray:
        """The inner connections evaluated, then the members' derivatives, concatenated."""
        self.propagate()
        return self._cat("derivatives", "nx")

    def indicators(self) -> np.ndarray:
        """The inner connections evaluated, then the members' event indicators, concatenated."""
        self.propagate()
        return self._cat("indicators", "nz")

    def completed_step(self) -> tuple[bool, bool]:
        """``CompletedIntegratorStep`` on every member: any asks for event mode, any asks to terminate."""
        flags = [m.completed_step() for m in self._order]
        return any(f[0] for f in flags), any(f[1] for f in flags)

    def enter_event_mode(self) -> None:
        """``EnterEventMode`` on every member."""
        for m in self._order:
            m.enter_event_mode()

    def update_discrete(self) -> EventInfo:
        """One discrete-state update of every member, then the inner connections: more needed if any
        member asks or a connection changed a value."""
        infos = [m.update_discrete() for m in self._order]
        changed = self.propagate()
        times = [i.next_time for i in infos if i.next_time is not None]
        return EventInfo(any(i.needs_update for i in infos) or changed, any(i.terminate for i in infos),
                         any(i.nominals_changed for i in infos), any(i.values_changed for i in infos),
                         min(times) if times else None)

    def enter_continuous_mode(self) -> None:
        """``EnterContinuousTimeMode`` on every member."""
        for m in self._order:
            m.enter_continuous_mode()
