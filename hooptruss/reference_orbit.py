"""Monolithic reference of the orbit scenario: orbit, environment, thermal, structure, attitude, PID, wheels.

The eclipse scenario of :mod:`hooptruss.orbit_scenario` (docs/orbit.md) as one
ODE integrated at tight tolerance, the ground truth its co-simulation converges
to as the macro step shrinks (``tests/test_reference_orbit.py``). It extends
:class:`hooptruss.reference.MonolithicReference` (thermal eq. 17-18, modal
structure eq. 19-23 with recoil, centrifugal load and static correction,
attitude eq. 24) with the scenario's components, every one evaluated at the
same instant (no held inputs, no coupling delay). The state is

    y = [q (4), w (3), eta, eta' (n), Tbar, T_y, T_z (3 x n_beams), x_hub, v_hub (3, 3),
         h (n_wheels), int e (3)]

* **orbit**: a closed form of time, not a state: ``r(t)`` from
  :meth:`components.orbit.Orbit.position` (``u = u0 + n t``), and from it, with
  the hub attitude ``q_hub`` (the integrated ``q`` turned by the static
  correction, what the attitude component outputs as ``q``), the sun and nadir
  directions in body axes, the shadow factor
  (:func:`components.orbit.shadow_factor`), the Earth IR and albedo fluxes
  (:func:`components.orbit.earth_fluxes`) and the gravity-gradient torque
  ``3 mu / r^3 (rb x J rb)`` (:func:`components.orbit.gravity_gradient_torque`),
  plus, with the orbit's ``srp`` on, the solar radiation pressure torque
  (:meth:`components.orbit.Orbit.srp_torque`) and with ``sun_model =
  'ephemeris'`` the moving sun (:meth:`components.orbit.Orbit.sun_at`);
* **thermal** (eq. 18 with the environment, components/thermal_env.py):
  ``x' = tube_rhs(x, 1, shadow A(s_body)) + E(nadir, sun, rho, q_ir, albedo S0)`` (the thermal's
  ``earth_model``: diffuse view factors, components/earth_view.py, or collimated from nadir);
* **attitude with wheels and gravity gradient** (components/attitude_ext.py):
  ``(J - delta^T delta) w' = -w x (J w + delta^T eta' + A h) + T_body + D + T_gg (+ T_srp)``,
  ``T_body = -A h'``;
* **wheels**: ``h_i' = tau_i - (c_v / I_w) h_i`` with ``tau`` the command
  distributed and scaled by :func:`components.wheels.distribute`;
* **controller**: the PID's *continuous* law ``Tc = sat(Kp e + Ki int e - Kd w)``,
  ``e = wrap(theta_c - theta)``, ``(int e)' = e`` (the limit of the sampled
  :func:`components.controller.pid_sample` as the sample time, which the
  scenario ties to the macro step, goes to zero); or, with ``sampled = True``,
  the sampled law itself, exactly as the controller component runs it: at
  ``t_k = k * sample_time`` the state is sampled, :func:`pid_sample` computes the
  torque (and its rectangle-rule integral), held until ``t_k+1`` (what a master
  stepping the controller first produces at any macro step dividing the sample
  time);
* **command** (optional, key ``command``): a
  :class:`components.guidance.SlewCommand` whose ``euler_cmd``, ``rate_cmd`` and
  ``torque_ff`` the controller tracks (``Tc = Kp e + Ki int e - Kd (w - w_c) + T_ff``);
  without it the controller's own ``euler_cmd`` is held;
* **thermal** (optional with ``structure.alpha_T = 0``): without the key the
  temperatures load nothing, so they are not integrated (a system without the
  thermal component, the structure's temperature inputs held).

**Non-smooth parts, handled by checking the operating range.** The torque
limits (the controller's per-axis clip, the wheels' scaling), the integral's
anti-windup, the wheels' momentum capacity and Coulomb friction (a sign
and stiction) make the right-hand side non-smooth. The scenario stays in the
smooth range (peak command ~7e-4 N m against 0.03 N m, wheel momentum far from
12 N m s, no Coulomb friction): :meth:`OrbitReference.run` records the largest
command, torque scale and wheel momentum, and raises :class:`StepError` if a
limit is reached or :class:`ParameterError` for Coulomb friction, rather than
integrating through a kink the accuracy claim would not cover. (With the sampled
controller the torque limits act at the samples only, on a torque then held: no
kink inside an integration, so they are allowed there; the momentum capacity is not.) The shadow
factor has kinks at the penumbra's ends (continuous, not differentiable): the
adaptive step shortens there; the integration is restarted at every recording
instant (default every second), which also renormalises the quaternion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from scipy.integrate import solve_ivp

from components.attitude_ext import angular_acceleration_ext
from components.controller import PDController, pid_sample, wrap_angle
from components.errors import ParameterError, StepError
from components.kinematics import quat_derivative, quat_to_dcm, quat_to_euler
from components.orbit import AU, MU_EARTH, R_EARTH, R_SUN, Orbit, earth_fluxes, gravity_gradient_torque, \
    shadow_factor
from components.thermal import lighting_forcing, tube_rhs
from components.earth_view import diffuse_earth_forcing
from components.thermal_env import earth_forcing
from components.wheels import Wheels, distribute, wheel_axes
from hooptruss.reference import MonolithicReference

__all__ = ["OrbitReferenceResult", "OrbitReference", "u0_before_eclipse", "cosim_histories", "convergence_errors",
           "convergence_study"]


def u0_before_eclipse(lead_s: float, altitude: float = 685e3, beta_deg: float = 0.0) -> float:
    """Argument of latitude at ``t = 0`` (deg, from orbit noon) putting the penumbra entry ``lead_s`` later.

    Closed form with the sun at infinity (docs/orbit.md, "Eclipse closed forms"): the
    penumbra starts at ``u = pi - acos(cos(theta_E + theta_s) / cos beta)``.
    """
    a = R_EARTH + altitude
    n = math.sqrt(MU_EARTH / a ** 3)
    te, ts = math.asin(R_EARTH / a), R_SUN / AU
    c = math.cos(te + ts) / math.cos(math.radians(beta_deg))
    if c >= 1.0:
        raise ParameterError(f"u0_before_eclipse: beta_deg = {beta_deg!r} is above the critical beta angle "
                             f"(no eclipse)")
    return math.degrees(math.pi - math.acos(c) - n * lead_s)


@dataclass
class OrbitReferenceResult:
    """Time histories of the orbit reference at the recording instants ``t``.

    Attributes
    ----------
    t : ndarray (m,)
    euler : ndarray (m, 3)
        Hub attitude, roll, pitch, yaw (rad, 3-2-1): the attitude component's ``euler``.
    w : ndarray (m, 3)
    eta, eta_dot : ndarray (m, n_modes)
    T_mean : ndarray (m, n_beams)
        Beam mean temperatures (K).
    h : ndarray (m, n_wheels)
        Wheel momenta (N m s), the wheels component's ``h``.
    integ : ndarray (m, 3)
        Integral of the angle error (rad s).
    Tc : ndarray (m, 3)
        Controller torque at ``t``.
    shadow : ndarray (m,)
    H : ndarray (m, 3)
        Inertial total angular momentum ``R(q) (J w + delta^T eta' + A h)`` (N m s).
    extra : dict
        ``max_command_Nm`` (largest unsaturated command over all right-hand-side
        evaluations), ``min_torque_scale``, ``max_wheel_momentum_Nms``.
    """

    t: np.ndarray
    euler: np.ndarray
    w: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray
    T_mean: np.ndarray
    h: np.ndarray
    integ: np.ndarray
    Tc: np.ndarray
    shadow: np.ndarray
    H: np.ndarray
    extra: dict = field(default_factory=dict)


class OrbitReference(MonolithicReference):
    """The orbit scenario's six components as one ODE (see the module docstring).

    Parameters
    ----------
    params : mapping
        The scenario's parameters per component, as
        :func:`hooptruss.orbit_scenario.scenario_parameters` returns them (keys
        ``orbit``, ``thermal``, ``structure``, ``attitude``, ``controller``, ``wheels``).
        Optional: ``command`` (a :class:`~components.guidance.SlewCommand`'s), and
        ``thermal`` may be left out when ``structure.alpha_T`` is 0 (module docstring).
    rtol, atol : float
        solve_ivp tolerances (``atol`` scaled per state block, as the base class).
    sampled : bool
        The controller sampled at its ``sample_time`` with the torque held
        (default False: its continuous limit).
    """

    def __init__(self, params: Mapping[str, Mapping[str, Any]], rtol: float = 1e-10, atol: float = 1e-15,
                 sampled: bool = False) -> None:
        missing = {"orbit", "structure", "attitude", "controller", "wheels"} - set(params)
        if missing:
            raise ParameterError(f"OrbitReference: params lack the components {', '.join(sorted(missing))}")
        self.thermal_on = "thermal" in params
        super().__init__(attitude=params["attitude"], structure=params["structure"],
                         thermal=params["thermal"] if self.thermal_on else {"mode": "geometric"},
                         controller=None, rtol=rtol, atol=atol)
        if not self.thermal_on and self.alpha_T != 0.0:
            raise ParameterError(f"OrbitReference: without a thermal component structure.alpha_T must be 0 "
                                 f"(got {self.alpha_T!r}: the held temperature inputs would load the structure)")
        if self.therm["mode"] != "geometric":
            raise ParameterError("OrbitReference: thermal.mode must be 'geometric' (the orbit's sun direction)")
        if self.external_torque:
            raise ParameterError("OrbitReference: torque_model 'external_torque' has no wheel/orbit terms")
        self.orbit = Orbit("orbit", **{k: v for k, v in params["orbit"].items() if k != "q"})
        self.orbit.initialize(0.0)
        self.sun_i = self.orbit.sun_inertial()
        self.J_gg = np.asarray(self.orbit["J"], dtype=float).reshape(3, 3)
        self.gg = bool(self.orbit["gravity_gradient"])
        tube = self.therm.tube()
        self.eps, self.alpha_s, self.C = tube.eps, tube.alpha_s, tube.C
        ctrl = PDController("controller", **dict(params["controller"]))
        ctrl.initialize(0.0)
        self.gains = ctrl.gains()
        self.integral0 = np.asarray(ctrl["integral0"], dtype=float).copy()
        self.euler_cmd = np.asarray(ctrl["euler_cmd"], dtype=float)
        self.sampled = bool(sampled)
        self.sample_time = float(ctrl["sample_time"])
        self.command = None
        if "command" in params:
            from components.guidance import SlewCommand

            self.command = SlewCommand("command", **dict(params["command"]))
            self.command.initialize(0.0)
        self._held = np.zeros(3)
        wh = Wheels("wheels", **dict(params["wheels"]))
        wh.initialize(0.0)
        if wh["coulomb"] > 0.0:
            raise ParameterError(f"OrbitReference: wheels.coulomb = {wh['coulomb']!r}: Coulomb friction "
                                 f"(sign and stiction) is not smooth; the reference supports viscous only")
        self.A_w = wheel_axes(int(wh["n_wheels"]), wh["elevation_deg"])
        self.A_w_pinv = np.linalg.pinv(self.A_w)
        self.nw = self.A_w.shape[1]
        self.h0 = np.asarray(wh["h0"], dtype=float).copy()
        self.torque_max = float(wh["torque_max"])
        self.h_max = float(wh["h_max"])
        self.k_visc = float(wh["viscous"]) / float(wh["wheel_inertia"])
        self._peak = {"cmd": 0.0, "scale": 1.0}

    # ---------------------------------------------------------------- state layout
    def _base_size(self) -> int:
        return 7 + 2 * self.n + 3 * self.nb + 6

    def initial_state(self) -> np.ndarray:
        """``y(0)``: the base state, the wheels' ``h0`` and the controller's ``integral0``; with
        ``structure.eta_init = 'static'`` the modes at rest in their quasi-static deformation."""
        y = np.concatenate([super().initial_state(), self.h0, self.integral0])
        if self.struct["eta_init"] == "static":
            self._at_rest(y)
        return y

    def _at_rest(self, y: np.ndarray) -> None:
        """Put the modes of ``y`` at rest in their quasi-static state (as ``Structure.eta_init = 'static'``).

        Eq. (23) with ``eta'' = eta' = 0``: ``eta = Lambda^-1 (Phi^T P - delta w')``, and at
        that state eq. (24) reduces to the rigid spacecraft's ``J w' = T_body + T_env - w x
        (J w + A h)`` (``D = -delta^T delta w'``), which gives ``w'(0)``; the hub translation
        follows the modes. The same start as the co-simulation's structure and attitude.
        """
        n, m = self.n, self._base_size()
        q, w, _, _, x = self._split(y)
        h, integ = y[m:m + self.nw], y[m + self.nw:]
        q_hub = self.hub_attitude(q, x)[0] if self.thermal_on else q
        T_env = self.environment(0.0, q_hub)["T_env"]
        euler, _ = quat_to_euler(q_hub)
        Tcmd, _ = self.control(euler, w, integ, 0.0)
        tau, _ = distribute(Tcmd, self.A_w, self.A_w_pinv, self.torque_max)
        T_body = -(self.A_w @ (tau - self.k_visc * h))
        wd = np.linalg.solve(self.J, T_body + T_env - np.cross(w, self.J @ w + self.A_w @ h))
        eta = (self.modal_load(x, w) - self.delta @ wd) / self.omega ** 2
        y[7:7 + n] = eta
        y[7 + n:7 + 2 * n] = 0.0
        y[m - 6:m - 3] = -(self.P_t.T @ eta) / self.mass
        y[m - 3:m] = 0.0

    def _hub(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = self._base_size()
        return y[m - 6:m - 3], y[m - 3:m]

    def _atol(self) -> np.ndarray:
        # Absolute tolerances per block, ~1e-12 of each block's smallest motion in an orbit run
        # (not the paper reference's 1e-24 for its 1e-14 rad attitude: from the static start the
        # body rates and modal rates hover around zero, and an absolute tolerance far below
        # rtol times their size made every zero crossing crawl): q, w (motions >= 1e-6 rad),
        # the modes (>= 1e-6), the temperatures as the base, the hub (~1e-7 m), wheel momenta
        # (~1e-2 N m s) and the integral (~1e-5 rad s).
        m, n = self._base_size(), self.n
        a = np.empty(m + self.nw + 3)
        a[:m - 6] = super()._atol()[:m - 6]
        a[0:7] = self.atol * 1e-3
        a[7:7 + 2 * n] = self.atol * 1e-3
        a[m - 6:m] = self.atol * 1e-4
        a[m:m + self.nw] = self.atol * 1e-2
        a[m + self.nw:] = self.atol * 1e-5
        return a

    # ---------------------------------------------------------------- the environment and the control
    def environment(self, t: float, q_hub: np.ndarray) -> dict[str, Any]:
        """Orbit outputs at ``t`` for the hub attitude ``q_hub``: body sun/nadir, shadow, fluxes, ``T_gg``, ``T_env``."""
        o = self.orbit
        r = o.position(t)
        s, dist = o.sun_at(t)
        Rt = quat_to_dcm(q_hub).T
        r_b = Rt @ r
        sun_b = Rt @ s
        shadow = shadow_factor(r, s, o["shadow_model"], dist)
        q_ir, q_alb = earth_fluxes(r, s, o["earth_ir"], o["albedo"], o["S0"] * (AU / dist) ** 2)
        T_gg = gravity_gradient_torque(r_b, self.J_gg) if self.gg else np.zeros(3)
        return {"sun": sun_b, "nadir": -r_b / np.linalg.norm(r_b), "shadow": shadow, "q_ir": q_ir,
                "q_albedo": q_alb, "rho": math.asin(min(1.0, R_EARTH / float(np.linalg.norm(r)))),
                "T_gg": T_gg,
                "T_env": T_gg + o.srp_torque(sun_b, shadow, dist) if o["srp"] else T_gg}   # + SRP (components/srp.py)

    def earth(self, env: Mapping[str, Any]) -> np.ndarray:
        """Earth IR and albedo forcing rows (K/s) of the thermal's ``earth_model`` (components/thermal_env.py)."""
        if self.therm["earth_model"] == "collimated":
            return earth_forcing(self.th["frames"], env["nadir"], env["q_ir"], env["q_albedo"], self.eps,
                                 self.alpha_s, self.C)
        return diffuse_earth_forcing(self.th["frames"], env["nadir"], env["sun"], env["rho"], env["q_ir"],
                                     float(self.therm["albedo"]) * float(self.therm["S0"]), self.eps, self.alpha_s,
                                     self.C)

    def commanded(self, t: float) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``(euler_cmd, rate_cmd, torque_ff)`` at ``t``: the command's, else the controller's held angles."""
        if self.command is None:
            return self.euler_cmd, None, None
        e, r, f, _ = self.command.command(t)
        return e, r, f

    def control(self, euler: np.ndarray, w: np.ndarray, integ: np.ndarray,
                t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Continuous PID at ``t``: ``(Tc, (int e)')``; raises :class:`StepError` if the command reaches the limit."""
        g = self.gains
        cmd, rate, ff = self.commanded(t)
        e = wrap_angle(cmd - euler)
        if rate is None:
            T = g.Kp * e + g.Ki * integ - g.Kd * w
        else:
            T = g.Kp * e + g.Ki * integ - g.Kd * (w - rate) + ff
        peak = float(np.abs(T).max())
        self._peak["cmd"] = max(self._peak["cmd"], peak)
        if peak > g.torque_limit:
            raise StepError(f"OrbitReference: the PID command {peak:.3g} N m exceeds controller.torque_limit = "
                            f"{g.torque_limit!r} (saturation and anti-windup are not smooth; outside the "
                            f"reference's range)")
        return T, e

    def gravity_gradient(self, t: float, q_hub: np.ndarray) -> np.ndarray:
        """The orbit's gravity-gradient torque at ``t`` on the hub attitude ``q_hub`` (zero when off)."""
        if not self.gg:
            return np.zeros(3)
        r_b = quat_to_dcm(q_hub).T @ self.orbit.position(t)
        return gravity_gradient_torque(r_b, self.J_gg)

    def rhs(self, t: float, y: np.ndarray, Tc: np.ndarray | None = None) -> np.ndarray:
        """Right-hand side of the coupled orbit-scenario ODE (``Tc`` unused: the PID is part of it)."""
        q, w, eta, eta_dot, x = self._split(y)
        m = self._base_size()
        h = y[m:m + self.nw]
        integ = y[m + self.nw:]
        if self.thermal_on:
            q_hub, _ = self.hub_attitude(q, x)
            env = self.environment(t, q_hub)
            A, _ = lighting_forcing(self.th["frames"] @ env["sun"], self.th["aS"])
            E = self.earth(env)
            dx = tube_rhs(x, 1.0, env["shadow"] * A, self.th["b"], self.th["kc"]) + E  # eq. (18) + environment
            T_gg = env["T_env"]
        else:   # alpha_T = 0: no static correction, no thermal load; only the environmental torque is needed
            q_hub = q
            dx = np.zeros_like(x)
            T_gg = self.environment(t, q)["T_env"] if self.orbit["srp"] else self.gravity_gradient(t, q)
        F = self.modal_load(x, w)                                                      # eq. (19-21, 23)
        D = self.flexible_torque(eta, eta_dot, F, x)                                   # eq. (24)
        if self.sampled:
            Tcmd, de = self._held, np.zeros(3)
        else:
            euler, _ = quat_to_euler(q_hub)
            Tcmd, de = self.control(euler, w, integ, t)
        tau, scale = distribute(Tcmd, self.A_w, self.A_w_pinv, self.torque_max)
        if scale < 1.0 and not self.sampled:
            raise StepError(f"OrbitReference: a wheel torque reaches wheels.torque_max = {self.torque_max!r} at "
                            f"t = {t:.6g} s (outside the reference's smooth range)")
        if np.abs(h).max() >= self.h_max:
            raise StepError(f"OrbitReference: a wheel reaches wheels.h_max = {self.h_max!r} at t = {t:.6g} s "
                            f"(outside the reference's smooth range)")
        hd = tau - self.k_visc * h                                                     # wheels
        T_body = -(self.A_w @ hd)
        wd = angular_acceleration_ext(w, T_body + D + T_gg, eta_dot, self.A_w @ h, self.J, self.delta,
                                      self.J_eff_inv)                                  # eq. (24) + wheels, T_gg
        om = self.omega
        edd = F - om * om * eta - 2.0 * self.zeta * om * eta_dot - self.delta @ wd    # eq. (23)
        _, v = self._hub(y)
        vd = -(self.P_t.T @ edd) / self.mass
        return np.concatenate([quat_derivative(q, w), wd, eta_dot, edd, dx.ravel(), v, vd, hd, de])

    # ---------------------------------------------------------------- run
    def run(self, t_end: float, record_interval: float = 1.0) -> OrbitReferenceResult:  # type: ignore[override]
        """Integrate from 0 to ``t_end``, recording every ``record_interval`` s.

        Parameters
        ----------
        t_end : float
            Final time (s), a whole multiple of ``record_interval``.
        record_interval : float
            Recording (and restart) interval (s); with the sampled controller its
            sample time must be a whole multiple of it.

        Returns
        -------
        OrbitReferenceResult
        """
        n_seg = int(round(t_end / record_interval))
        if n_seg < 1 or abs(n_seg * record_interval - t_end) > 1e-9 * t_end:
            raise ParameterError(f"OrbitReference.run: t_end = {t_end} is not a multiple of record_interval = "
                                 f"{record_interval}")
        every = 0
        if self.sampled:
            every = int(round(self.sample_time / record_interval))
            if every < 1 or abs(every * record_interval - self.sample_time) > 1e-9 * self.sample_time:
                raise ParameterError(f"OrbitReference.run: controller.sample_time = {self.sample_time} is not a "
                                     f"multiple of record_interval = {record_interval}")
        y = self.initial_state()
        atol = self._atol()
        m = self._base_size()
        rec: dict[str, list] = {k: [] for k in ("t", "euler", "w", "eta", "eta_dot", "T_mean", "h", "integ", "Tc",
                                                 "shadow", "H")}
        self._peak = {"cmd": 0.0, "scale": 1.0}
        h_try = record_interval
        for k in range(n_seg + 1):
            t = k * record_interval
            q, w, eta, eta_dot, x = self._split(y)
            h, integ = y[m:m + self.nw], y[m + self.nw:]
            q_hub, _ = self.hub_attitude(q, x)
            euler, _ = quat_to_euler(q_hub)
            if self.sampled and k % every == 0:
                # the controller component's sample at t_k (components/controller.py, PDController.on_step)
                cmd, rate, ff = self.commanded(t)
                out, integ = pid_sample(euler, w, cmd, integ, self.sample_time if k > 0 else 0.0, self.gains,
                                        rate, ff)
                y[m + self.nw:] = integ
                self._held = np.asarray(out["Tc"], dtype=float)
                self._peak["cmd"] = max(self._peak["cmd"], float(np.abs(out["Tc_unsat"]).max()))
                _, scale = distribute(self._held, self.A_w, self.A_w_pinv, self.torque_max)
                self._peak["scale"] = min(self._peak["scale"], scale)
            rec["t"].append(t)
            rec["euler"].append(euler)
            rec["w"].append(w.copy())
            rec["eta"].append(eta.copy())
            rec["eta_dot"].append(eta_dot.copy())
            rec["T_mean"].append(x[0].copy())
            rec["h"].append(h.copy())
            rec["integ"].append(integ.copy())
            rec["Tc"].append(self._held.copy() if self.sampled else self.control(euler, w, integ, t)[0])
            rec["shadow"].append(self.environment(t, q_hub)["shadow"])
            rec["H"].append(quat_to_dcm(q) @ (self.J @ w + self.delta.T @ eta_dot + self.A_w @ h))
            if k == n_seg:
                break
            sol = solve_ivp(self.rhs, (t, t + record_interval), y, method="DOP853", rtol=self.rtol, atol=atol,
                            first_step=min(h_try, record_interval))
            if not sol.success:
                raise StepError(f"OrbitReference: solve_ivp failed at t = {t:.9g} s: {sol.message}")
            y = sol.y[:, -1].copy()
            y[0:4] /= np.linalg.norm(y[0:4])
            h_try = float(np.diff(sol.t).max()) if sol.t.size > 1 else record_interval
        res = OrbitReferenceResult(**{k: np.array(v) for k, v in rec.items()})
        res.extra = {"max_command_Nm": self._peak["cmd"], "min_torque_scale": self._peak["scale"],
                     "max_wheel_momentum_Nms": float(np.abs(res.h).max()),
                     "torque_limit_Nm": self.gains.torque_limit, "h_max_Nms": self.h_max}
        return res


def cosim_histories(params: Mapping[str, Mapping[str, Any]], h: float, stop_time: float,
                    record_interval: float = 1.0) -> dict[str, np.ndarray]:
    """The scenario co-simulated (in-process master) with every component at the macro step ``h``.

    Returns the recorded ``t``, ``euler`` (attitude), ``h`` (wheels) and ``T_mean``
    (thermal) every ``record_interval`` s, the quantities :class:`OrbitReference` records.
    """
    from hooptruss.orbit_scenario import scenario_system

    s = scenario_system(dict(params), macro_step=h, stop_time=stop_time, record_every=round(record_interval / h),
                        step_multiples=(1, 1))
    with s.build("inprocess") as ex:
        r = ex.run()

    def cols(base: str) -> np.ndarray:
        names = sorted((c for c in r.columns if c.startswith(base + "[")), key=lambda c: int(c[len(base) + 1:-1]))
        return np.column_stack([r.column(c) for c in names])

    return {"t": r.time, "euler": cols("attitude.euler"), "h": cols("wheels.h"), "T_mean": cols("thermal.T_mean")}


def convergence_errors(ref: OrbitReferenceResult, run: Mapping[str, np.ndarray]) -> dict[str, float]:
    """Largest errors of a co-simulation against the reference, each relative to its motion.

    ``euler``: hub Euler angles over ``max |euler - euler(0)|``; ``h``: wheel momenta over
    their peak; ``T_mean``: beam mean temperatures over their largest change.
    """
    if run["t"].shape != ref.t.shape or not np.allclose(run["t"], ref.t, rtol=0.0, atol=1e-9):
        raise ParameterError("convergence_errors: the co-simulation and the reference record different instants")
    return {"euler": float(np.abs(run["euler"] - ref.euler).max() / np.abs(ref.euler - ref.euler[0]).max()),
            "h": float(np.abs(run["h"] - ref.h).max() / np.abs(ref.h).max()),
            "T_mean": float(np.abs(run["T_mean"] - ref.T_mean).max() / np.abs(ref.T_mean - ref.T_mean[0]).max())}


def convergence_study(lead_s: float = 30.0, window_s: float = 60.0, steps: tuple[float, ...] = (0.2, 0.1, 0.05),
                      params: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """Co-simulation against the reference as the macro step halves (docs/orbit.md, section 6).

    Parameters
    ----------
    lead_s : float
        Penumbra entry this long after the start (the orbit-periodic thermal state is
        computed for that start; with ``params`` given, only reported: it must describe them).
    window_s : float
        Simulated time (s).
    steps : tuple of float
        Macro steps (s), each the half of the one before for the orders to be ``log2`` ratios.
    params : mapping, optional
        Scenario parameters (default: :func:`~hooptruss.orbit_scenario.scenario_parameters`
        with ``u0_deg = u0_before_eclipse(lead_s)``).

    Returns
    -------
    dict
        ``window_s``, ``penumbra_entry_s``, ``steps_s``, ``errors`` (per step, the keys of
        :func:`convergence_errors`), ``orders`` (``log2(err(h_k) / err(h_k+1))`` per quantity
        and pair of steps), ``reference`` (its peaks: ``max_command_Nm``, ``max_wheel_momentum_Nms``).
    """
    if params is None:
        from hooptruss.orbit_scenario import scenario_parameters

        params = scenario_parameters(u0_deg=u0_before_eclipse(lead_s))
    ref = OrbitReference(params).run(window_s)
    errs = [convergence_errors(ref, cosim_histories(params, h, window_s)) for h in steps]
    orders = [{k: math.log2(a[k] / b[k]) for k in a} for a, b in zip(errs, errs[1:])]
    return {"window_s": window_s, "penumbra_entry_s": lead_s, "steps_s": list(steps), "errors": errs,
            "orders": orders, "reference": {"max_command_Nm": ref.extra["max_command_Nm"],
                                            "max_wheel_momentum_Nms": ref.extra["max_wheel_momentum_Nms"],
                                            "shadow_min": float(ref.shadow.min())}}
