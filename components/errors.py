"""Exception hierarchy shared by the components and the master.

Every error raised for a user mistake derives from :class:`CosimError` and also
from the matching builtin (``ValueError``, ``RuntimeError``...), so callers can
catch either. Messages name the component, port or parameter and what was
expected, on one line.
"""

from __future__ import annotations

__all__ = ["CosimError", "ComponentError", "PortError", "ParameterError", "StepError"]


class CosimError(Exception):
    """Base of all errors of this toolkit."""


class ComponentError(CosimError, RuntimeError):
    """A component was used out of order or failed."""


class PortError(CosimError, ValueError):
    """Unknown port, wrong causality, type or shape."""


class ParameterError(CosimError, ValueError):
    """A parameter value outside what the model accepts."""


class StepError(CosimError, RuntimeError):
    """A component's step failed (non-finite result, solver failure...)."""
