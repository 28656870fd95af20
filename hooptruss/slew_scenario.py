"""The slew scenario: a large-angle yaw slew of the flexible spacecraft (docs/orbit.md, "The slew scenario").

Five components, all at the macro step: ``orbit`` (gravity gradient),
``structure``, ``attitude``, ``controller`` (:class:`components.controller.PDController`
as a PID with rate command and feedforward), ``wheels`` and ``command``
(:class:`components.guidance.SlewCommand`)::

    attitude.q --> orbit.q;  orbit.T_gg --> attitude.T_ext
    attitude.w, w_dot --> structure;  structure.D, eta_dot, theta_res --> attitude
    attitude.euler, w --> controller;  command.euler_cmd, rate_cmd, torque_ff --> controller
    controller.Tc --> wheels.T_cmd;  wheels.T_body, h_w, h_w_dot --> attitude.Tc, h_w, h_w_dot

Gauss-Seidel order controller, wheels, structure, attitude, orbit, command (the
controller reads the command and the attitude at the start of each step).

**Axis.** The slew turns about the body axis on which the flexible modes carry the
largest share of the inertia, ``diag(delta^T delta)`` (:func:`modal_inertia`): yaw,
``J_zz = 1066.0`` kg m^2 of which the modes carry 1009.6 (``J - delta^T delta`` =
56.4, a ratio of 18.9); pitch 902.6 against 100.9 (8.9), roll 204.7 against 204.7 (no
mode). There the hub alone is lightest beside the antenna it moves: the strongest
added-mass coupling between the attitude and the structure.

**Profile.** 30 deg in yaw from the orbit frame (roll = pitch = 0, so the Euler-angle
rates are the body rates), cycloidal (:func:`components.guidance.cycloidal`), its
duration the shortest whose feedforward torque ``J_zz theta_c''`` peaks at half the
wheels' 0.03 N m (:data:`TORQUE_BUDGET`), rounded up to 10 s: 490 s, peak torque
0.0146 N m, peak rate 2.14e-3 rad/s, peak wheel momentum ~2.3 N m s of 12.

**Controller** (:func:`slew_gains`, :func:`sampled_loop_radius`). A flight computer
at 0.5 Hz (:data:`CONTROL_SAMPLE_S` = 2 s, which every macro step of the coupling
study divides, so the controller samples at the same instants whatever the step);
``Tc = Kp e + Ki int e - Kd (w - w_c) + J theta_c''``: the profile's torque as
feedforward, the PID on the tracking errors. Gains from ``design_pid_lqr`` on the
whole-spacecraft inertia at :data:`SLEW_BANDWIDTH` = 0.01 rad/s. Design rule: above
the flexible modes the rate loop acts on the hub alone (``J - delta^T delta``), so
its sampled gain ``Kd Ts / (J - delta^T delta)`` must stay below 2 for stability;
it is held below 1 on every axis (yaw binds: 0.91). The rigid loop's crossover
``Kd / J`` is then 0.024 rad/s, 1/25 of the first flexible mode (0.616 rad/s). The
orbit controller's 0.05 rad/s gains would give 4.6 in yaw: the 2 s sampled loop is
unstable with them. Checked on the linearised plant with 10 flexible modes and 0.5 %
damping, discretised exactly (ZOH) with the controller's rectangle-rule integral:
the closed loop's spectral radius is 0.986 (the rigid integral pole) for every
computational delay from 0 to a whole sample.

**Variants.** :func:`slew_parameters` ``("saturating")``: the same slew in half the
time (feedforward 0.058 N m, twice the wheels' torque limit) with the yaw wheel
pre-loaded to -11 N m s, 1 N m s short of its 12 N m s capacity, and no gravity
gradient: both wheel limits are reached and the total angular momentum, with no
external torque, must stay constant. :func:`tumble_system`: the eclipse scenario
with a body rate and no external torque (``examples/orbit/tumble.toml``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from components.attitude import coupling_data
from components.controller import PIDGains, design_pid_lqr
from components.guidance import slew_duration_for
from cosim.system.system import System

__all__ = ["SLEW_ANGLE_DEG", "CONTROL_SAMPLE_S", "SLEW_BANDWIDTH", "TORQUE_BUDGET", "MACRO_STEP", "SETTLE_S",
           "ORDER", "CONNECTIONS", "TUMBLE_RATE", "modal_inertia", "slew_axis", "slew_gains", "rate_loop_gain",
           "sampled_loop_radius", "slew_duration", "slew_parameters", "slew_system", "tumble_system",
           "system_toml", "write_system_files", "EXAMPLES"]

ROOT = Path(__file__).resolve().parents[1]
#: Where the scenario's system files live.
EXAMPLES = ROOT / "examples" / "orbit"

#: Slew angle (deg).
SLEW_ANGLE_DEG = 30.0
#: The controller's sample time (s): every macro step of the coupling study divides it.
CONTROL_SAMPLE_S = 2.0
#: Design bandwidth of the slew PID (rad/s), see the module docstring's design rule.
SLEW_BANDWIDTH = 0.01
#: Peak of the profile's feedforward torque as a fraction of the wheels' torque limit.
TORQUE_BUDGET = 0.5
#: The scenario's macro step (s).
MACRO_STEP = 0.01
#: Time after the slew in the system file (s).
SETTLE_S = 110.0
#: Wheel torque limit of the scenario's wheels (N m, the paper's).
WHEEL_TORQUE = 0.03
#: The tumble case's initial body rate (rad/s).
TUMBLE_RATE = [0.001, -0.002, 0.0015]

ORDER = ["controller", "wheels", "structure", "attitude", "orbit", "command"]
CONNECTIONS: list[tuple[str, str]] = [
    ("attitude.q", "orbit.q"),
    ("orbit.T_gg", "attitude.T_ext"),
    ("attitude.w", "structure.w"),
    ("attitude.w_dot", "structure.w_dot"),
    ("structure.D", "attitude.D"),
    ("structure.eta_dot", "attitude.eta_dot"),
    ("structure.theta_res", "attitude.theta_res"),
    ("attitude.euler", "controller.euler"),
    ("attitude.w", "controller.w"),
    ("command.euler_cmd", "controller.euler_cmd"),
    ("command.rate_cmd", "controller.rate_cmd"),
    ("command.torque_ff", "controller.torque_ff"),
    ("controller.Tc", "wheels.T_cmd"),
    ("wheels.T_body", "attitude.Tc"),
    ("wheels.h_w", "attitude.h_w"),
    ("wheels.h_w_dot", "attitude.h_w_dot"),
]


def modal_inertia(n_modes: int = 3) -> dict[str, list[float]]:
    """Per body axis: the whole spacecraft's ``J``, the hub's ``J - delta^T delta`` and the modes' share.

    Returns
    -------
    dict
        ``J``, ``J_eff`` (kg m^2), ``modal`` (``diag(delta^T delta)``, kg m^2) and
        ``ratio`` (``J / J_eff``), each a list over roll, pitch, yaw.
    """
    cd = coupling_data(n_modes=n_modes)
    J = np.diag(cd.J)
    d = np.diag(cd.delta.T @ cd.delta)
    Je = np.diag(cd.J - cd.delta.T @ cd.delta)
    return {"J": J.tolist(), "J_eff": Je.tolist(), "modal": d.tolist(), "ratio": (J / Je).tolist()}


def slew_axis() -> int:
    """The body axis (0, 1, 2) whose inertia the flexible modes carry most of (yaw)."""
    return int(np.argmax(modal_inertia()["modal"]))


def slew_gains(bandwidth: float = SLEW_BANDWIDTH) -> PIDGains:
    """The slew PID: ``design_pid_lqr`` on the whole-spacecraft inertia at ``bandwidth`` (rad/s)."""
    return design_pid_lqr(coupling_data().J, bandwidth, integral=True)


def rate_loop_gain(gains: PIDGains, sample_time: float = CONTROL_SAMPLE_S) -> np.ndarray:
    """``Kd Ts / (J - delta^T delta)`` per axis: the sampled rate loop's gain on the hub alone (< 2: stable)."""
    cd = coupling_data()
    return np.asarray(gains.Kd) * sample_time / np.diag(cd.J - cd.delta.T @ cd.delta)


def sampled_loop_radius(gains: PIDGains, sample_time: float = CONTROL_SAMPLE_S, delay: float = 0.0,
                        n_modes: int = 10, zeta: float = 0.005) -> float:
    """Spectral radius of the sampled closed loop on the linearised rigid-flexible plant.

    The plant of :func:`components.controller.linearized_plant` (``n_modes``
    modes, damping ``zeta``) is discretised exactly over the sample with the
    torque held; the controller is :func:`components.controller.pid_sample`
    without its limit (rectangle-rule integral ``I_k = I_k-1 + Ts e_k``), its
    torque applied ``delay`` seconds after the sample (0 <= delay <= Ts; the
    previous torque acts until then). Below 1: stable.
    """
    from scipy.linalg import expm

    from components.controller import linearized_plant

    if not 0.0 <= delay <= sample_time:
        raise ValueError(f"delay = {delay!r}: expected 0 <= delay <= sample_time = {sample_time!r}")
    cd = coupling_data(n_modes=n_modes)
    P = linearized_plant(cd.J, cd.delta, cd.omega, zeta=zeta)
    A, B, C = np.asarray(P.A), np.asarray(P.B), np.asarray(P.C)
    n = A.shape[0]

    def held(T: float) -> tuple[np.ndarray, np.ndarray]:
        M = expm(np.block([[A, B], [np.zeros((3, n + 3))]]) * T)
        return M[:n, :n], M[:n, n:]

    Kp, Kd, Ki = np.diag(gains.Kp), np.diag(gains.Kd), np.diag(gains.Ki)
    theta, w = C[0:3], C[3:6]
    Kx = -(Kp + sample_time * Ki) @ theta - Kd @ w       # T_k = Kx x_k + Ki I_k-1
    A1, B1 = held(delay) if delay > 0 else (np.eye(n), np.zeros((n, 3)))
    A2, B2 = held(sample_time - delay)
    Z = np.zeros((3, 3))
    # state [x_k, I_k-1, T_k-1] -> [x_k+1, I_k, T_k]
    M = np.block([[A2 @ A1 + B2 @ Kx, B2 @ Ki, A2 @ B1],
                  [-sample_time * theta, np.eye(3), Z],
                  [Kx, Ki, Z]])
    return float(np.abs(np.linalg.eigvals(M)).max())


def slew_duration(angle_deg: float = SLEW_ANGLE_DEG, budget: float = TORQUE_BUDGET,
                  torque_max: float = WHEEL_TORQUE) -> float:
    """The cycloidal duration whose feedforward peaks at ``budget * torque_max`` about the slew axis, up to 10 s."""
    J = modal_inertia()["J"][slew_axis()]
    return 10.0 * math.ceil(slew_duration_for(math.radians(angle_deg), J, budget * torque_max) / 10.0 - 1e-9)


def slew_parameters(variant: str = "nominal") -> dict[str, dict[str, Any]]:
    """Parameters of every component of the slew scenario.

    Parameters
    ----------
    variant : {'nominal', 'saturating'}
        ``'saturating'``: half the duration, the yaw wheel pre-loaded 1 N m s short
        of its capacity, no gravity gradient (module docstring).
    """
    if variant not in ("nominal", "saturating"):
        raise ValueError(f"variant = {variant!r}: expected 'nominal' or 'saturating'")
    axis = slew_axis()
    J = modal_inertia()["J"]
    g = slew_gains()
    end = [0.0, 0.0, 0.0]
    end[axis] = math.radians(SLEW_ANGLE_DEG)
    duration = slew_duration()
    q0 = [1.0, 0.0, 0.0, 0.0]
    wheels: dict[str, Any] = {}
    gravity = True
    limit = WHEEL_TORQUE
    if variant == "saturating":
        duration = duration / 2.0
        h0 = [0.0, 0.0, 0.0]
        h0[axis] = -11.0           # the slew takes the wheel's momentum towards -h_max
        wheels = {"h0": h0}
        gravity = False
        limit = 0.1                # commands beyond the wheels: their own torque limit scales them
    return {
        "orbit": {"altitude": 685e3, "beta_deg": 0.0, "u0_deg": 0.0, "q": q0, "gravity_gradient": gravity},
        "structure": {"zeta": 0.005, "alpha_T": 0.0},
        "attitude": {"q0": q0, "max_substep": 0.05},
        "controller": {"Kp": g.Kp.tolist(), "Kd": g.Kd.tolist(), "Ki": g.Ki.tolist(), "sample_time": CONTROL_SAMPLE_S,
                       "torque_limit": limit},
        "wheels": wheels,
        "command": {"euler_start": [0.0, 0.0, 0.0], "euler_end": end, "t_start": 0.0, "duration": duration,
                    "inertia": J},
    }


def slew_system(params: dict[str, dict[str, Any]] | None = None, macro_step: float = MACRO_STEP,
                stop_time: float | None = None, record_every: int | None = None,
                algorithm: Any = "gauss-seidel", name: str = "slew", initialization: str = "sweep") -> System:
    """The slew scenario as a :class:`~cosim.system.system.System` (default: the slew and :data:`SETTLE_S`).

    ``record_every`` defaults to one row per second (per step above 1 s). ``initialization``:
    how the cycle of the components starts (:mod:`cosim.core.initialisation`; default
    ``"sweep"``, so the attitude's initial ``H`` holds the wheels' initial momentum).
    """
    params = params or slew_parameters()
    if stop_time is None:
        stop_time = float(params["command"]["duration"]) + SETTLE_S
    if record_every is None:
        record_every = max(1, round(1.0 / macro_step))
    s = System(stop_time=stop_time, macro_step=macro_step, algorithm=algorithm,
               order=ORDER if isinstance(algorithm, str) else None, record_every=record_every, name=name,
               initialization={"cycles": initialization})
    for comp, model in (("orbit", "Orbit"), ("structure", "Structure"), ("attitude", "Attitude"),
                        ("controller", "PDController"), ("wheels", "Wheels"), ("command", "SlewCommand")):
        s.add(comp, model=model, parameters=params[comp])
    for a, b in CONNECTIONS:
        s.connect(a, b)
    return s


def tumble_system(macro_step: float = 0.1, stop_time: float | None = None, record_every: int = 1,
                  algorithm: Any = None) -> System:
    """The no-external-torque case: ``examples/orbit/tumble.toml`` at another macro step.

    The eclipse scenario (``examples/orbit/eclipse.toml``) with ``attitude.w0 =``
    :data:`TUMBLE_RATE`, ``orbit.gravity_gradient = false`` and
    ``structure.alpha_T = 0``: no torque from outside, so the attitude's ``H`` must
    stay constant. The orbit and thermal components (mechanically inert here) keep
    their 1 s and 10 s periods as whole multiples of ``macro_step`` (at least one
    step); the controller keeps its 0.1 s sample (once per step above it).
    """
    s = System.from_toml(EXAMPLES / "tumble.toml")
    s.macro_step = macro_step
    if stop_time is not None:
        s.stop_time = stop_time
    s.record_every = record_every
    s.components["orbit"].step_multiple = max(1, round(1.0 / macro_step))
    s.components["thermal"].step_multiple = max(1, round(10.0 / macro_step))
    if algorithm is not None:  # None: the file's (implicit)
        if not isinstance(algorithm, str):
            s.order = None
        s.algorithm = algorithm
    return s


def _value(v: Any) -> str:
    import json

    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, (float, np.floating)) else repr(v)


def system_toml(s: System, header: list[str]) -> str:
    """The text of a system file for ``s`` (named algorithm, parameters, connections), ``header`` as comments."""
    lines = [f"# {h}" if h else "#" for h in header] + [
        "", "[system]", f'name = "{s.name}"', f"start_time = {s.start_time!r}", f"stop_time = {s.stop_time!r}",
        f"macro_step = {s.macro_step!r}",
        f'algorithm = "{s.algorithm}"']
    if s.order:
        lines.append(f"order = {_value(s.order)}")
    lines += [f"record_every = {s.record_every}", ""]
    if s.initialization:
        lines += ["[initialization]", *(f"{k} = {_value(v)}" for k, v in dict(s.initialization).items()), ""]
    for name, spec in s.components.items():
        lines += [f"[components.{name}]", f'model = "{spec.model}"']
        if spec.step_multiple != 1:
            lines.append(f"step_multiple = {spec.step_multiple}")
        lines.append(f"[components.{name}.parameters]")
        lines += [f"{k} = {_value(v)}" for k, v in spec.parameters.items()]
        lines.append("")
    for c in s.connections:
        lines += ["[[connections]]", f'from = "{c.source}"', f'to = "{c.target}"', ""]
    return "\n".join(lines)


_GENERATED = "Generated by `python examples/orbit/slew.py --write-toml` (do not edit by hand);"


def _tumble_from_eclipse() -> System:
    s = System.from_toml(EXAMPLES / "eclipse.toml")
    s.name = "tumble"
    s.algorithm_options = {}   # the eclipse's Gauss-Seidel options are not the implicit algorithm's
    s.stop_time = 200.0
    s.components["attitude"].parameters["w0"] = list(TUMBLE_RATE)
    s.components["orbit"].parameters["gravity_gradient"] = False
    s.components["orbit"].parameters["srp"] = False
    s.components["structure"].parameters["alpha_T"] = 0.0
    # no thermal load, no gravity gradient: the eclipse scenario's static start (the structure at
    # rest under its thermal load, the wheels balancing the gravity gradient) does not apply
    for comp, key in (("structure", "eta_init"), ("attitude", "eta_init"), ("controller", "integral0")):
        s.components[comp].parameters.pop(key, None)
    s.components["attitude"].parameters["q0"] = list(s.components["orbit"].parameters["q"])
    # strong coupling: implicit, with the exchange of step means it makes conservative
    s.algorithm = "implicit"
    for comp in ("structure", "attitude"):
        s.components[comp].parameters["exchange"] = "mean"
    return s


def system_files() -> dict[str, str]:
    """The scenario's system files by name: ``slew.toml``, ``slew_saturating.toml``, ``tumble.toml``."""
    sat = slew_parameters("saturating")
    return {
        "slew.toml": system_toml(slew_system(), [
            "The slew scenario: a 30 deg yaw slew of the flexible spacecraft (docs/orbit.md, 'The slew scenario').",
            _GENERATED, "a test keeps it equal to hooptruss.slew_scenario.slew_system().", "",
            "  cosim run examples/orbit/slew.toml --rrd slew.rrd"]),
        "slew_saturating.toml": system_toml(
            slew_system(sat, stop_time=float(sat["command"]["duration"]) + SETTLE_S, name="slew_saturating"), [
                "The slew in half the time with the yaw wheel near its capacity, no gravity gradient: both wheel",
                "limits are reached; with no external torque attitude.H stays constant (docs/orbit.md, 'The slew scenario').",
                _GENERATED, "a test keeps it equal to hooptruss.slew_scenario.slew_system(slew_parameters('saturating')).",
                "", "  cosim run examples/orbit/slew_saturating.toml --csv slew_saturating.csv"]),
        "tumble.toml": system_toml(_tumble_from_eclipse(), [
            "The eclipse scenario with a body rate and no external torque: attitude.w0 = "
            f"{list(TUMBLE_RATE)}, orbit.gravity_gradient = false, orbit.srp = false,",
            "structure.alpha_T = 0. The total angular momentum attitude.H must stay constant (docs/orbit.md, "
            "'The slew scenario').",
            "Implicit coupling with the structure and attitude exchanging step means (exchange = \"mean\"): "
            "momentum conserved to 8e-6",
            "over 200 s at 0.1 s (docs/cosim.md, 'Exchanging step means'). The explicit coupling diverges "
            "at 0.1 s (t = 82 s):", "",
            "  cosim run examples/orbit/tumble.toml --algorithm gauss-seidel --set structure.exchange=end "
            "--set attitude.exchange=end", "",
            _GENERATED, "a test keeps it equal to examples/orbit/eclipse.toml with those changes.", "",
            "  cosim run examples/orbit/tumble.toml --csv tumble.csv"]),
    }


def write_system_files(directory: Path = EXAMPLES) -> list[Path]:
    """Write :func:`system_files` into ``directory``; returns the paths."""
    out = []
    for name, text in system_files().items():
        p = Path(directory) / name
        p.write_text(text)
        out.append(p)
    return out
