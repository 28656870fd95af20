"""Fixed-step Jacobi: every due slave steps from the same inputs, then values move."""

from __future__ import annotations

from typing import Sequence


from cosim.algorithms.base import Algorithm, MacroStep
from cosim.algorithms.ordering import graph_order
from cosim.algorithms.extrapolation import (EXTRAPOLATIONS, InputExtrapolation, extrapolation_problems, hold_problems,
                                            report_extrapolation)
from cosim.core.plan import PlannedSlave, StepPlan, step_overlapped
from cosim.errors import ConfigurationError

__all__ = ["Jacobi"]


class Jacobi(Algorithm):
    """Fixed-step Jacobi: all due slaves step from the values at ``t_n``; values move after all have stepped.

    Parameters
    ----------
    order : sequence of str, optional
        The order in which slaves are stepped and their inputs then moved; default: the order of
        the direct-feedthrough links (:data:`order_links`; sources before their targets, else
        declaration order). The steps do not depend on it (every slave steps from the values at
        ``t_n``); the moves do where a source has direct feedthrough: its outputs are read after
        its own inputs moved, so a chain of direct-feedthrough members passes the values of
        ``t_{n+1}`` along in one communication point, as OMSimulator's fixed-step master does.
    parallel : bool
        Overlap the steps of slaves that run in worker processes
        (``overlaps_steps``, :mod:`cosim.slaves.isolation`): every due one is
        sent its step first, the slaves in the master step meanwhile, then the
        replies are collected. The values are those of the serial run, bit for
        bit (every slave steps from the same inputs either way). A failure of
        one step is raised once every begun step has answered (the first in
        stepping order); a worker's termination request likewise, so the other
        workers of that macro step have stepped.
    extrapolation : {'constant', 'linear', 'quadratic'}
        How a slave's coupled inputs behave over its step
        (:mod:`cosim.algorithms.extrapolation`): ``'constant'`` (default) holds the
        values at ``t_n`` (zero-order hold, first order); ``'linear'`` and
        ``'quadratic'`` extrapolate the polynomial through the last 2 or 3
        published values: as value and derivatives at ``t_n`` for a slave that
        can interpolate its inputs, else as the polynomial's mean over the step.
    input_derivatives : bool
        With extrapolation, give the value and derivatives to slaves that can
        interpolate their inputs (default); ``False`` gives every slave the held
        mean (what a slave without input derivatives gets).
    hold : sequence of str, optional
        ``component.port`` names (inputs or outputs) whose links are never
        extrapolated (besides discrete and non-Real ones).
    """

    name = "jacobi"
    #: The links the default order follows: those whose source has direct feedthrough
    #: (:func:`~cosim.algorithms.ordering.feedthrough_links`); the others' values do not depend on it.
    order_links = "feedthrough"

    def __init__(self, order: Sequence[str] | None = None, parallel: bool = False,
                 extrapolation: str = "constant", input_derivatives: bool = True,
                 hold: Sequence[str] | None = None) -> None:
        super().__init__(order)
        if not isinstance(parallel, bool):
            raise ValueError(f"parallel must be true or false, got {parallel!r}")
        problems = extrapolation_problems(extrapolation, input_derivatives, hold)
        if problems:
            raise ConfigurationError(problems, what=self.name)
        self.parallel = parallel
        self.extrapolation = extrapolation
        self.input_derivatives = bool(input_derivatives)
        self.hold = list(hold) if hold else []

    def problems(self, names: Sequence[str]) -> list[str]:
        """Order problems, and ``hold`` names of members that are not in the system."""
        return super().problems(names) + hold_problems(self.hold, names)

    def default_order(self, names, links) -> list[str]:
        """The graph of ``links`` (the direct-feedthrough ones): a source's inputs move before its targets'."""
        return graph_order(names, links)

    def start(self, plan: StepPlan) -> MacroStep:
        """Move every input, then return the Jacobi macro step over ``plan``."""
        plan.transfer_all()
        slaves = list(plan.slaves)
        publish = plan.publish
        overlapping = [s for s in slaves if s.slave.overlaps_steps] if self.parallel else []
        if self.extrapolation != "constant":
            ext = InputExtrapolation(plan, EXTRAPOLATIONS[self.extrapolation], self.input_derivatives, self.hold)
            report_extrapolation(plan, self.extrapolation, ext)
            if overlapping:
                return _extrapolating(overlapping + [s for s in slaves if not s.slave.overlaps_steps], publish, ext,
                                      True)
            return _extrapolating(slaves, publish, ext, False)
        moves = [(s.multiple, s.transfer) for s in slaves if s.transfer is not None]
        if overlapping:
            return _overlapped(overlapping + [s for s in slaves if not s.slave.overlaps_steps], moves, publish)
        steps = [(s.multiple, s.step) for s in slaves]

        def macro(n: int) -> int:
            for m, step in steps:
                if m == 1 or n % m == 0:
                    step(n)
            n += 1
            publish(n)
            for m, transfer in moves:
                if m == 1 or n % m == 0:
                    transfer()
            return n
        return macro

    def __repr__(self) -> str:
        extra = "" if self.extrapolation == "constant" else \
            f", extrapolation={self.extrapolation!r}, input_derivatives={self.input_derivatives!r}, hold={self.hold!r}"
        return f"Jacobi(order={self.order!r}, parallel={self.parallel!r}{extra})"


def _extrapolating(ranked: list[PlannedSlave], publish, ext: InputExtrapolation, overlap: bool) -> MacroStep:
    """The Jacobi macro step with extrapolated inputs: every due slave's inputs set from the samples at or
    before ``t_n`` first, then the steps (overlapped for slaves in workers with ``overlap``)."""
    prepare, stepped, published = ext.prepare, ext.stepped, ext.published

    def macro(n: int) -> int:
        due = [s for s in ranked if s.multiple == 1 or n % s.multiple == 0]
        for s in due:
            prepare(s.name, n)
        if overlap:
            step_overlapped(due, n)
        else:
            for s in due:
                s.step(n)
        for s in due:
            if s.multiple == 1:
                stepped(s.name, n)
        publish(n + 1)
        published(n + 1)
        return n + 1
    return macro


def _overlapped(ranked: list[PlannedSlave], moves: list, publish) -> MacroStep:
    """The Jacobi macro step with the overlapping slaves begun first, then the others stepped, then all finished."""
    def macro(n: int) -> int:
        step_overlapped([s for s in ranked if n % s.multiple == 0], n)
        n += 1
        publish(n)
        for m, transfer in moves:
            if m == 1 or n % m == 0:
                transfer()
        return n
    return macro
