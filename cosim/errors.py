"""Errors of the master. All derive from :class:`components.errors.CosimError`."""

from __future__ import annotations

from typing import Sequence

from components.errors import ComponentError, CosimError, ParameterError, PortError, StepError

__all__ = [
    "CosimError", "ComponentError", "ParameterError", "PortError", "StepError",
    "ConfigurationError", "FMUError", "SlaveStepError", "NonFiniteError", "Interrupted",
    "TerminationRequested", "ExecutionClosed", "OutputError", "ArgumentTypeError",
]


class ConfigurationError(CosimError, ValueError):
    """The system is inconsistent; ``problems`` lists every problem found."""

    def __init__(self, problems: Sequence[str], what: str | None = None) -> None:
        self.problems = list(problems)
        n = len(self.problems)
        prefix = f"{what}: " if what else ""
        head = f"{prefix}{n} problems: " if n > 1 else prefix
        super().__init__(head + "; ".join(self.problems))


class FMUError(CosimError, RuntimeError):
    """An FMU file could not be loaded or an FMI call failed."""


class SlaveStepError(StepError):
    """A slave failed to step; carries the slave name and the step's start time."""

    def __init__(self, message: str, slave: str = "", time: float = float("nan")) -> None:
        super().__init__(message)
        self.slave = slave
        self.time = time


class NonFiniteError(SlaveStepError):
    """A slave produced NaN or infinity on an output."""


class Interrupted(CosimError, KeyboardInterrupt):
    """The run was interrupted (Ctrl-C, SIGTERM, SIGHUP: ``signum``); results up to then were saved."""

    def __init__(self, message: str = "interrupted", signum: int = 2) -> None:
        super().__init__(message)
        self.signum = int(signum)

    def __reduce__(self):  # picklable with its signal (study rows, worker processes)
        return (type(self), (str(self), self.signum))


class TerminationRequested(CosimError):
    """A slave asked to end the simulation (FMI 2.0: ``fmi2DoStep`` returned ``fmi2Discard``
    with ``fmi2Terminated`` true): not a failure; the run ends at ``time``, its last
    successful time."""

    def __init__(self, message: str, slave: str = "", time: float = float("nan")) -> None:
        super().__init__(message)
        self.slave = slave
        self.time = time


class ExecutionClosed(CosimError, RuntimeError):
    """The execution was terminated (its slaves freed): it cannot run, save or restore any more."""


class OutputError(CosimError, OSError):
    """An output file (CSV, recording) cannot be written: names the file and what was saved."""


class ArgumentTypeError(CosimError, TypeError):
    """An argument of the Python API has the wrong type; the message names the argument."""
