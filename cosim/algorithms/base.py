"""Co-simulation algorithms: how slaves are stepped and values moved.

An algorithm is an object handed to :class:`cosim.core.execution.Execution`
(``System(algorithm=GaussSeidel(order=[...]))``, or by name through
:data:`cosim.registry.registry`: ``"jacobi"``, ``"gauss-seidel"``). It has
``initialize(ex)`` (once, after the slaves are initialised) and ``step(ex, n)``
(advance base step ``n`` to ``n + 1``), and uses only the execution's public
methods: :meth:`~cosim.core.execution.Execution.due`,
:meth:`~cosim.core.execution.Execution.step_slave`,
:meth:`~cosim.core.execution.Execution.transfer_to` and
:meth:`~cosim.core.execution.Execution.publish`. Iterative coupling with rollback
(``ex.save_state``/``ex.restore_state``), input extrapolation or adaptive steps
join as new classes, registered under a name.

* :class:`Jacobi`: every due slave steps from the same inputs (values at
  ``t_n``); values move after all have stepped. ``Jacobi(parallel=True)``
  overlaps the steps of slaves in worker processes (:mod:`cosim.slaves.isolation`).
* :class:`GaussSeidel`: slaves step one after another in a fixed order; each
  takes its inputs just before stepping, so it sees the outputs at ``t_{n+1}``
  of those before it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Callable, Iterable, Sequence

from components.errors import CosimError

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from cosim.core.execution import Execution

__all__ = ["Algorithm", "Jacobi", "GaussSeidel", "graph_order", "order_problems", "ALGORITHMS"]


class Algorithm(ABC):
    """A co-simulation algorithm (see module docstring).

    Parameters
    ----------
    order : sequence of str, optional
        The order in which slaves are stepped (every slave once); default:
        the connection graph's order (:func:`graph_order`).
    """

    name = "algorithm"

    def __init__(self, order: Sequence[str] | None = None) -> None:
        self.order = list(order) if order else None

    def order_problems(self, names: Sequence[str]) -> list[str]:
        """What is wrong with :attr:`order` for slaves ``names`` (see :func:`order_problems`)."""
        return order_problems(getattr(self, "order", None), names)

    def initialize(self, ex: "Execution") -> None:
        """Called once after the slaves are initialised: fix the order, move all values."""
        if self.order is None:
            self.order = self.default_order(ex)
        self._names = list(self.order)
        for name in self._names:
            ex.transfer_to(name)
        self._plan_of, self._plan = None, []

    def plan(self, ex: "Execution") -> list:
        """``ex.plan(order)`` (:meth:`cosim.core.execution.Execution.plan`), made once per execution.

        An algorithm object may be shared by several builds of a system: the plan
        is remade when another execution steps.
        """
        if getattr(self, "_plan_of", None) is not ex:
            self._plan = ex.plan(self._names)
            self._plan_of = ex
        return self._plan

    def default_order(self, ex: "Execution") -> list[str]:
        """The order used when none is given: the connection graph's."""
        return graph_order(ex.names, ex.links)

    def macro_step(self, ex: "Execution") -> Callable[[int], None]:
        """The function ``f(n)`` advancing ``ex`` from base step ``n`` (what :meth:`step` does).

        :meth:`cosim.core.execution.Execution.run` asks for it once per run and calls
        it every macro step. The default calls :meth:`step`; the built-in
        algorithms return a closure over their plan (no lookups per step).
        """
        return lambda n: self.step(ex, n)

    @abstractmethod
    def step(self, ex: "Execution", n: int) -> None:
        """Advance the system from base step ``n`` to ``n + 1`` (ending with ``ex.publish(n + 1)``)."""


class Jacobi(Algorithm):
    """Fixed-step Jacobi: all due slaves step from the same inputs, then values move.

    Parameters
    ----------
    order : sequence of str, optional
        The order in which slaves are stepped (the values do not depend on it).
    parallel : bool
        Overlap the steps of slaves in worker processes (:mod:`cosim.slaves.isolation`):
        send every due worker its step request first, step the slaves in the
        master meanwhile, then collect the replies. The values are those of the
        serial run, bit for bit (every slave steps from the same inputs either
        way). A failure of one step is raised once every sent step has answered
        (the first in stepping order); a worker's termination request likewise,
        so the other workers of that macro step have stepped.
    """

    name = "jacobi"

    def __init__(self, order: Sequence[str] | None = None, parallel: bool = False) -> None:
        super().__init__(order)
        self.parallel = bool(parallel)

    def default_order(self, ex: "Execution") -> list[str]:
        """Declaration order (the values do not depend on it)."""
        return list(ex.names)

    def plan(self, ex: "Execution") -> list:
        """As :meth:`Algorithm.plan`; with :attr:`parallel`, the overlapping slaves first, each with its ``finish_step``."""
        if getattr(self, "_plan_of", None) is ex:
            return self._plan
        plan = super().plan(ex)
        self._finish: list[tuple[int, int, Callable[[], None]]] = []
        if self.parallel:
            # slaves that overlap their steps (Slave.overlaps_steps): begin_step only starts the step
            slaves = [ex.slaves[name] for name in self._names]
            can = [s.overlaps_steps for s in slaves]
            ranked = sorted(range(len(plan)), key=lambda i: not can[i])  # begun first, in order
            self._plan = [(plan[i][0], plan[i][1], _begin_function(ex, self._names[i])) if can[i] else plan[i]
                          for i in ranked]
            self._finish = [(k, plan[i][0], slaves[i].finish_step) for k, i in enumerate(ranked) if can[i]]
        return self._plan

    def step(self, ex: "Execution", n: int) -> None:
        """Step every due slave, publish, then move the inputs of those due next."""
        plan = self.plan(ex)
        if self._finish:
            self._step_overlapped(plan, n)
        else:
            for m, _, step in plan:
                if n % m == 0:
                    step(n)
        n += 1
        ex.publish(n)
        for m, transfer, _ in plan:
            if transfer is not None and n % m == 0:
                transfer()

    def macro_step(self, ex: "Execution") -> Callable[[int], None]:
        """:meth:`step` as a closure over the plan (declaration order kept; no lookups per step).

        With :attr:`parallel` and slaves that overlap their steps, :meth:`step` itself
        (every due worker sent its step first, then the replies collected).
        """
        plan = self.plan(ex)
        if self._finish:
            return lambda n: self.step(ex, n)
        steps = [(m, step) for m, _, step in plan]
        moves = [(m, transfer) for m, transfer, _ in plan if transfer is not None]
        publish = ex.publish_function()

        def macro(n: int) -> None:
            for m, step in steps:
                if m == 1 or n % m == 0:
                    step(n)
            n += 1
            publish(n)
            for m, transfer in moves:
                if m == 1 or n % m == 0:
                    transfer()
        return macro

    def _step_overlapped(self, plan: list, n: int) -> None:
        # a failure stops sending (as the serial loop stops stepping); every step already
        # sent is collected before the first failure, in stepping order, is raised
        failed: list[tuple[int, CosimError]] = []
        for k, (m, _, step) in enumerate(plan):
            if n % m == 0:
                try:
                    step(n)
                except KeyboardInterrupt:
                    raise
                except CosimError as exc:
                    failed.append((k, exc))
                    break
        for k, m, finish in self._finish:
            if n % m == 0:
                try:
                    finish()
                except KeyboardInterrupt:
                    raise
                except CosimError as exc:
                    failed.append((k, exc))
        if failed:
            raise min(failed, key=lambda f: f[0])[1]


class GaussSeidel(Algorithm):
    """Fixed-step Gauss-Seidel in a given order (default: from the connection graph)."""

    name = "gauss-seidel"

    def step(self, ex: "Execution", n: int) -> None:
        """Move each due slave's inputs just before it steps, in order; then publish."""
        for m, transfer, step in self.plan(ex):
            if n % m == 0:
                if transfer is not None:
                    transfer()
                step(n)
        ex.publish(n + 1)

    def macro_step(self, ex: "Execution") -> Callable[[int], None]:
        """:meth:`step` as a closure over the plan (the order kept; no lookups per step)."""
        plan = [(m, transfer or _nothing, step) for m, transfer, step in self.plan(ex)]
        publish = ex.publish_function()

        def macro(n: int) -> None:
            for m, transfer, step in plan:
                if m == 1 or n % m == 0:
                    transfer()
                    step(n)
            publish(n + 1)
        return macro


def _begin_function(ex: "Execution", name: str) -> Callable[[int], None]:
    """:meth:`cosim.core.execution.Execution.step_function` of slave ``name``, calling its
    ``begin_step`` instead of ``do_step`` (the same times, call counts and versions)."""
    begin = ex.slaves[name].begin_step
    m, t0, h, last = ex.multiple[name], ex.t0, ex.h, ex.n_steps
    calls, version = ex.calls, ex.version

    def step(n: int) -> None:
        begin(t0 + n * h, min(m, last - n) * h)
        calls[name] += 1
        if m == 1:
            version[name] += 1  # multi-rate slaves change version when they publish
    return step


def _nothing() -> None:
    """The transfer of a slave without connected inputs."""


def order_problems(order: Sequence[str] | None, names: Sequence[str]) -> list[str]:
    """What is wrong with a stepping order for slaves ``names`` (empty when it is fine or None).

    An order must name every slave exactly once: a slave listed twice would
    step twice per macro step (its time running ahead of the master's).
    """
    if order is None:
        return []
    order = list(order)
    if not all(isinstance(o, str) for o in order):
        return [f"order must be a list of component names, got {order!r}"]
    p = []
    twice = sorted({o for o in order if order.count(o) > 1})
    unknown = [o for o in order if o not in names]
    missing = [n for n in names if n not in order]
    if twice:
        p.append(f"order lists {twice} more than once; each component steps once per macro step, "
                 "so list each exactly once")
    if unknown:
        p.append(f"order names unknown component(s) {unknown}; components are: {', '.join(names)}")
    if missing:
        p.append(f"order must list every component; missing {missing}")
    return p


#: The built-in algorithms by name (the registry starts with these).
ALGORITHMS = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel}


def graph_order(names: Sequence[str], links: Iterable) -> list[str]:
    """A Gauss-Seidel order from the connection graph.

    Kahn's topological sort of "source feeds target"; when only cycles remain,
    the slave with the fewest not-yet-updated sources goes next (ties by
    declaration order), which breaks each feedback loop once.

    Parameters
    ----------
    names : sequence of str
        The slaves, in declaration order.
    links : iterable
        Objects with ``source`` and ``target`` slave names
        (:class:`cosim.core.execution.Link`); links naming other slaves are ignored.

    Returns
    -------
    list of str
        A permutation of ``names``.
    """
    deps: dict[str, set[str]] = {n: set() for n in names}
    for link in links:
        if link.source != link.target and link.target in deps and link.source in deps:
            deps[link.target].add(link.source)
    done: list[str] = []
    done_set: set[str] = set()
    left = list(names)
    while left:
        ready = [n for n in left if deps[n] <= done_set]
        nxt = ready[0] if ready else min(left, key=lambda n: (len(deps[n] - done_set), left.index(n)))
        done.append(nxt)
        done_set.add(nxt)
        left.remove(nxt)
    return done
