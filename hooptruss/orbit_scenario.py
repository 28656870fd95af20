"""The eclipse scenario: the hoop-truss spacecraft over one 685 km orbit (docs/orbit.md).

Six components: ``orbit`` (:class:`components.orbit.Orbit`), ``thermal``
(geometric mode, with the orbit's shadow, Earth IR and albedo), ``structure``,
``attitude`` (the environmental torque, gravity gradient and solar radiation
pressure, on ``T_ext``, wheel momentum on ``h_w``),
``controller`` (:class:`components.controller.PDController` as a PID retuned
below the first flexible mode, :func:`orbit_controller_gains`) and
``wheels`` (:class:`components.wheels.Wheels`)::

    attitude.q --> orbit.q
    orbit.sun_dir, shadow, nadir, q_ir, q_albedo, earth_radius_angle --> thermal (same names; nadir -> nadir_dir)
    orbit.T_env --> attitude.T_ext    (T_gg + T_srp)
    thermal.T_mean/T_y/T_z --> structure;  attitude.w, w_dot --> structure
    structure.D, eta_dot, theta_res --> attitude
    attitude.euler, w --> controller;  controller.Tc --> wheels.T_cmd
    wheels.T_body, h_w, h_w_dot --> attitude.Tc, h_w, h_w_dot

Sun-pointing: the attitude holds the paper's lighting (the sun at 60 deg from
the ring axis in bay 1's face plane, :data:`components.attitude.DEFAULT_SUN_INERTIAL`
in body axes) while the orbit (beta = 0 by default) carries the spacecraft
through the Earth's shadow. Multi-rate: base step 0.1 s (controller,
wheels, structure, attitude), orbit and thermal every 1 s
(:data:`hooptruss.orbit_thermal.THERMAL_STEP`: the eclipse-exit temperature
converged to 0.01 K there). Gauss-Seidel order controller, wheels, thermal,
structure, attitude, orbit; the orbit's outputs to the thermal are extrapolated
linearly and given to it with their slopes (it integrates them as ramps over
its step, so the 8.7 s penumbra is resolved); every other link is held
(zero-order hold, as before: :data:`HOLD`). The thermal state starts
orbit-periodic (:func:`components.thermal_env.periodic_state`), the structure at
rest in the static deformation of its initial loads (``eta_init = 'static'`` on the
structure and the attitude; the hub on its commanded attitude,
:func:`static_start_quaternion`) and the wheels balancing the initial environmental
torque (:func:`equilibrium_integral`): no start-up kick.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from components.attitude import DEFAULT_SUN_INERTIAL, coupling_data
from components.controller import PIDGains, design_pid_lqr
from components.kinematics import quat_from_axis_angle, quat_to_euler
from components.orbit import AU, MU_EARTH, R_EARTH, R_SUN, Orbit, beta_frame_sun
from components.thermal import Thermal
from components.thermal_env import periodic_state
from cosim.system.system import System

from .orbit_thermal import ENV_LINKS, THERMAL_STEP
from .paper import SPACECRAFT_CONNECTIONS

__all__ = ["ORBIT_BANDWIDTH", "ORBIT_ZETA", "MACRO_STEP", "SETTLED_S", "orbit_controller_gains", "orbit_margins",
           "sun_pointing_quaternion", "static_start_quaternion", "equilibrium_integral",
           "scenario_parameters", "scenario_system", "shadow_transitions",
           "eclipse_closed_form", "scenario_metrics", "run_scenario", "CONNECTIONS", "ORDER", "HOLD",
           "ALGORITHM_OPTIONS"]

#: Design bandwidth of the orbit controller (rad/s): the LQR PID of ``design_pid_lqr`` on the
#: whole-spacecraft inertia; its crossover (0.12 rad/s) sits at 1/5 of the first flexible mode
#: (0.616 rad/s with recoil).
ORBIT_BANDWIDTH = 0.05
#: Modal damping assumed in the scenario's structure and in the margins (0.5 %, not in the paper).
ORBIT_ZETA = 0.005
#: Base macro step of the scenario (s): also the controller's sample time.
MACRO_STEP = 0.1
#: The start-up transient is over by this time (s): the closed loop's slowest pole (-8.8e-3 1/s,
#: :func:`orbit_margins`) has decayed by e^-9 (the "after transient" attitude metric starts here).
SETTLED_S = 1000.0

ORDER = ["controller", "wheels", "thermal", "structure", "attitude", "orbit"]
CONNECTIONS: list[tuple[str, str]] = [
    ("attitude.q", "orbit.q"),
    *ENV_LINKS,
    ("orbit.T_env", "attitude.T_ext"),
    *SPACECRAFT_CONNECTIONS,
    ("attitude.euler", "controller.euler"),
    ("attitude.w", "controller.w"),
    ("controller.Tc", "wheels.T_cmd"),
    ("wheels.T_body", "attitude.Tc"),
    ("wheels.h_w", "attitude.h_w"),
    ("wheels.h_w_dot", "attitude.h_w_dot"),
]

#: The outputs held over a step (zero-order hold): the sources of every link but the orbit's to the thermal.
HOLD: list[str] = sorted({a for a, _ in CONNECTIONS} - {a for a, _ in ENV_LINKS})
#: The Gauss-Seidel options: the orbit's outputs to the thermal as ramps, everything else held.
ALGORITHM_OPTIONS: dict[str, Any] = {"extrapolation": "linear", "hold": HOLD}


def orbit_controller_gains(bandwidth: float = ORBIT_BANDWIDTH) -> PIDGains:
    """PID gains of the orbit scenario: LQR (python-control) on the rigid spacecraft at ``bandwidth``.

    Design rule: the loop's crossover below 1/5 of the first flexible mode, so
    the flexible modes are gain-stabilised and a 0.1 s sample is 80 times
    faster than the crossover; the integral rejects the gravity-gradient bias.
    """
    return design_pid_lqr(coupling_data().J, bandwidth, integral=True)


def orbit_margins(gains: PIDGains | None = None, n_modes: int = 10, zeta: float = ORBIT_ZETA,
                  sample_time: float = MACRO_STEP) -> dict[str, Any]:
    """Loop-at-a-time margins of the orbit controller on a plant with ``n_modes`` flexible modes.

    Half a sample of delay (Gauss-Seidel, ZOH) and 1.5 samples (one more, a
    Jacobi master), :func:`components.controller.loop_margins`.
    """
    import warnings

    from components.controller import linearized_plant, loop_margins, pid_continuous

    g = gains or orbit_controller_gains()
    cd = coupling_data(n_modes=n_modes)
    P = linearized_plant(cd.J, cd.delta, cd.omega, zeta=zeta)
    out: dict[str, Any] = {"first_mode_rad_s": float(cd.omega[0]), "n_modes": n_modes, "zeta": zeta}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for key, d in (("half_sample", 0.5 * sample_time), ("one_and_half_samples", 1.5 * sample_time)):
            out[key] = [loop_margins(P, pid_continuous(g), a, delay=d) for a in range(3)]
    return out


def sun_pointing_quaternion(sun_inertial: np.ndarray, sun_body: Any = DEFAULT_SUN_INERTIAL) -> np.ndarray:
    """Attitude ``q`` (body -> inertial) with ``R(q) sun_body = sun_inertial`` (shortest rotation)."""
    a = np.asarray(sun_body, float) / np.linalg.norm(sun_body)
    b = np.asarray(sun_inertial, float) / np.linalg.norm(sun_inertial)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    if s < 1e-15:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return quat_from_axis_angle(axis / s, math.atan2(s, float(a @ b)))


def scenario_parameters(beta_deg: float = 0.0, altitude: float = 685e3, u0_deg: float = 0.0,
                        thermal_state: np.ndarray | None = None, srp: bool = True) -> dict[str, dict[str, Any]]:
    """Parameters of every component; computes the orbit-periodic thermal state unless given.

    ``srp``: the orbit's solar radiation pressure torque (on by default: the spacecraft feels
    it; the default optical coefficients of :class:`components.orbit.Orbit`).
    """
    sun = beta_frame_sun(math.radians(beta_deg))
    q0 = sun_pointing_quaternion(sun)
    euler0, _ = quat_to_euler(q0)
    g = orbit_controller_gains()
    orbit = {"altitude": altitude, "beta_deg": beta_deg, "u0_deg": u0_deg, "q": q0.tolist()}
    if srp:
        orbit["srp"] = True
    if thermal_state is None:
        o = Orbit(**orbit)
        thermal_state, _ = periodic_state(Thermal(mode="geometric"), o, macro_step=10.0, tol=1e-6)
    x = np.asarray(thermal_state, float)
    structure = {"zeta": ORBIT_ZETA, "eta_init": "static"}
    return {
        "orbit": orbit,
        "thermal": {"mode": "geometric", "T_init": "given", "T_mean0": x[0].tolist(), "T_y0": x[1].tolist(),
                    "T_z0": x[2].tolist()},
        "structure": structure,
        "attitude": {"q0": static_start_quaternion(q0, x, structure).tolist(), "sun_inertial": sun.tolist(),
                     "max_substep": 0.05, "eta_init": "static"},
        "controller": {"Kp": g.Kp.tolist(), "Kd": g.Kd.tolist(), "Ki": g.Ki.tolist(), "sample_time": MACRO_STEP,
                       "euler_cmd": euler0.tolist(), "integral0": equilibrium_integral(orbit, q0, g).tolist()},
        "wheels": {},
    }


def static_start_quaternion(q_hub: np.ndarray, thermal_state: np.ndarray,
                            structure: dict[str, Any] | None = None) -> np.ndarray:
    """The attitude's ``q0`` for which the hub starts at ``q_hub`` with the structure in its static state.

    The attitude's output ``q`` is its integrated ``q`` turned by the structure's ``theta_res``
    (:meth:`components.attitude.Attitude.hub_quaternion`): the hub rotation that balances the
    momentum of the static correction's deformation. Starting deformed
    (``eta_init = 'static'``), the hub points at ``q_hub`` at ``t = 0`` (the controller's
    command: no initial pointing error) when ``q0 = q_hub (x) exp(-theta_res(0))``, with
    ``theta_res(0)`` of the initial temperatures (``thermal_state``: rows ``T_mean``, ``T_y``,
    ``T_z``, what the thermal component starts with) and the structure's ``parameters``.
    """
    from components.kinematics import quat_from_rotation_vector, quat_multiply
    from components.structure.component import StructureModal

    st = StructureModal("structure", **(structure or {}))
    x = np.asarray(thermal_state, float)
    for name, row in zip(("T_mean", "T_y", "T_z"), x):
        st.set(name, row)
    st.initialize(0.0)
    return np.asarray(quat_multiply(np.asarray(q_hub, float), quat_from_rotation_vector(-st["theta_res"])), float)


def equilibrium_integral(orbit: dict[str, Any], q_hub: np.ndarray, gains: PIDGains) -> np.ndarray:
    """The controller's initial integral for which the wheels balance the initial environmental torque.

    At rest on its commanded attitude (no angle error, no rate) the PID's torque is
    ``Ki integral``; with ``integral = -T_env(0) / Ki`` the wheels cancel the environmental
    torque at ``t = 0`` (body axes, the orbit's ``T_env``, gravity gradient plus solar
    radiation pressure when switched on, at the hub attitude ``q_hub``), so
    the spacecraft starts in equilibrium: ``w_dot(0) = 0``, and the structure's static state
    (``eta_init = 'static'``) is that of the thermal load alone. A PD (``Ki = 0`` on an axis)
    keeps a zero integral there.
    """
    o = Orbit(**{**{k: v for k, v in orbit.items() if k != "q"}, "q": np.asarray(q_hub, float).tolist()})
    o.initialize(0.0)
    ki = np.asarray(gains.Ki, float)
    t_env = np.asarray(o["T_env"], float)
    return np.divide(-t_env, ki, out=np.zeros(3), where=ki > 0.0)


def scenario_system(params: dict[str, dict[str, Any]] | None = None, macro_step: float = MACRO_STEP,
                    stop_time: float | None = None, record_every: int = 10,
                    step_multiples: tuple[int, int] | None = None, initialization: str = "sweep") -> System:
    """The eclipse scenario as a :class:`~cosim.system.system.System` (default: one orbit, rounded to 10 s steps).

    ``step_multiples = (orbit, thermal)``: the two slow components' step multiples of
    ``macro_step`` (default: both every :data:`~hooptruss.orbit_thermal.THERMAL_STEP` = 1 s whatever the base step;
    ``(1, 1)`` steps every component at ``macro_step``, the convergence study of
    ``tests/test_reference_orbit.py``). ``initialization``: how the cycle of the six
    components starts (:mod:`cosim.core.initialisation`; default ``"sweep"``: every
    initial output from the others' initial outputs, ``"sequential"`` as before).
    """
    params = params or scenario_parameters()
    o = Orbit(**{k: v for k, v in params["orbit"].items() if k != "q"})
    if stop_time is None:
        stop_time = 10.0 * round(o.period() / 10.0)
    s = System(stop_time=stop_time, macro_step=macro_step, algorithm="gauss-seidel", order=ORDER,
               record_every=record_every, name="eclipse", initialization={"cycles": initialization},
               algorithm_options=ALGORITHM_OPTIONS)
    if step_multiples is None:
        m_orbit = m_thermal = max(1, round(THERMAL_STEP / macro_step))
    else:
        m_orbit, m_thermal = (int(m) for m in step_multiples)
    s.add("orbit", model="Orbit", parameters=params["orbit"], step_multiple=m_orbit)
    s.add("thermal", model="Thermal", parameters=params["thermal"], step_multiple=m_thermal)
    s.add("structure", model="Structure", parameters=params["structure"])
    s.add("attitude", model="Attitude", parameters=params["attitude"])
    control = dict(params["controller"])
    control["sample_time"] = macro_step
    s.add("controller", model="PDController", parameters=control)
    s.add("wheels", model="Wheels", parameters=params["wheels"])
    for a, b in CONNECTIONS:
        s.connect(a, b)
    return s


def eclipse_closed_form(altitude: float, beta_deg: float) -> tuple[float, float]:
    """(umbra duration, one penumbra transit) in s, sun at infinity (docs/orbit.md, tests/test_orbit.py)."""
    a = R_EARTH + altitude
    n = math.sqrt(MU_EARTH / a ** 3)
    te, ts = math.asin(R_EARTH / a), R_SUN / AU
    cb = math.cos(math.radians(beta_deg))
    d_pen = math.acos(min(1.0, math.cos(te + ts) / cb))
    d_umb = math.acos(min(1.0, math.cos(te - ts) / cb))
    return 2.0 * d_umb / n, (d_pen - d_umb) / n


def shadow_transitions(orbit: Orbit, h: float = 10.0, tol: float = 1e-4) -> dict[str, float]:
    """Times of penumbra entry, umbra entry, umbra exit, penumbra exit over one orbit from ``t = 0``.

    Steps the component by ``h`` and bisects each change of regime (lit,
    penumbra, umbra) by restoring the state at the step's start.
    """
    def regime(f: float) -> int:
        return 2 if f == 1.0 else (0 if f == 0.0 else 1)

    names = {(2, 1): "pen_entry", (1, 0): "umbra_entry", (0, 1): "umbra_exit", (1, 2): "pen_exit"}
    out: dict[str, float] = {}
    orbit.initialize(0.0)
    for k in range(int(orbit.period() / h) + 1):
        t = k * h
        before = orbit.get_state()
        r0 = regime(orbit["shadow"])
        orbit.step(t, h)
        r1 = regime(orbit["shadow"])
        if r1 != r0:
            lo, hi = 0.0, h
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                orbit.set_state(before)
                orbit.step(t, mid)
                lo, hi = (mid, hi) if regime(orbit["shadow"]) == r0 else (lo, mid)
            out[names.get((r0, r1), f"{r0}->{r1}")] = t + 0.5 * (lo + hi)
            orbit.set_state(before)
            orbit.step(t, h)
    return out


def _cols(r: Any, base: str, n: int) -> np.ndarray:
    return np.column_stack([r.column(f"{base}[{i}]") for i in range(1, n + 1)])


def scenario_metrics(r: Any, params: dict[str, dict[str, Any]], convergence: bool = True) -> dict[str, Any]:
    """The reproduce section's numbers from a scenario run (eclipse, temperatures, pointing, wheels).

    Displacements are the largest vector norm of a truss node's translation relative to the
    hub (``structure.u_nodes``): ``max_node_disp_m`` over the whole run,
    ``max_node_disp_after_startup_m`` after ``startup_s``
    (:func:`hooptruss.orbit_metrics.startup_window_s`), ``max_node_disp_quasi_static_m`` the
    full FE's static solution over the recorded temperatures
    (:func:`hooptruss.quasi_static.quasi_static_maximum`, an independent model).
    ``scenario_momentum_drift_Nms``: the largest ``|H(t) - H(0) - integral R(q) T_ext dt|``
    (``T_ext`` what drives ``attitude.T_ext``: ``orbit.T_env``)
    (:func:`hooptruss.orbit_metrics.momentum_drift`), relative to
    ``scenario_momentum_exchanged_Nms`` (the largest wheel momentum).
    ``T_beam_min_K`` / ``T_beam_max_K``: the coldest and hottest beam over the run, of its mean
    temperature and of its surface (``T_mean -+ |(T_y, T_z)|``), with the beam (1-based) and the
    time (:func:`hooptruss.orbit_thermal.beam_extremes`). ``T_exit_convergence`` (unless
    ``convergence`` is False; orbit + thermal runs, about a minute):
    :func:`hooptruss.orbit_thermal.exit_convergence`.
    """
    from .orbit_thermal import beam_extremes, exit_convergence

    from components.structure.geometry import BEAM_CLASSES, hoop_truss

    orbit_p = {k: v for k, v in params["orbit"].items() if k != "q"}
    tr = shadow_transitions(Orbit(**orbit_p))
    umbra_cf, pen_cf = eclipse_closed_form(orbit_p.get("altitude", 685e3), orbit_p.get("beta_deg", 0.0))
    t = r.time
    truss = hoop_truss(16, 2.0, 2.0)
    T = _cols(r, "thermal.T_mean", 4 * truss.n_bays)
    Ty, Tz = _cols(r, "thermal.T_y", 4 * truss.n_bays), _cols(r, "thermal.T_z", 4 * truss.n_bays)
    per_class_min, per_class_max, at_exit = {}, {}, {}
    exit_t = tr.get("pen_exit", tr.get("umbra_exit"))
    k_exit = int(np.argmin(np.abs(t - exit_t))) if exit_t is not None else len(t) - 1
    for c, name in enumerate(BEAM_CLASSES):
        sel = truss.beam_class == c
        mean = T[:, sel].mean(axis=1)
        per_class_min[name] = float(mean.min())
        per_class_max[name] = float(mean.max())
        at_exit[name] = {"T_mean_K": float(T[k_exit, sel].mean()),
                         "T_pert_K": float(np.hypot(Ty[k_exit, sel], Tz[k_exit, sel]).mean())}
    u = _cols(r, "structure.u_nodes", 3 * truss.nodes.shape[0]).reshape(len(t), -1, 3)
    disp = np.linalg.norm(u, axis=2).max(axis=1)   # the largest vector norm of a node's translation
    from .orbit_metrics import momentum_drift, startup_window_s
    from .quasi_static import quasi_static_maximum

    startup = startup_window_s(float(params["structure"].get("zeta", 0.0)), SETTLED_S, params["structure"])
    after = t >= startup
    source = next(a for a, b in CONNECTIONS if b == "attitude.T_ext")
    drift = momentum_drift(r, torque=source)
    qs = quasi_static_maximum(r, params["structure"])
    euler = _cols(r, "attitude.euler", 3)
    cmd = np.asarray(params["controller"]["euler_cmd"], float)
    err = np.degrees(np.linalg.norm(np.angle(np.exp(1j * (euler - cmd))), axis=1))
    k_err = int(np.argmax(err))
    late = t >= SETTLED_S   # after the start-up transient: what the eclipse does to the pointing
    k_late = int(np.argmax(np.where(late, err, -1.0)))
    h = _cols(r, "wheels.h", 3)
    extremes = beam_extremes(t, T, Ty, Tz)
    return {
        "eclipse_duration_s": tr["umbra_exit"] - tr["umbra_entry"],
        "eclipse_duration_closed_form_s": umbra_cf,
        "penumbra_duration_s": tr["umbra_entry"] - tr["pen_entry"],
        "penumbra_duration_closed_form_s": pen_cf,
        "eclipse_exit_s": exit_t,
        "T_mean_min_K": per_class_min,
        "T_mean_max_K": per_class_max,
        "tubes_at_eclipse_exit": at_exit,
        **extremes,
        "T_exit_convergence": exit_convergence(params, exit_t) if convergence and exit_t is not None else None,
        "max_node_disp_m": float(disp.max()),
        "max_node_disp_time_s": float(t[int(np.argmax(disp))]),
        "startup_s": startup,
        "max_node_disp_after_startup_m": float(disp[after].max()) if after.any() else None,
        "max_node_disp_quasi_static_m": qs["max_node_disp_m"],
        "max_node_disp_quasi_static_time_s": qs["time_s"],
        "scenario_momentum_drift_Nms": drift["drift_Nms"],
        "scenario_momentum_drift_time_s": drift["time_s"],
        "scenario_momentum_exchanged_Nms": drift["exchanged_Nms"],
        "scenario_momentum_drift_relative": drift["relative"],
        "max_attitude_error_deg": float(err[k_err]),
        "max_attitude_error_time_from_eclipse_exit_s": float(t[k_err] - exit_t) if exit_t is not None else None,
        "settled_s": SETTLED_S,
        "max_attitude_error_after_transient_deg": float(err[k_late]),
        "max_attitude_error_after_transient_time_from_eclipse_exit_s":
            float(t[k_late] - exit_t) if exit_t is not None else None,
        "max_wheel_momentum_Nms": float(np.abs(h).max()),
        "srp_torque_max_Nm": float(np.linalg.norm(_cols(r, "orbit.T_srp", 3), axis=1).max()),
        "wheel_momentum_saturated": bool(np.any(r.column("wheels.momentum_saturated"))),
        "stop_time_s": float(t[-1]),
    }


def run_scenario(master: str = "inprocess", params: dict[str, dict[str, Any]] | None = None,
                 observers: list | None = None, **kw: Any) -> tuple[Any, float]:
    """Build and run the scenario; returns ``(RunResult, wall seconds of the run)``."""
    s = scenario_system(params, **kw)
    t = time.perf_counter()
    with s.build(master, observers=observers or []) as ex:
        r = ex.run()
    return r, time.perf_counter() - t
