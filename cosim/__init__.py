"""The co-simulation master: systems of FMUs and components, algorithms, observers.

The public API, importable from here::

    from cosim import System, Jacobi, GaussSeidel, RunResult

    s = System(stop_time=1.0, macro_step=1e-3, algorithm=GaussSeidel())
    s.add("a", model="CoupledMass", parameters={"x0": 0.1})
    ...
    with s.build("inprocess") as ex:
        result: RunResult = ex.run()

The layers live in subpackages: :mod:`cosim.core` (time grid, exchange,
recorder, step plan, execution), :mod:`cosim.algorithms` (the algorithm
contract and the built-ins), :mod:`cosim.slaves` (the slave contract,
in-process, FMI 2 and FMI 3 FMUs, isolation), :mod:`cosim.system` (systems,
TOML and SSP files), :mod:`cosim.observers` (table, CSV, progress, Rerun),
:mod:`cosim.study` (parameter studies) and :mod:`cosim.cli`. Names are
imported on first use, so ``import cosim`` stays cheap.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from cosim.errors import (ConfigurationError, CosimError, ExecutionClosed, FMUError, Interrupted, NonFiniteError,
                          OutputError, SlaveStepError, TerminationRequested)

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from cosim.algorithms import Algorithm, GaussSeidel, Jacobi, StepControl
    from cosim.core.description import MemberDescription, RunDescription
    from cosim.core.execution import Execution, Member
    from cosim.core.plan import PlannedSlave, StepPlan
    from cosim.core.result import RunResult
    from cosim.observers.base import CSVWriter, Observer, ProgressBar, Table
    from cosim.slaves.base import Slave
    from cosim.system.system import System

#: Where each lazily imported public name lives.
_WHERE = {
    "System": "cosim.system.system",
    "Execution": "cosim.core.execution",
    "Member": "cosim.core.execution",
    "RunResult": "cosim.core.result",
    "RunDescription": "cosim.core.description",
    "MemberDescription": "cosim.core.description",
    "StepPlan": "cosim.core.plan",
    "PlannedSlave": "cosim.core.plan",
    "Algorithm": "cosim.algorithms",
    "Jacobi": "cosim.algorithms",
    "GaussSeidel": "cosim.algorithms",
    "StepControl": "cosim.algorithms",
    "Observer": "cosim.observers.base",
    "Table": "cosim.observers.base",
    "CSVWriter": "cosim.observers.base",
    "ProgressBar": "cosim.observers.base",
    "Slave": "cosim.slaves.base",
}

__all__ = [
    "Algorithm", "CSVWriter", "ConfigurationError", "CosimError", "Execution", "ExecutionClosed", "FMUError",
    "GaussSeidel", "Interrupted", "Jacobi", "Member", "MemberDescription", "NonFiniteError", "Observer",
    "OutputError", "PlannedSlave", "ProgressBar", "RunDescription", "RunResult", "Slave", "SlaveStepError",
    "StepControl", "StepPlan", "System", "Table", "TerminationRequested",
]


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    value = getattr(import_module(where), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
