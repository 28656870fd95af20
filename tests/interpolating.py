"""A user's slave that takes input derivatives and can be reopened in a worker (tests of isolation only).

:class:`ReopenableMass` runs a :class:`components.oscillator.CoupledMass` through an
in-process slave it wraps (so isolation, which leaves in-process slaves alone, moves
it into a worker process); :class:`MassResolver` makes members of model
``ReopenableMass`` such slaves.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from components.oscillator import CoupledMass
from cosim.slaves.base import Slave
from cosim.slaves.inprocess import InProcessSlave


class ReopenableMass(Slave):
    """A CoupledMass behind the slave contract, reopenable from ``(name, parameters)``."""

    kind = "user"

    def __init__(self, name: str, parameters: dict[str, Any] | None = None) -> None:
        self.params = dict(parameters or {})
        self._inner = InProcessSlave(name, CoupledMass(**self.params))
        self.name, self.model_name = name, "ReopenableMass"
        self.variables, self.ports = self._inner.variables, self._inner.ports
        self.can_interpolate_inputs = self._inner.can_interpolate_inputs
        self.max_input_derivative_order = self._inner.max_input_derivative_order

    def reopen_spec(self) -> tuple[str, tuple]:
        return f"{type(self).__module__}.{type(self).__qualname__}", (self.name, self.params)

    def setup(self, start_time: float, stop_time: float) -> None:
        self._inner.setup(start_time, stop_time)

    def set_parameters(self, values: dict[str, Any]) -> None:
        self._inner.set_parameters(values)

    def exit_initialization(self) -> None:
        self._inner.exit_initialization()

    def do_step(self, t: float, h: float) -> None:
        self._inner.do_step(t, h)

    def terminate(self) -> None:
        self._inner.terminate()

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        return True

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        return self._inner.reader(scalars)

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        return self._inner.writer(scalars)

    def derivative_writer(self, scalars: Sequence[str], order: int) -> Callable[[np.ndarray], None]:
        return self._inner.derivative_writer(scalars, order)

    def get_state(self) -> Any:
        return self._inner.get_state()

    def set_state(self, state: Any) -> None:
        self._inner.set_state(state)


class MassResolver:
    """Members of model ``ReopenableMass`` as :class:`ReopenableMass` slaves (a user's resolver)."""

    def resolve(self, spec: Any, master: str, fmu_dir: Path | None) -> Any:
        from cosim.core.execution import Member

        if spec.model != "ReopenableMass":
            return None
        return Member(ReopenableMass(spec.name, dict(spec.parameters)), spec.step_multiple, {})
