"""The Rerun layout the spacecraft application declares for a system (:func:`extras_for`)."""

from __future__ import annotations

from typing import Any

from components.attitude import Attitude
from components.guidance import SlewCommand
from components.orbit import Orbit
from components.structure.component import StructureModal
from components.thermal import Thermal
from .orbit_view import OrbitPanels, OrbitScene, SlewPanels
from .truss_view import ClassTemperatures, PaperPanels, TrussView, _find, _params

__all__ = ["extras_for"]


def extras_for(system: Any, deformation_scale: float | None = None) -> list:
    """The Rerun extras that fit ``system``: the application's layout for it.

    A system with a slew command gets :class:`~hooptruss.orbit_view.SlewPanels`,
    one with an orbit :class:`~hooptruss.orbit_view.OrbitPanels` (both with the
    3D orbit view), any other with a structure or an attitude
    :class:`PaperPanels`; a structure adds the 3D truss view, a thermal model the
    class temperatures. Systems with none of these keep the recorder's default
    layout, a view per port by component.

    Parameters
    ----------
    system : cosim.System
        The system about to run.
    deformation_scale : float, optional
        Magnification of the 3D truss view's deformation; None: automatic
        (:class:`TrussView`).
    """
    out: list = []
    st, at, th = _find(system, StructureModal), _find(system, Attitude), _find(system, Thermal)
    orb, slew = _find(system, Orbit), _find(system, SlewCommand)
    if orb is not None:
        model = Orbit(orb, **_params(system, orb))
        frame_dt = min(10.0, max(0.5, float(system.stop_time or 600.0) / 600.0))
        out.append(OrbitScene(orb, at, model, frame_dt=frame_dt))
    if st is not None:
        # at most about 10000 3D frames a run (each kept for the redrawing at the final scale)
        frame_dt = max(0.05, float(system.stop_time or 0.0) / 10000.0)
        out.append(TrussView(st, at, _params(system, st), scale=deformation_scale, frame_dt=frame_dt))
    if th is not None:
        out.append(ClassTemperatures(th, _params(system, th)))
    if at is not None and slew is not None:
        out.append(SlewPanels(at, st))
    elif at is not None and orb is not None:
        out.append(OrbitPanels(at, st))
    elif st is not None or at is not None:
        out.append(PaperPanels(st, at, _params(system, st) if st is not None else None))
    return out
