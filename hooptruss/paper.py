"""The paper's system: thermal, structural-modal, attitude and controller, wired as in docs/cosim.md.

::

    attitude.sun_dir --> thermal.sun_dir            (geometric lighting; ignored in paper mode)
    thermal.T_mean/T_y/T_z --> structure.T_mean/T_y/T_z
    attitude.w, w_dot --> structure.w, w_dot
    structure.D, eta_dot, theta_res --> attitude.D, eta_dot, theta_res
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

from components.spacecraft import T_INITIAL
from cosim.errors import ConfigurationError
from cosim.system.system import System

__all__ = ["paper_system", "PAPER_CONNECTIONS", "SPACECRAFT_CONNECTIONS", "PAPER_ORDER", "SHARED"]

#: The spacecraft's thermal-structure-attitude coupling, the same in every scenario (the paper's,
#: the orbit's): beam temperatures into the structure, hub motion into the structure, the
#: flexible torque, modal rates and residual rotation back into the attitude (eq. 24).
SPACECRAFT_CONNECTIONS: list[tuple[str, str]] = [
    ("thermal.T_mean", "structure.T_mean"),
    ("thermal.T_y", "structure.T_y"),
    ("thermal.T_z", "structure.T_z"),
    ("attitude.w", "structure.w"),
    ("attitude.w_dot", "structure.w_dot"),
    ("structure.D", "attitude.D"),
    ("structure.eta_dot", "attitude.eta_dot"),
    ("structure.theta_res", "attitude.theta_res"),
]

PAPER_CONNECTIONS: list[tuple[str, str]] = [
    ("attitude.sun_dir", "thermal.sun_dir"),
    *SPACECRAFT_CONNECTIONS,
    ("controller.Tc", "attitude.Tc"),
    ("attitude.euler", "controller.euler"),
    ("attitude.w", "controller.w"),
]

PAPER_ORDER = ["controller", "thermal", "structure", "attitude"]

#: Parameters that describe the one spacecraft and that each component holding them must agree on.
SHARED = {
    "thermal": ("n_bays", "bay_width", "height", "r_outer", "r_inner", "rho"),
    "structure": ("n_bays", "n_modes", "elements_per_beam", "bay_width", "height", "r_outer", "r_inner",
                  "E", "nu", "rho", "hub_mass", "hub_inertia", "boom_length", "recoil", "torque_model"),
    "attitude": ("n_bays", "n_modes", "elements_per_beam", "bay_width", "height", "r_outer", "r_inner",
                 "E", "nu", "rho", "hub_mass", "hub_inertia", "boom_length", "recoil", "torque_model"),
}


def paper_system(macro_step: float = 1e-3, stop_time: float = 10.0, algorithm: str = "gauss-seidel",
                 thermal_multiple: int = 10, controller: str | None = "SlidingModeController",
                 thermal: Mapping[str, Any] | None = None, structure: Mapping[str, Any] | None = None,
                 attitude: Mapping[str, Any] | None = None, control: Mapping[str, Any] | None = None,
                 record: Any = "outputs", record_every: int = 1,
                 spacecraft: Mapping[str, Any] | None = None) -> System:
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
        Registered controller model (``"SlidingModeController"``, ``"PDController"``) or
        ``None`` for the uncontrolled spacecraft.
    thermal, structure, attitude, control : mapping, optional
        Parameter overrides per component.
    spacecraft : mapping, optional
        Truss, material and hub parameters (keys of :data:`SHARED`) given once
        and passed to every component that has them, so the thermal, structural
        and attitude models describe the same spacecraft. A per-component
        override of a shared parameter that disagrees with another component's
        is a :class:`~cosim.errors.ConfigurationError`.
    record, record_every
        What to record (see :class:`cosim.system.system.System`).
    """
    order = PAPER_ORDER if controller else [c for c in PAPER_ORDER if c != "controller"]
    s = System(stop_time=stop_time, macro_step=macro_step, algorithm=algorithm,
               order=order if algorithm == "gauss-seidel" else None, record=record,
               record_every=record_every, name="paper")
    sc = dict(spacecraft or {})
    unknown = sorted(set(sc) - set(SHARED["structure"]) - set(SHARED["thermal"]))
    if unknown:
        raise ConfigurationError([f"spacecraft: unknown parameter(s) {unknown}; shared parameters are: "
                                  f"{', '.join(SHARED['structure'])}"], what="paper_system")
    tpar = {"mode": "paper", "beta0_deg": 60.0, "T0": T_INITIAL, "t_eclipse_exit": 0.0}
    params = {"thermal": tpar, "structure": {}, "attitude": {}}
    for comp, given in (("thermal", thermal), ("structure", structure), ("attitude", attitude)):
        params[comp].update({k: v for k, v in sc.items() if k in SHARED[comp]})
        params[comp].update(given or {})
    problems = []
    for key in SHARED["structure"]:
        vals = {c: params[c][key] for c in params if key in params[c]}
        if len(vals) > 1 and len({repr(v) for v in vals.values()}) > 1:
            problems.append(f"{key} differs between components: " + ", ".join(f"{c} {v!r}" for c, v in vals.items())
                            + "; give it once in spacecraft=")
    if problems:
        raise ConfigurationError(problems, what="paper_system")
    s.add("thermal", model="Thermal", parameters=params["thermal"], step_multiple=thermal_multiple)
    s.add("structure", model="Structure", parameters=params["structure"])
    s.add("attitude", model="Attitude", parameters=params["attitude"])
    if controller:
        cpar = {"sample_time": macro_step}
        cpar.update(control or {})
        s.add("controller", model=controller, parameters=cpar)
    for a, b in PAPER_CONNECTIONS:
        if controller or "controller" not in (a + b):
            s.connect(a, b)
    return s
