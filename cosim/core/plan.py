"""The step plan: what an algorithm gets to step one run (see :mod:`cosim.algorithms.base`).

The execution makes one :class:`StepPlan` per run, after every slave has left
initialisation mode: the slaves in the algorithm's order, each with the
functions that step it and move its inputs (their lookups done once), the
publishing of multi-rate outputs, and snapshots for algorithms that re-step a
macro step. The functions count the slaves' calls and output versions, which is
why an algorithm steps slaves only through them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, MutableMapping, Sequence

from components.errors import CosimError

from cosim.core.exchange import Coupling, Exchange
from cosim.core.timegrid import TimeGrid
from cosim.slaves.base import Slave

__all__ = ["PlannedSlave", "StepPlan", "Snapshot", "planned_slave", "step_overlapped"]


@dataclass(frozen=True)
class PlannedSlave:
    """One slave in a step plan.

    Attributes
    ----------
    name : str
    slave : Slave
        For its metadata and capabilities (``overlaps_steps``,
        ``can_get_set_state``); step it through the functions below only.
    multiple : int
        Its step multiple: it is due at base step ``n`` when ``n % multiple == 0``.
    step : callable
        ``step(n)``: the slave's whole step from base step ``n`` over its
        multiple (clipped at the stop time).
    begin : callable
        ``begin(n)``: start that step; :attr:`finish` completes it. For a slave
        that does not overlap its steps, ``begin`` is the whole step and
        ``finish`` does nothing.
    finish : callable
        ``finish()``: complete the step begun.
    advance : callable
        ``advance(n, k)``: one step of the slave from base step ``n`` over ``k``
        base steps (clipped at the stop time), for algorithms that choose the
        step length; counted as :attr:`step` is.
    transfer : callable or None
        ``transfer()``: move every connected input of the slave from the
        published outputs of its sources (None: it has no connected input).
    """

    name: str
    slave: Slave
    multiple: int
    step: Callable[[int], None]
    begin: Callable[[int], None]
    finish: Callable[[], None]
    transfer: Callable[[], None] | None
    advance: Callable[[int, int], None] | None = None


#: An opaque snapshot from :meth:`StepPlan.save`.
Snapshot = Any


@dataclass(frozen=True)
class StepPlan:
    """What an algorithm gets for one run.

    Attributes
    ----------
    slaves : tuple of PlannedSlave
        In the algorithm's order (:meth:`cosim.algorithms.base.Algorithm.order_for`).
    grid : TimeGrid
        The base steps of the run.
    exchange : Exchange
        The compiled links (for algorithms that move or inspect values beyond
        :attr:`PlannedSlave.transfer`).
    publish : callable
        ``publish(n)``: make the outputs of the multi-rate slaves whose step
        ends at base step ``n`` visible (call it once per macro step, with the
        base step reached).
    save : callable
        ``save()``: a snapshot of every slave's state and the published values.
    restore : callable
        ``restore(snapshot)``: go back to a snapshot of this run; the exchange
        then moves every value again at its next transfer.
    can_save : bool
        Whether every slave can save and restore its state (else :attr:`save`
        raises :class:`~cosim.errors.ConfigurationError`).
    couplings : tuple of Coupling
        Every numeric link with a read and a write of its own, for algorithms
        that iterate on the coupled values (:class:`~cosim.core.exchange.Coupling`).
    stats : dict
        What the algorithm reports of the run (iterations, rejected steps,
        non-converged steps...): the execution returns it in
        :attr:`cosim.core.result.RunResult.stats`.
    """

    slaves: tuple[PlannedSlave, ...]
    grid: TimeGrid
    exchange: Exchange
    publish: Callable[[int], None]
    save: Callable[[], Snapshot]
    restore: Callable[[Snapshot], None]
    can_save: bool
    couplings: tuple[Coupling, ...] = ()
    stats: dict[str, Any] = field(default_factory=dict)

    def transfer_all(self) -> None:
        """Move every connected input of every slave (in plan order)."""
        for s in self.slaves:
            if s.transfer is not None:
                s.transfer()


def _nothing() -> None:
    """The finish of a slave whose begin is its whole step."""


def planned_slave(name: str, slave: Slave, m: int, grid: TimeGrid, calls: MutableMapping[str, int],
                  version: MutableMapping[str, int], transfer: Callable[[], None] | None) -> PlannedSlave:
    """The functions stepping slave ``name`` with step multiple ``m`` on ``grid``.

    Each step counts the slave's calls in ``calls`` and, for a slave stepping
    every base step, its output version in ``version`` (a multi-rate slave's
    outputs change version when they are published).
    """
    t0, h, last = grid.t0, grid.h, grid.n_steps
    do_step = slave.do_step
    if m == 1:
        def step(n: int) -> None:
            do_step(t0 + n * h, h if n < last else min(1, last - n) * h)
            calls[name] += 1
            version[name] += 1
    else:
        def step(n: int) -> None:
            do_step(t0 + n * h, min(m, last - n) * h)
            calls[name] += 1

    def advance(n: int, k: int) -> None:
        do_step(t0 + n * h, min(k, last - n) * h)
        calls[name] += 1
        version[name] += 1

    if not slave.overlaps_steps:
        return PlannedSlave(name, slave, m, step, step, _nothing, transfer, advance)
    begin_step, finish_step = slave.begin_step, slave.finish_step

    def begin(n: int) -> None:
        begin_step(t0 + n * h, min(m, last - n) * h)

    def finish() -> None:
        finish_step()
        calls[name] += 1
        if m == 1:
            version[name] += 1
    return PlannedSlave(name, slave, m, step, begin, finish, transfer, advance)


def step_overlapped(due: Sequence[PlannedSlave], n: int) -> None:
    """Step every slave of ``due`` from base step ``n``, the steps of worker processes overlapped.

    Each is begun in order (for a slave that does not overlap its steps, ``begin``
    is its whole step); a failure stops the beginning, and every step already begun
    is finished before the first failure, in stepping order, is raised (rule 7 of
    :mod:`cosim.algorithms.base`).
    """
    failed: list[tuple[int, CosimError]] = []
    begun: list[tuple[int, PlannedSlave]] = []
    for k, s in enumerate(due):
        try:
            s.begin(n)
        except CosimError as exc:
            failed.append((k, exc))
            break
        if s.slave.overlaps_steps:
            begun.append((k, s))
    for k, s in begun:
        try:
            s.finish()
        except CosimError as exc:
            failed.append((k, exc))
    if failed:
        raise min(failed, key=lambda f: f[0])[1]
