"""The spacecraft application's components, by model name.

System files and master scripts name components by these keys; ``cosim build``
writes one FMU per entry. Values are ``"module:Class"`` import paths,
registered with the generic master by :func:`hooptruss.plugin.register`.
"""

from __future__ import annotations

__all__ = ["CATALOG", "ALIASES"]

CATALOG: dict[str, str] = {
    "CoupledMass": "components.oscillator:CoupledMass",
    "Thermal": "components.thermal:Thermal",
    "Structure": "components.structure.component:StructureModal",
    "Attitude": "components.attitude:Attitude",
    "SlidingModeController": "components.controller:SlidingModeController",
    "PDController": "components.controller:PDController",
    "Orbit": "components.orbit:Orbit",
    "Wheels": "components.wheels:Wheels",
    "SlewCommand": "components.guidance:SlewCommand",
}

#: Older names still accepted in system files.
ALIASES: dict[str, tuple[str, ...]] = {"SlidingModeController": ("Controller",)}
