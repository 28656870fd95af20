"""Pure-Python component models with typed ports (no FMI, no I/O)."""

from .base import Choice, Component, Port, Predicate, Range, input_port, output_port, parameter
from .errors import ComponentError, CosimError, ParameterError, PortError, StepError

__all__ = [
    "Component", "Port", "Range", "Choice", "Predicate", "parameter", "input_port", "output_port",
    "CosimError", "ComponentError", "PortError", "ParameterError", "StepError",
]
