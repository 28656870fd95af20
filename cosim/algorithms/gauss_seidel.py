"""Fixed-step Gauss-Seidel: slaves step one after another, each from the newest values."""

from __future__ import annotations

from typing import Sequence

from cosim.algorithms.base import Algorithm, MacroStep
from cosim.algorithms.extrapolation import (EXTRAPOLATIONS, InputExtrapolation, extrapolation_problems, hold_problems,
                                            report_extrapolation)
from cosim.core.plan import StepPlan
from cosim.errors import ConfigurationError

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
    extrapolation : {'constant', 'linear', 'quadratic'}
        How a slave's coupled inputs behave over its step
        (:mod:`cosim.algorithms.extrapolation`): ``'constant'`` (default) holds the
        newest values (zero-order hold, first order); ``'linear'`` and
        ``'quadratic'`` take the polynomial through the newest 2 or 3 published
        values (interpolating between ``t_n`` and ``t_{n+1}`` for a source stepped
        earlier in the macro step, extrapolating from ``t_n`` back for one stepped
        later): as value and derivatives at ``t_n`` for a slave that can
        interpolate its inputs, else as the polynomial's mean over the step.
    input_derivatives : bool
        With extrapolation, give the value and derivatives to slaves that can
        interpolate their inputs (default); ``False`` gives every slave the held mean.
    hold : sequence of str, optional
        ``component.port`` names (inputs or outputs) whose links are never
        extrapolated (besides discrete and non-Real ones).
    """

    name = "gauss-seidel"

    def __init__(self, order: Sequence[str] | None = None, extrapolation: str = "constant",
                 input_derivatives: bool = True, hold: Sequence[str] | None = None) -> None:
        super().__init__(order)
        problems = extrapolation_problems(extrapolation, input_derivatives, hold)
        if problems:
            raise ConfigurationError(problems, what=self.name)
        self.extrapolation = extrapolation
        self.input_derivatives = bool(input_derivatives)
        self.hold = list(hold) if hold else []

    def problems(self, names: Sequence[str]) -> list[str]:
        """Order problems, and ``hold`` names of members that are not in the system."""
        return super().problems(names) + hold_problems(self.hold, names)

    def start(self, plan: StepPlan) -> MacroStep:
        """Move every input, then return the Gauss-Seidel macro step over ``plan``."""
        plan.transfer_all()
        if self.extrapolation != "constant":
            return self._extrapolating(plan)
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

    def _extrapolating(self, plan: StepPlan) -> MacroStep:
        """The Gauss-Seidel macro step with each slave's inputs set from the newest samples just before it steps."""
        ext = InputExtrapolation(plan, EXTRAPOLATIONS[self.extrapolation], self.input_derivatives, self.hold)
        report_extrapolation(plan, self.extrapolation, ext)
        steps = [(s.multiple, s.name, s.step) for s in plan.slaves]
        prepare, stepped, published, publish = ext.prepare, ext.stepped, ext.published, plan.publish

        def macro(n: int) -> int:
            for m, name, step in steps:
                if m == 1 or n % m == 0:
                    prepare(name, n)
                    step(n)
                    if m == 1:
                        stepped(name, n)
            publish(n + 1)
            published(n + 1)
            return n + 1
        return macro

    def __repr__(self) -> str:
        extra = "" if self.extrapolation == "constant" else \
            f", extrapolation={self.extrapolation!r}, input_derivatives={self.input_derivatives!r}, hold={self.hold!r}"
        return f"GaussSeidel(order={self.order!r}{extra})"
