"""Errors of the master. All derive from :class:`components.errors.CosimError`."""

from __future__ import annotations

from typing import Sequence

from components.errors import ComponentError, CosimError, ParameterError, PortError, StepError

__all__ = [
    "CosimError", "ComponentError", "ParameterError", "PortError", "StepError",
    "ConfigurationError", "FMUError", "SlaveStepError", "NonFiniteError", "Interrupted",
    "TerminationRequested", "ExecutionClosed", "OutputError", "ArgumentTypeError", "ObserverError", "one_line",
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


class ObserverError(CosimError, RuntimeError):
    """An observer failed (not a file it writes: that is an :class:`OutputError`): names it, the call and the time."""


class ArgumentTypeError(CosimError, TypeError):
    """An argument of the Python API has the wrong type; the message names the argument."""


def one_line(exc: BaseException | str, *, limit: int | None = None, with_type: bool = False) -> str:
    """An exception's message (or a text) on one line: whitespace and newlines folded.

    Parameters
    ----------
    exc : BaseException or str
        An empty message gives the exception's type name.
    limit : int, optional
        Cut the text to at most this many characters (ending ``...``).
    with_type : bool
        Put the type name before the message of an exception that is not a
        :class:`CosimError` (an unexpected one: ``OSError: ...``).
    """
    text = str(exc).strip() or (type(exc).__name__ if isinstance(exc, BaseException) else "")
    if with_type and isinstance(exc, BaseException) and not isinstance(exc, CosimError):
        text = f"{type(exc).__name__}: {text}"
    text = " ".join(text.split())
    if limit is not None and len(text) > limit:
        text = text[:max(0, limit - 3)] + "..."
    return text
