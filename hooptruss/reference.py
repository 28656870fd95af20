"""Monolithic reference: thermal + modal structure + attitude + controller as one ODE.

The ground truth for co-simulation error (docs/cosim.md). The continuous part is
one state vector

    y = [q (4), w (3), eta (n), eta' (n), Tbar, T_y, T_z (3 x n_beams)]

with, at every instant (no held inputs, no coupling delay):

* thermal (eq. 17-18): the thermal component's reduced tube equations,
  :func:`components.thermal.tube_rhs`, with its lighting (paper classes, or the
  sun direction ``R(q)^T s_inertial`` in geometric mode);
* structure (eq. 19-23): modal load ``Phi^T P`` = thermal force
  (:meth:`ModalModel.modal_thermal_force`) plus, when the structure's
  ``centrifugal`` parameter is on (its default), the centrifugal load of the
  hub rate (:meth:`ModalModel.modal_centrifugal_force`), flexible torque
  ``D = -delta^T (Phi^T P - Lambda eta - 2 zeta Lambda^1/2 eta')`` (eq. 24) and
  ``eta'' = Phi^T P - Lambda eta - 2 zeta Lambda^1/2 eta' - delta w'``;
* attitude (eq. 24): :func:`components.attitude.angular_acceleration` and the
  quaternion kinematics.

The controller is discrete, exactly as in the co-simulation: at
``t_k = k * sample_time`` the state is sampled (``euler`` from ``q``, ``w``),
:func:`components.controller.smc_sample` (or :func:`pid_sample`) computes the
torque, which is held until ``t_k+1`` (``delay_samples = 0``, what a
Gauss-Seidel master stepping the controller first produces) or applied one
sample later (``delay_samples = 1``, a Jacobi master at ``h = sample_time``).
Between samples the ODE is integrated with :func:`scipy.integrate.solve_ivp`
(DOP853, ``rtol = 1e-12`` by default), restarted at every sample so the torque
discontinuities fall on step boundaries. The quaternion is renormalised at
every restart (its norm drifts by ~1e-14 per segment).

Every physics function is the one the components call, and the data (modes,
coupling, lighting, gains) is taken from component instances built with the
same parameters as a co-simulation would use.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from scipy.integrate import solve_ivp

from components.attitude import Attitude, angular_acceleration, body_momentum, effective_inertia
from components.controller import PDController, SlidingModeController, SMCState, pid_sample, smc_sample
from components.errors import ParameterError, StepError
from components.kinematics import (quat_derivative, quat_from_rotation_vector, quat_multiply, quat_to_dcm,
                                   quat_to_euler)
from components.structure.component import StructureModal
from components.thermal import Thermal, flux_factor_scalar, lighting_forcing, tube_rhs

__all__ = ["ReferenceResult", "MonolithicReference", "run_reference"]


@dataclass
class ReferenceResult:
    """Time histories of the monolithic reference, at the recording instants.

    Attributes
    ----------
    t : ndarray (m,)
    q : ndarray (m, 4)
    euler : ndarray (m, 3)
        Roll, pitch, yaw (rad, 3-2-1).
    w : ndarray (m, 3)
    w_dot : ndarray (m, 3)
        From eq. (24) with the torque that acts just after ``t``.
    eta, eta_dot : ndarray (m, n_modes)
    D : ndarray (m, 3)
    H : ndarray (m, 3)
        Inertial total angular momentum ``R(q) (J w + delta^T eta')`` (N m s).
    Tc : ndarray (m, 3)
        Torque acting over ``[t, t + sample)`` (saturated).
    Tc_unsat, w_cmd, s_w, s_n : ndarray (m, 3)
        Controller internals at the sample (zeros without a controller).
    T_mean : ndarray (m,)
        Mean over the beams of the mean temperature (K), for orientation.
    x_hub : ndarray (m, 3)
        Hub translation from the integrated recoil (m), without the residual's share.
    p : ndarray (m, 3)
        Linear momentum of hub and modes ``m v + P_t^T eta'`` (N s), from the
        integrated hub velocity ``v`` (zero-force free flight conserves it).
    theta_res : ndarray (m, 3)
        Hub rotation of the static correction (rad), included in ``q`` and ``euler``.
    extra : dict
        ``J``, ``delta``, ``omega``, ``P_t``, ``mass`` used.
    nodes : dict
        ``{node: (u (m, 3) in m, rot (m, 3) in rad)}``: translations and rotations of the
        truss nodes asked for by :meth:`MonolithicReference.run`'s ``nodes`` (1-based,
        the paper's numbering), ``Phi eta (+ R P)`` as the structure's ``u_nodes`` and
        ``rot_nodes``; empty unless asked for.
    """

    t: np.ndarray
    q: np.ndarray
    euler: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray
    D: np.ndarray
    H: np.ndarray
    Tc: np.ndarray
    Tc_unsat: np.ndarray
    w_cmd: np.ndarray
    s_w: np.ndarray
    s_n: np.ndarray
    T_mean: np.ndarray
    x_hub: np.ndarray
    p: np.ndarray
    theta_res: np.ndarray
    extra: dict = field(default_factory=dict)
    nodes: dict = field(default_factory=dict)

    def momentum_drift(self) -> tuple[float, float]:
        """``max |H(t) - H(0)|`` (N m s) and that relative to the momentum scale.

        The scale is ``max(|H(0)|, max_t |J w|, max_t |delta^T eta'|)``: with the
        paper's rest initial condition ``H(0) = 0`` and the relative drift is
        measured against the momentum the hub and the antenna exchange.
        """
        dH = np.abs(self.H - self.H[0]).max()
        J, delta = self.extra["J"], self.extra["delta"]
        scale = max(np.linalg.norm(self.H[0]),
                    np.linalg.norm(self.w @ J.T, axis=1).max(),
                    np.linalg.norm(self.eta_dot @ delta, axis=1).max(), 1e-300)
        return float(dH), float(dH / scale)

    def linear_momentum_drift(self) -> tuple[float, float]:
        """``max |p(t) - p(0)|`` (N s) and that relative to ``max_t |P_t^T eta'|`` (the modes' share)."""
        dp = np.abs(self.p - self.p[0]).max()
        P_t = self.extra["P_t"]
        scale = max(np.linalg.norm(self.p[0]), np.linalg.norm(self.eta_dot @ P_t, axis=1).max(), 1e-300)
        return float(dp), float(dp / scale)


class MonolithicReference:
    """The coupled model of the four components as one ODE (see module docstring).

    Parameters
    ----------
    attitude, structure, thermal : mapping, optional
        Parameters of :class:`Attitude`, :class:`StructureModal`,
        :class:`Thermal` (as a system file would give them). The spacecraft
        and truss parameters shared by the attitude and the structure must agree.
    controller : {'smc', 'pid', None}
        Sliding mode, the comparison PID, or no control (``Tc = 0``).
    controller_params : mapping, optional
        Parameters of the controller component.
    delay_samples : {0, 1}
        Computational delay of the controller (see module docstring).
    rtol, atol : float
        solve_ivp tolerances (``atol`` is scaled per state block).
    """

    def __init__(self, attitude: Mapping[str, Any] | None = None,
                 structure: Mapping[str, Any] | None = None,
                 thermal: Mapping[str, Any] | None = None,
                 controller: str | None = "smc",
                 controller_params: Mapping[str, Any] | None = None,
                 delay_samples: int = 0, rtol: float = 1e-12, atol: float = 1e-15) -> None:
        self.att = Attitude("attitude", **dict(attitude or {}))
        self.att.initialize(0.0)
        n_modes = self.att.structural["n_modes"]
        n_bays = self.att.structural["n_bays"]
        spar = {"n_modes": n_modes, "n_bays": n_bays}
        for k in ("hub_mass", "hub_inertia", "boom_length", "bay_width", "height", "r_outer",
                  "r_inner", "E", "nu", "rho", "elements_per_beam", "recoil", "torque_model"):
            spar[k] = self.att[k]
        spar.update(dict(structure or {}))
        self.struct = StructureModal("structure", **spar)
        self.struct.initialize(0.0)
        tpar = {"n_bays": n_bays, "bay_width": spar["bay_width"], "height": spar["height"]}
        tpar.update(dict(thermal or {}))
        self.therm = Thermal("thermal", **tpar)
        self.therm.initialize(0.0)
        for k in ("bay_width", "height", "r_outer", "r_inner"):
            if not np.isclose(float(self.therm[k]), float(self.struct[k]), rtol=1e-12, atol=0):
                raise ParameterError(f"MonolithicReference: thermal.{k} = {self.therm[k]!r} but structure.{k} = "
                                     f"{self.struct[k]!r}; the two must describe the same truss")
        mm = self.struct.modes  # the coordinates the structure integrates (recoil, correction)
        st = self.att.state
        self.J, self.delta = st["J"], st["delta"]
        if self.att["coupling"] == "flexible" and not (
                np.allclose(self.J, mm.J, rtol=1e-12, atol=0)
                and np.allclose(self.delta, mm.delta, rtol=1e-12, atol=1e-14 * np.abs(mm.delta).max())):
            raise ParameterError("MonolithicReference: the attitude and structure parameters describe "
                                 "different spacecraft (J or delta differ: hub, truss or recoil)")
        if self.att["torque_model"] != self.struct["torque_model"]:
            raise ParameterError("MonolithicReference: attitude.torque_model and structure.torque_model differ")
        self.external_torque = self.struct["torque_model"] == "external_torque"
        self.J_eff_inv = np.linalg.inv(effective_inertia(self.J, self.delta))
        self.mm = mm
        self.omega = np.asarray(mm.omega, dtype=float)
        self.zeta = float(self.struct["zeta"])
        self.alpha_T = float(self.struct["alpha_T"])
        self.T_ref = float(self.struct["T_ref"])
        self.n = n_modes
        self.nb = 4 * n_bays
        self._Q = np.hstack([mm.Q_mean, mm.Q_y, mm.Q_z])
        self._Tref_vec = np.concatenate([np.full(self.nb, self.T_ref), np.zeros(2 * self.nb)])
        # the structure's optional centrifugal modal load of the hub rate (quadratic term of eq. 23)
        self.centrifugal = bool(self.struct["centrifugal"]) if "centrifugal" in self.struct.ports else False
        self._Qc = np.asarray(mm.Q_centrifugal).reshape(self.n, 9) if self.centrifugal else None
        self.P_t = np.asarray(mm.P_t, dtype=float)
        self.mass = float(mm.mass)
        ts = self.therm.state
        self.th = ts
        self.sun = st["sun"]
        if controller not in ("smc", "pid", None):
            raise ParameterError(f"MonolithicReference.controller = {controller!r}: expected 'smc', 'pid' or None")
        self.controller = controller
        cp = dict(controller_params or {})
        if controller == "smc":
            self.ctrl = SlidingModeController("controller", **cp)
        elif controller == "pid":
            self.ctrl = PDController("controller", **cp)
        else:
            self.ctrl = None
        if self.ctrl is not None:
            self.ctrl.initialize(0.0)
            self.gains = self.ctrl.gains()  # anti-windup and the rest: controller_params
        if delay_samples not in (0, 1):
            raise ParameterError(f"MonolithicReference.delay_samples = {delay_samples!r}: expected 0 or 1")
        self.delay = delay_samples
        self.rtol, self.atol = rtol, atol
        self.t_exit = float(self.therm["t_eclipse_exit"])
        self.pen = float(self.therm["penumbra_s"])

    # ---------------------------------------------------------------- state layout
    def _split(self, y: np.ndarray):
        n = self.n
        q = y[0:4]
        w = y[4:7]
        eta = y[7:7 + n]
        eta_dot = y[7 + n:7 + 2 * n]
        x = y[7 + 2 * n:7 + 2 * n + 3 * self.nb].reshape(3, self.nb)
        return q, w, eta, eta_dot, x

    def _hub(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # hub translation and velocity of the recoil (the last six states)
        return y[-6:-3], y[-3:]

    def initial_state(self) -> np.ndarray:
        """``y(0)`` from the components' initial values (hub translation from the initial modes)."""
        eta, eta_dot = self.struct.state["eta"], self.struct.state["eta_dot"]
        x0 = -(self.P_t.T @ eta) / self.mass
        v0 = -(self.P_t.T @ eta_dot) / self.mass
        return np.concatenate([self.att.state["q"], self.att.state["w"], eta, eta_dot,
                               self.th["x"].ravel(), x0, v0])

    def residual_rotation(self, x: np.ndarray) -> np.ndarray:
        """Hub rotation of the static correction for the temperatures ``x`` (rad); zero for a rigid antenna."""
        if self.att["coupling"] != "flexible":
            return np.zeros(3)
        return self.mm.residual_offsets(x[0], x[1], x[2], self.T_ref, self.alpha_T)[0]

    def hub_attitude(self, q: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The hub's quaternion (integrated ``q`` turned by the static correction) and that rotation."""
        th = self.residual_rotation(x)
        return (quat_multiply(q, quat_from_rotation_vector(th)) if th.any() else q), th

    def _thermal_force(self, x: np.ndarray) -> np.ndarray:
        # = ModalModel.modal_thermal_force(x[0], x[1], x[2], T_ref, alpha_T) (tests/test_reference_consistency.py),
        # with the three projections stacked into one matrix product for speed
        return self.alpha_T * (self._Q @ (x.ravel() - self._Tref_vec))

    def modal_load(self, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``Phi^T P``: thermal (eq. 19-21) plus, if the structure has it on, centrifugal."""
        F = self._thermal_force(x)
        if self.centrifugal:
            F = F + self._Qc @ np.outer(w, w).ravel()
        return F

    def _lighting(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.th["paper"]:
            return self.th["A"], self.th["gabs"]
        s_body = quat_to_dcm(q).T @ self.sun
        g = self.th["frames"] @ s_body
        return lighting_forcing(g, self.th["aS"])

    def flexible_torque(self, eta: np.ndarray, eta_dot: np.ndarray, F: np.ndarray,
                        x: np.ndarray | None = None) -> np.ndarray:
        """``D = -delta^T (Phi^T P - Lambda eta - 2 zeta Lambda^1/2 eta')`` (eq. 24).

        With ``torque_model = 'external_torque'``: ``D = -delta^T Phi^T P`` (thermal part
        only, no restoring term; needs the temperatures ``x``).
        """
        if self.external_torque:
            return -self.delta.T @ self._thermal_force(x)
        w = self.omega
        return -self.delta.T @ (F - w * w * eta - 2.0 * self.zeta * w * eta_dot)

    def _gyro(self, eta_dot: np.ndarray) -> np.ndarray:
        return np.zeros_like(eta_dot) if self.external_torque else eta_dot

    def rhs(self, t: float, y: np.ndarray, Tc: np.ndarray) -> np.ndarray:
        """Right-hand side of the coupled ODE with the control torque ``Tc`` held."""
        q, w, eta, eta_dot, x = self._split(y)
        A, _ = self._lighting(q)
        f = flux_factor_scalar(t, self.t_exit, self.pen)
        dx = tube_rhs(x, f, A, self.th["b"], self.th["kc"])                       # eq. (17-18)
        F = self.modal_load(x, w)                                              # Phi^T P, eq. (19-21, 23)
        D = self.flexible_torque(eta, eta_dot, F, x)                           # eq. (24)
        wd = angular_acceleration(w, Tc, D, self._gyro(eta_dot), self.J, self.delta, self.J_eff_inv)
        om = self.omega
        edd = F - om * om * eta - 2.0 * self.zeta * om * eta_dot - self.delta @ wd   # eq. (23)
        _, v = self._hub(y)
        vd = -(self.P_t.T @ edd) / self.mass                                   # m x'' + P_t^T eta'' = 0
        return np.concatenate([quat_derivative(q, w), wd, eta_dot, edd, dx.ravel(), v, vd])

    def _atol(self) -> np.ndarray:
        # Absolute tolerances per block. The attitude under thermal load is tiny
        # (~1e-14 rad with Table 4 data), so q and w need absolute tolerances far
        # below their size: atol * 1e-9 (1e-24 by default); modal states ~1e-6:
        # atol * 1e-5; temperatures ~300 K: atol * 1e6 (1e-9 K).
        n = self.n
        a = np.empty(7 + 2 * n + 3 * self.nb + 6)
        a[0:7] = self.atol * 1e-9
        a[7:7 + 2 * n] = self.atol * 1e-5
        a[7 + 2 * n:-6] = self.atol * 1e6
        a[-6:] = self.atol * 1e-7   # hub recoil ~1e-7 m
        return a

    # ---------------------------------------------------------------- run
    def run(self, t_end: float, record_every: int = 1, t_segment: float | None = None,
            nodes: tuple[int, ...] = ()) -> ReferenceResult:
        """Integrate from 0 to ``t_end``.

        Parameters
        ----------
        t_end : float
            Final time (s).
        record_every : int
            Record every this many controller samples (1: every sample).
        t_segment : float, optional
            Recording interval without a controller (default ``t_end / 1000``).
        nodes : tuple of int
            Truss nodes (1-based) whose translations and rotations are recorded
            (:attr:`ReferenceResult.nodes`); recording them changes nothing else.

        Returns
        -------
        ReferenceResult
        """
        if self.ctrl is not None:
            ts = float(self.ctrl["sample_time"])
        else:
            ts = float(t_segment if t_segment is not None else t_end / 1000.0)
        n_seg = int(round(t_end / ts))
        if n_seg < 1 or abs(n_seg * ts - t_end) > 1e-9 * t_end:
            raise ParameterError(f"MonolithicReference.run: t_end = {t_end} is not a multiple of the "
                                 f"sample/record interval {ts}")
        y = self.initial_state()
        atol = self._atol()
        rec: dict[str, list] = {k: [] for k in ("t", "q", "euler", "w", "w_dot", "eta", "eta_dot", "D",
                                                 "H", "Tc", "Tc_unsat", "w_cmd", "s_w", "s_n", "T_mean",
                                                 "x_hub", "p", "theta_res")}
        h_try = ts           # first step of the next segment: the largest step of the previous one
        node_rec: dict[int, tuple[list, list]] = {int(n): ([], []) for n in nodes}
        smc_state = SMCState.zero()
        integ = np.zeros(3)
        pending = np.zeros(3)
        zero = np.zeros(3)
        for k in range(n_seg + 1):
            t = k * ts
            q, w, eta, eta_dot, x = self._split(y)
            out = {"Tc": zero, "Tc_unsat": zero, "w_cmd": zero, "s_w": zero, "s_n": zero}
            q_hub, theta_res = self.hub_attitude(q, x)
            euler, _ = quat_to_euler(q_hub)
            if self.ctrl is not None:
                cmd = np.zeros(3)
                if self.controller == "smc":
                    out, smc_state = smc_sample(euler, w, cmd, smc_state, ts, self.gains)
                else:
                    out, integ = pid_sample(euler, w, cmd, integ, ts if k > 0 else 0.0, self.gains)
                out = dict(out)
                if self.delay:
                    out["Tc"], pending = pending, out["Tc"]
            Tc = np.asarray(out["Tc"], dtype=float)
            if k % record_every == 0 or k == n_seg:
                F = self.modal_load(x, w)
                D = self.flexible_torque(eta, eta_dot, F, x)
                xh, v = self._hub(y)
                rec["t"].append(t)
                rec["q"].append(q_hub.copy())
                rec["euler"].append(euler)
                rec["w"].append(w.copy())
                rec["w_dot"].append(angular_acceleration(w, Tc, D, self._gyro(eta_dot), self.J, self.delta,
                                                         self.J_eff_inv))
                rec["x_hub"].append(xh.copy())
                rec["p"].append(self.mass * v + self.P_t.T @ eta_dot)
                rec["theta_res"].append(theta_res)
                rec["eta"].append(eta.copy())
                rec["eta_dot"].append(eta_dot.copy())
                rec["D"].append(D)
                rec["H"].append(quat_to_dcm(q) @ body_momentum(w, eta_dot, self.J, self.delta))
                for key in ("Tc", "Tc_unsat", "w_cmd", "s_w", "s_n"):
                    rec[key].append(np.asarray(out.get(key, zero), dtype=float).copy())
                rec["T_mean"].append(float(x[0].mean()))
                if node_rec:
                    u, r = self.mm.node_displacements(eta, x[0], x[1], x[2], self.T_ref, self.alpha_T)
                    for n, (un, rn) in node_rec.items():
                        un.append(u[n - 1].copy())
                        rn.append(r[n - 1].copy())
            if k == n_seg:
                break
            sol = solve_ivp(self.rhs, (t, t + ts), y, method="DOP853", rtol=self.rtol, atol=atol,
                            args=(Tc,), first_step=min(h_try, (t + ts) - t))
            if not sol.success:
                raise StepError(f"MonolithicReference: solve_ivp failed at t = {t:.9g} s: {sol.message}")
            y = sol.y[:, -1].copy()
            y[0:4] /= np.linalg.norm(y[0:4])
            h_try = float(np.diff(sol.t).max()) if sol.t.size > 1 else ts
        res = ReferenceResult(**{k: np.array(v) for k, v in rec.items()})
        res.extra = {"J": self.J, "delta": self.delta, "omega": self.omega, "P_t": self.P_t, "mass": self.mass}
        res.nodes = {n: (np.array(un), np.array(rn)) for n, (un, rn) in node_rec.items()}
        return res


def run_reference(t_end: float, controller: str | None = "smc", **kw: Any) -> ReferenceResult:
    """Build a :class:`MonolithicReference` from keyword groups and run it.

    Parameters
    ----------
    t_end : float
        Final time (s).
    controller : {'smc', 'pid', None}
    **kw
        ``attitude``, ``structure``, ``thermal``, ``controller_params``,
        ``delay_samples``, ``rtol``, ``atol`` (constructor) and
        ``record_every``, ``t_segment``, ``nodes`` (:meth:`MonolithicReference.run`).
    """
    run_kw = {k: kw.pop(k) for k in ("record_every", "t_segment", "nodes") if k in kw}
    return MonolithicReference(controller=controller, **kw).run(t_end, **run_kw)
