"""The paper's system: thermal, structural-modal, attitude and controller, wired as in DESIGN.md.

::

    attitude.sun_dir --> thermal.sun_dir            (geometric lighting; ignored in paper mode)
    thermal.T_mean/T_y/T_z --> structure.T_mean/T_y/T_z
    attitude.w, w_dot --> structure.w, w_dot
    structure.D, eta_dot --> attitude.D, eta_dot
    controller.Tc --> attitude.Tc
    attitude.euler, w --> controller.euler, w

Defaults reproduce the paper: 16 bays, 3 modes, sun at beta0 = 60 deg in paper
mode, eclipse exit at t = 0, the paper's controller gains, 10 s. Multi-rate:
the base macro step (1 ms) drives the structure, the attitude and the
controller; the thermal component, whose fastest time constant is ~21 s, steps
every 10 base steps. Gauss-Seidel order controller, thermal, structure,
attitude: the controller's torque computed from the attitude at ``t_n`` acts
over ``[t_n, t_n+1]`` (no computational delay, as the monolithic reference with
``delay_samples=0``).

``examples/paper/paper.toml`` is the same system as a file (a test keeps the
two equal).
"""

from __future__ import annotations

from typing import Any, Mapping

from .system import System

__all__ = ["paper_system", "PAPER_CONNECTIONS", "PAPER_ORDER"]

PAPER_CONNECTIONS: list[tuple[str, str]] = [
    ("attitude.sun_dir", "thermal.sun_dir"),
    ("thermal.T_mean", "structure.T_mean"),
    ("thermal.T_y", "structure.T_y"),
    ("thermal.T_z", "structure.T_z"),
    ("attitude.w", "structure.w"),
    ("attitude.w_dot", "structure.w_dot"),
    ("structure.D", "attitude.D"),
    ("structure.eta_dot", "attitude.eta_dot"),
    ("controller.Tc", "attitude.Tc"),
    ("attitude.euler", "controller.euler"),
    ("attitude.w", "controller.w"),
]

PAPER_ORDER = ["controller", "thermal", "structure", "attitude"]


def paper_system(macro_step: float = 1e-3, stop_time: float = 10.0, algorithm: str = "gauss-seidel",
                 thermal_multiple: int = 10, controller: str | None = "Controller",
                 thermal: Mapping[str, Any] | None = None, structure: Mapping[str, Any] | None = None,
                 attitude: Mapping[str, Any] | None = None, control: Mapping[str, Any] | None = None,
                 record: Any = "outputs", record_every: int = 1) -> System:
    """The paper's four-component system.

    Parameters
    ----------
    macro_step : float
        Base macro step (s), also the controller's sample time.
    stop_time : float
    algorithm : {'gauss-seidel', 'jacobi'}
    thermal_multiple : int
        The thermal component steps every this many base steps.
    controller : str or None
        Catalogued controller model (``"Controller"``, ``"PDController"``) or
        ``None`` for the uncontrolled spacecraft.
    thermal, structure, attitude, control : mapping, optional
        Parameter overrides per component.
    record, record_every
        What to record (see :class:`cosim.system.System`).
    """
    order = PAPER_ORDER if controller else [c for c in PAPER_ORDER if c != "controller"]
    s = System(stop_time=stop_time, macro_step=macro_step, algorithm=algorithm,
               order=order if algorithm == "gauss-seidel" else None, record=record,
               record_every=record_every, name="paper")
    tpar = {"mode": "paper", "beta0_deg": 60.0, "T0": 330.0, "t_eclipse_exit": 0.0}
    tpar.update(thermal or {})
    s.add("thermal", model="Thermal", parameters=tpar, step_multiple=thermal_multiple)
    s.add("structure", model="Structure", parameters=dict(structure or {}))
    s.add("attitude", model="Attitude", parameters=dict(attitude or {}))
    if controller:
        cpar = {"sample_time": macro_step}
        cpar.update(control or {})
        s.add("controller", model=controller, parameters=cpar)
    for a, b in PAPER_CONNECTIONS:
        if controller or "controller" not in (a + b):
            s.connect(a, b)
    return s
