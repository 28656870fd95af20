"""What an observer is told of a run at its start: a typed, read-only description.

Observers (the table, CSV, progress, the Rerun recorder and its application
extras) get a :class:`RunDescription` in ``start`` and ``finish``, never the
execution itself: what they may rely on is exactly what is written here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

from cosim.core.exchange import Link
from cosim.slaves.base import PortInfo, VarInfo

__all__ = ["RunDescription", "MemberDescription"]


@dataclass(frozen=True)
class MemberDescription:
    """One member of a run.

    Attributes
    ----------
    name : str
        The member's name in the system.
    kind : str
        The slave's class (``"InProcessSlave"``, ``"FMUSlave"``, ``"FMU3Slave"``,
        ``"IsolatedSlave"``...).
    model_name : str
        The model (component class or FMU model) name.
    step_multiple : int
        The member steps every this many base steps.
    parameters : mapping of str to Any
        The parameter values the system sets (the others keep their start values).
    ports : mapping of str to PortInfo
        Its ports (vector ports grouped), by name.
    variables : mapping of str to VarInfo
        Its scalar variables, by FMI name.
    """

    name: str
    kind: str
    model_name: str
    step_multiple: int
    parameters: Mapping[str, Any]
    ports: Mapping[str, PortInfo]
    variables: Mapping[str, VarInfo]

    def start_of(self, name: str) -> Any:
        """The value a parameter starts with: the one the system sets, else the variable's start value."""
        if name in self.parameters:
            return self.parameters[name]
        return self.variables[name].start


@dataclass(frozen=True)
class RunDescription:
    """A run as its observers see it.

    Attributes
    ----------
    name : str
        The system's name.
    start_time, stop_time, macro_step : float
        Seconds.
    n_steps : int
        The base steps from the start to the stop time.
    record_every : int
        Rows are recorded every this many base steps (and at the end).
    algorithm : str
        The algorithm's name (``"jacobi"``, ``"gauss-seidel"``...).
    columns : tuple of str
        The numeric columns of every row (``component.variable``).
    text_columns : tuple of str
        The String columns, given apart with each row.
    members : mapping of str to MemberDescription
        The members in declaration order.
    links : tuple of Link
        Which scalars drive which.
    """

    name: str
    start_time: float
    stop_time: float
    macro_step: float
    n_steps: int
    record_every: int
    algorithm: str
    columns: tuple[str, ...]
    text_columns: tuple[str, ...] = ()
    members: Mapping[str, MemberDescription] = field(default_factory=lambda: MappingProxyType({}))
    links: tuple[Link, ...] = ()

    def time_of(self, n: int) -> float:
        """Master time of base step ``n``."""
        return self.start_time + n * self.macro_step
