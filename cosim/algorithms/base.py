"""The algorithm contract: how a co-simulation algorithm steps the slaves of a run.

An algorithm is an object handed to a system (``System(algorithm=GaussSeidel())``,
or by name through :data:`cosim.registry.registry`: ``"jacobi"``,
``"gauss-seidel"``). It decides in which order and from which inputs the
slaves step; the execution owns the slaves, the time grid, the recording and
every per-run state (libcosim's division between ``execution`` and
``algorithm``).

Rules for implementers
----------------------
1. **Configuration only.** An algorithm object holds its settings and nothing
   of a run: one object may run several systems, one after the other or at
   the same time. What a run needs lives in the closure that :meth:`Algorithm.start`
   returns, which the execution owns.
2. **Problems first.** :meth:`Algorithm.problems` lists what is wrong with the
   settings for a system's members (an order naming unknown members, an option
   a member cannot support); the system refuses to build with all of them in
   one message. :meth:`Algorithm.order_for` gives the stepping order.
3. **Start.** :meth:`Algorithm.start` is called once per run, after every slave
   has left initialisation mode and before the first macro step, with the
   run's :class:`~cosim.core.plan.StepPlan`. It moves the initial inputs the
   first step needs (usually :meth:`~cosim.core.plan.StepPlan.transfer_all`) and
   returns the *macro step*, a function ``macro(n) -> n_reached``.
4. **One macro step.** ``macro(n)`` advances the system from base step ``n``
   to a base step ``n_reached`` with ``n < n_reached <= plan.grid.n_steps`` and
   returns it (a fixed-step algorithm returns ``n + 1``). Every slave due at
   ``n`` (``n % multiple == 0``) ends the macro step having stepped exactly once
   from the time of ``n``.
5. **Through the plan only.** Slaves are stepped by
   :attr:`~cosim.core.plan.PlannedSlave.step` (or ``begin`` then ``finish``),
   never by calling the slave, and inputs are moved by
   :attr:`~cosim.core.plan.PlannedSlave.transfer`: the plan counts calls and
   output versions, on which the exchange's skipping of unchanged values
   rests.
6. **Publish once.** Before returning, ``macro`` calls
   ``plan.publish(n_reached)`` once: the recorder then reads the outputs at
   ``n_reached``.
7. **Overlap.** For slaves with ``overlaps_steps`` (worker processes) an
   algorithm may ``begin`` several steps before it ``finish``-es any; every
   begun step is finished before the macro step returns or raises.
8. **Re-stepping.** An algorithm may take ``snap = plan.save()`` before
   stepping and ``plan.restore(snap)`` to step the same macro step again
   (iteration with rollback, step rejection). It checks ``plan.can_save`` in
   :meth:`Algorithm.start` and refuses with a
   :class:`~cosim.errors.ConfigurationError` naming the members that cannot.
9. **Failures.** A slave's :class:`~cosim.errors.CosimError` propagates (the
   first failure in stepping order, once every begun step has finished);
   :class:`~cosim.errors.TerminationRequested` ends the run normally at its
   time. ``KeyboardInterrupt`` is never caught: signals are acted on between
   macro steps by the execution.

:class:`~cosim.algorithms.jacobi.Jacobi` and
:class:`~cosim.algorithms.gauss_seidel.GaussSeidel` are the built-in examples.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable, ClassVar, Iterable, Sequence

from cosim.algorithms.ordering import graph_order, order_problems
from cosim.core.plan import StepPlan

__all__ = ["Algorithm", "MacroStep"]

#: The function an algorithm's :meth:`Algorithm.start` returns: ``macro(n) -> base step reached``.
MacroStep = Callable[[int], int]


class Algorithm(ABC):
    """A co-simulation algorithm (the rules are in the module docstring).

    Parameters
    ----------
    order : sequence of str, optional
        The order in which slaves are stepped (every slave once); default:
        :meth:`order_for` (the connection graph's order).
    """

    #: The name a system file uses (``algorithm = "..."``).
    name: ClassVar[str] = "algorithm"

    def __init__(self, order: Sequence[str] | None = None) -> None:
        self.order = list(order) if order else None

    def problems(self, names: Sequence[str]) -> list[str]:
        """What is wrong with these settings for a system of members ``names`` (empty: nothing)."""
        return order_problems(self.order, names)

    def order_for(self, names: Sequence[str], links: Iterable) -> list[str]:
        """The stepping order for members ``names`` connected by ``links``: the given one, else the graph's."""
        return list(self.order) if self.order is not None else self.default_order(names, links)

    def default_order(self, names: Sequence[str], links: Iterable) -> list[str]:
        """The order used when none is given: the connection graph's (:func:`~cosim.algorithms.ordering.graph_order`)."""
        return graph_order(names, links)

    @abstractmethod
    def start(self, plan: StepPlan) -> MacroStep:
        """Set the initial inputs of a run and return its macro step (rules 3 to 9)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(order={self.order!r})"
