"""The components this toolkit ships, by model name.

``cosim build`` writes one FMU per entry; master scripts and system files name
components by these keys. Values are ``"module:Class"`` import paths.
"""

from __future__ import annotations

import importlib

__all__ = ["CATALOG", "load_class"]

CATALOG: dict[str, str] = {
    "CoupledMass": "components.oscillator:CoupledMass",
    "Thermal": "components.thermal:Thermal",
    "Structure": "components.structure.component:StructureModal",
    "Attitude": "components.attitude:Attitude",
    "Controller": "components.controller:SlidingModeController",
    "PDController": "components.controller:PDController",
}


def load_class(model: str):
    """Import and return the component class registered as ``model``."""
    from .errors import ComponentError

    try:
        path = CATALOG[model]
    except KeyError:
        raise ComponentError(
            f"no component model {model!r}; models are: {', '.join(CATALOG)}"
        ) from None
    mod, cls = path.split(":")
    return getattr(importlib.import_module(mod), cls)
