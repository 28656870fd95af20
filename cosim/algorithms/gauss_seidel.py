"""Fixed-step Gauss-Seidel: slaves step one after another, each from the newest values."""

from __future__ import annotations

from cosim.algorithms.base import Algorithm, MacroStep
from cosim.core.plan import StepPlan

__all__ = ["GaussSeidel"]


def _nothing() -> None:
    """The transfer of a slave without connected inputs."""


class GaussSeidel(Algorithm):
    """Fixed-step Gauss-Seidel in a given order (default: the connection graph's).

    Each due slave takes its inputs just before it steps, so it sees the
    outputs at ``t_{n+1}`` of the slaves stepped before it in the macro step.

    Parameters
    ----------
    order : sequence of str, optional
        The stepping order (every slave once).
    """

    name = "gauss-seidel"

    def start(self, plan: StepPlan) -> MacroStep:
        """Move every input, then return the Gauss-Seidel macro step over ``plan``."""
        plan.transfer_all()
        steps = [(s.multiple, s.transfer or _nothing, s.step) for s in plan.slaves]
        publish = plan.publish

        def macro(n: int) -> int:
            for m, transfer, step in steps:
                if m == 1 or n % m == 0:
                    transfer()
                    step(n)
            publish(n + 1)
            return n + 1
        return macro
