"""Fixed-step Jacobi: every due slave steps from the same inputs, then values move."""

from __future__ import annotations

from typing import Sequence

from components.errors import CosimError

from cosim.algorithms.base import Algorithm, MacroStep
from cosim.core.plan import PlannedSlave, StepPlan

__all__ = ["Jacobi"]


class Jacobi(Algorithm):
    """Fixed-step Jacobi: all due slaves step from the values at ``t_n``; values move after all have stepped.

    Parameters
    ----------
    order : sequence of str, optional
        The order in which slaves are stepped (the values do not depend on it);
        default: declaration order.
    parallel : bool
        Overlap the steps of slaves that run in worker processes
        (``overlaps_steps``, :mod:`cosim.slaves.isolation`): every due one is
        sent its step first, the slaves in the master step meanwhile, then the
        replies are collected. The values are those of the serial run, bit for
        bit (every slave steps from the same inputs either way). A failure of
        one step is raised once every begun step has answered (the first in
        stepping order); a worker's termination request likewise, so the other
        workers of that macro step have stepped.
    """

    name = "jacobi"

    def __init__(self, order: Sequence[str] | None = None, parallel: bool = False) -> None:
        super().__init__(order)
        if not isinstance(parallel, bool):
            raise ValueError(f"parallel must be true or false, got {parallel!r}")
        self.parallel = parallel

    def default_order(self, names, links) -> list[str]:
        """Declaration order (the values do not depend on it)."""
        return list(names)

    def start(self, plan: StepPlan) -> MacroStep:
        """Move every input, then return the Jacobi macro step over ``plan``."""
        plan.transfer_all()
        slaves = list(plan.slaves)
        publish = plan.publish
        moves = [(s.multiple, s.transfer) for s in slaves if s.transfer is not None]
        overlapping = [s for s in slaves if s.slave.overlaps_steps] if self.parallel else []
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
        return f"Jacobi(order={self.order!r}, parallel={self.parallel!r})"


def _overlapped(ranked: list[PlannedSlave], moves: list, publish) -> MacroStep:
    """The Jacobi macro step with the overlapping slaves begun first, then the others stepped, then all finished."""
    def macro(n: int) -> int:
        # a failure stops the stepping (as the serial loop does); every step already begun
        # is finished before the first failure, in stepping order, is raised
        failed: list[tuple[int, CosimError]] = []
        begun: list[tuple[int, PlannedSlave]] = []
        for k, s in enumerate(ranked):
            if n % s.multiple == 0:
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
        n += 1
        publish(n)
        for m, transfer in moves:
            if m == 1 or n % m == 0:
                transfer()
        return n
    return macro
