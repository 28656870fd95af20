"""How the integration of a model-exchange member ends early: :class:`SolverFailure` and :class:`Terminated`.

Raised by :mod:`cosim.slaves.me_solver` and :mod:`cosim.slaves.me_cvode` without the
member's name; :mod:`cosim.slaves.me` turns them into the master's one-line
:class:`~cosim.errors.SlaveStepError` and :class:`~cosim.errors.TerminationRequested`.
"""

from __future__ import annotations

__all__ = ["SolverFailure", "Terminated"]


class SolverFailure(Exception):
    """The integration failed at ``time``; ``message`` says why (the slave adds its name)."""

    def __init__(self, message: str, time: float) -> None:
        super().__init__(message)
        self.time = time


class Terminated(Exception):
    """The model asked to end the simulation at ``time`` (``terminateSimulation``); ``where`` says in which call."""

    def __init__(self, time: float, where: str) -> None:
        super().__init__(where)
        self.time = time
        self.where = where
