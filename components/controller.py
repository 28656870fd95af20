"""Attitude controllers: the paper's double-loop integral sliding mode, and an LQR-designed PID.

Both are discrete, as a flight computer runs them: they sample their inputs at
``t_k = k * sample_time`` and hold the torque (zero-order hold) until the next
sample. Inside a co-simulation step ``step(t, h)`` the controller samples at
``t`` if a sample instant falls in ``[t, t + h)`` (so a master stepping it at
``h = sample_time`` gets one update per step; at ``h > sample_time`` it still
updates once per step, with the integrals advanced by the elapsed time). The
new torque is an output as soon as the step returns: with a Gauss-Seidel
master that steps the controller before the attitude it acts over
``[t_k, t_k+1)`` (no delay); with a Jacobi master it acts one macro step later
(one-sample computational delay). The monolithic reference offers both.

Double-loop integral sliding mode (paper Section 4.2, eq. 28-36)::

    outer:  theta_e = theta_c - theta,          s_w = theta_e + K1 int(theta_e)     (28)
            w_c = R^-1 (theta_c' + K1 theta_e + rho1 s_w)                           (31)
    inner:  w_e = w_c - w,                      s_n = w_e + K2 int(w_e)             (34)
            Tc = w x (J w) + J (w_c' + K2 w_e) + rho2 sw(s_n) + k s_n              (36)

then clipped to +-torque_limit per axis (momentum wheels, 0.03 N m).
``R^-1 = E(theta)`` is the inverse Euler-rate matrix of the 3-2-1 sequence
(:func:`components.kinematics.euler_rate_inverse`), finite at every attitude.
``theta_c`` is held between samples, so ``theta_c' = 0``.

Derivative of the rate command ``w_c'`` (``derivative`` parameter):

* ``'analytic'`` (default): differentiate eq. (31) along the model,
  ``w_c' = E'(theta, theta') v + E v'`` with ``v = K1 theta_e + rho1 s_w``,
  ``theta' = R(theta) w`` from the *measured* rate (eq. 27) and
  ``v' = -(K1 + rho1) theta' + rho1 K1 theta_e``. Exact for the continuous law,
  no noise amplification, no start-up transient. At gimbal lock (``R``
  singular) it falls back to the backward difference.
* ``'backward'``: ``(w_c[k] - w_c[k-1]) / dt``, what a flight code without a
  model would do; it lags by half a sample.

Switching function ``sw`` (``switching``): ``'sign'`` as in the paper, or
``'sat'``, ``sat(s_n / phi)`` with boundary layer ``phi``. With rho2 = 3 N m
(100 x the wheel limit) the sign term alone saturates the wheels whenever
``s_n`` changes sign: the torque chatters between +-0.03 N m at the sample
rate. The boundary layer removes the chatter (see docs/attitude.md for which
reproduces the paper better).

Integrals are rectangle sums with the current error (``I_k = I_k-1 + dt e_k``,
``dt`` the time since the previous sample, 0 at the first sample). The paper's
law has no anti-windup: when the wheels saturate for long (a large initial
error) the integrals wind up and the loop oscillates with growing amplitude;
``anti_windup = True`` freezes both integrals on saturated axes (conditional
integration, an addition of ours, off by default: the Boolean parameter
``anti_windup``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .attitude import InertiaCheck, coupling_data
from .base import Choice, Component, Range, input_port, output_port, parameter
from .errors import ParameterError
from .kinematics import (GIMBAL_LOCK_COS)

__all__ = [
    "SlidingModeController",
    "PDController",
    "SMCGains",
    "SMCState",
    "smc_sample",
    "PIDGains",
    "pid_sample",
    "design_pid_lqr",
    "default_controller_inertia",
    "wrap_angle",
    "linearized_plant",
    "pid_continuous",
    "smc_linear",
    "loop_margins",
    "PID_BANDWIDTH",
]


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi] (exact for angles already in that interval)."""
    a = np.asarray(a, dtype=float)
    w = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    w = np.where(w <= -np.pi, w + 2.0 * np.pi, w)  # mod may round up to 2 pi: -pi belongs to +pi
    return np.where((a > -np.pi) & (a <= np.pi), a, w)


@functools.lru_cache(maxsize=4)
def _default_inertia(kind: str) -> tuple:
    cd = coupling_data()
    J = cd.J_eff if kind == "effective" else cd.J
    return tuple(float(v) for v in np.asarray(J).ravel())


def default_controller_inertia(kind: str = "effective") -> list[float]:
    """Inertia the controllers use by default, from the structural FEM with the default spacecraft.

    Parameters
    ----------
    kind : {'effective', 'total'}
        ``'effective'``: ``J - delta^T delta``, the ``J`` of the paper's eq. (24)
        and therefore of eq. (36) (the sliding-mode default); ``'total'``: the
        whole rigid spacecraft ``J`` (the low-frequency inertia, used for the
        PID design).

    Returns
    -------
    list of 9 floats (row-major, kg m^2)
    """
    if kind not in ("effective", "total"):
        raise ValueError(f"kind = {kind!r}: expected 'effective' or 'total'")
    return list(_default_inertia(kind))


# --------------------------------------------------------------------------- sliding mode
@dataclass(frozen=True)
class SMCGains:
    """Gains and settings of the double-loop sliding-mode law (eq. 28-36)."""

    rho1: float
    K1: np.ndarray
    rho2: float
    K2: np.ndarray
    k: np.ndarray
    J: np.ndarray
    torque_limit: float
    switching: str = "sat"
    phi: float = 1e-4
    derivative: str = "analytic"
    anti_windup: bool = False


@dataclass
class SMCState:
    """Discrete state of the sliding-mode controller between samples."""

    I1: np.ndarray          # int theta_e dt (rad s)
    I2: np.ndarray          # int w_e dt (rad)
    w_c_prev: np.ndarray    # previous rate command (for the backward difference)
    started: bool = False

    @classmethod
    def zero(cls) -> "SMCState":
        return cls(np.zeros(3), np.zeros(3), np.zeros(3), False)

    def copy(self) -> "SMCState":
        """An independent copy (arrays copied)."""
        return SMCState(self.I1.copy(), self.I2.copy(), self.w_c_prev.copy(), self.started)


# Plain Python floats in smc_sample: numpy's per-call overhead on 3-vectors was
# most of the controller's step. Element-wise operations are those of the numpy version in
# the same order (bit for bit); the 3x3 products are plain sums, which round differently
# from numpy's ``@`` (fused multiply-adds) in the last bit.
def _floats(x: Any) -> list:
    if type(x) is np.ndarray and x.dtype == float and x.ndim == 1:
        return x.tolist()
    return np.asarray(x, dtype=float).ravel().tolist()


def _wrap1(a: float) -> float:
    # wrap_angle of one float: the identity on (-pi, pi], numpy's formula elsewhere
    if -math.pi < a <= math.pi:
        return a
    return float(wrap_angle(a))


def _clip1(x: float, lo: float, hi: float) -> float:
    # np.clip of one float (a NaN stays NaN)
    return hi if x > hi else (lo if x < lo else x)


def _sign1(x: float) -> float:
    # np.sign of one float (a NaN stays NaN)
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


def smc_sample(euler: np.ndarray, w: np.ndarray, euler_cmd: np.ndarray, st: SMCState, dt: float,
               g: SMCGains) -> tuple[dict[str, np.ndarray], SMCState]:
    """One sample of the double-loop integral sliding-mode law.

    Parameters
    ----------
    euler, w, euler_cmd : ndarray (3,)
        Measured roll/pitch/yaw (rad, 3-2-1), body rate (rad/s), commanded angles (rad).
    st : SMCState
        State after the previous sample (not modified).
    dt : float
        Time since the previous sample (s); ignored at the first sample.
    g : SMCGains

    Returns
    -------
    out : dict
        ``Tc`` (saturated, N m), ``Tc_unsat``, ``w_cmd`` (rad/s), ``w_cmd_dot``
        (rad/s2), ``s_w``, ``s_n``.
    new_state : SMCState
    """
    # the three axes written out (a comprehension per vector costs more than its arithmetic)
    e0, e1, e2 = _floats(euler)
    w0, w1, w2 = _floats(w)
    c0, c1, c2 = _floats(euler_cmd)
    dt = dt if st.started else 0.0
    t0, t1, t2 = _wrap1(c0 - e0), _wrap1(c1 - e1), _wrap1(c2 - e2)            # eq. (28)
    k10, k11, k12 = g.K1.tolist()
    k20, k21, k22 = g.K2.tolist()
    kk0, kk1, kk2 = g.k.tolist()
    rho1, rho2 = g.rho1, g.rho2
    p0, p1, p2 = st.I1.tolist()
    I10, I11, I12 = p0 + dt * t0, p1 + dt * t1, p2 + dt * t2
    sw0, sw1, sw2 = t0 + k10 * I10, t1 + k11 * I11, t2 + k12 * I12
    sf, cf, sth, cth = math.sin(e0), math.cos(e0), math.sin(e1), math.cos(e1)
    # E = euler_rate_inverse(euler) = [[1, 0, -st], [0, cf, sf ct], [0, -sf, cf ct]]
    E12, E21, E22 = sf * cth, -sf, cf * cth
    v0, v1, v2 = k10 * t0 + rho1 * sw0, k11 * t1 + rho1 * sw1, k12 * t2 + rho1 * sw2   # theta_c' = 0
    wc0 = 1.0 * v0 + 0.0 * v1 + -sth * v2                                      # eq. (31)
    wc1 = 0.0 * v0 + cf * v1 + E12 * v2
    wc2 = 0.0 * v0 + E21 * v1 + E22 * v2
    we0, we1, we2 = wc0 - w0, wc1 - w1, wc2 - w2
    p0, p1, p2 = st.I2.tolist()
    I20, I21, I22 = p0 + dt * we0, p1 + dt * we1, p2 + dt * we2
    sn0, sn1, sn2 = we0 + k20 * I20, we1 + k21 * I21, we2 + k22 * I22         # eq. (34)
    use_analytic = g.derivative == "analytic" and abs(cth) >= GIMBAL_LOCK_COS
    if use_analytic:
        # theta' = R(theta) w, eq. (27): R = [[1, sf tt, cf tt], [0, cf, -sf], [0, sf/ct, cf/ct]]
        tt = math.tan(e1)
        d0 = 1.0 * w0 + sf * tt * w1 + cf * tt * w2
        d1 = 0.0 * w0 + cf * w1 + -sf * w2
        d2 = 0.0 * w0 + sf / cth * w1 + cf / cth * w2
        vd0 = -(k10 + rho1) * d0 + rho1 * k10 * t0
        vd1 = -(k11 + rho1) * d1 + rho1 * k11 * t1
        vd2 = -(k12 + rho1) * d2 + rho1 * k12 * t2
        # E' along theta' (euler_rate_inverse_dot), then w_c' = E' v + E v'
        wd0 = (0.0 * v0 + 0.0 * v1 + -cth * d1 * v2) + (1.0 * vd0 + 0.0 * vd1 + -sth * vd2)
        wd1 = ((0.0 * v0 + -sf * d0 * v1 + (cf * cth * d0 - sf * sth * d1) * v2)
               + (0.0 * vd0 + cf * vd1 + E12 * vd2))
        wd2 = ((0.0 * v0 + -cf * d0 * v1 + (-sf * cth * d0 - cf * sth * d1) * v2)
               + (0.0 * vd0 + E21 * vd1 + E22 * vd2))
    elif st.started and dt > 0:
        p0, p1, p2 = st.w_c_prev.tolist()
        wd0, wd1, wd2 = (wc0 - p0) / dt, (wc1 - p1) / dt, (wc2 - p2) / dt
    else:
        wd0 = wd1 = wd2 = 0.0
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = g.J.tolist()
    Jw0, Jw1, Jw2 = j00 * w0 + j01 * w1 + j02 * w2, j10 * w0 + j11 * w1 + j12 * w2, j20 * w0 + j21 * w1 + j22 * w2
    u0, u1, u2 = wd0 + k20 * we0, wd1 + k21 * we1, wd2 + k22 * we2
    if g.switching == "sign":
        s0, s1, s2 = _sign1(sn0), _sign1(sn1), _sign1(sn2)
    else:
        phi = g.phi
        s0, s1, s2 = _clip1(sn0 / phi, -1.0, 1.0), _clip1(sn1 / phi, -1.0, 1.0), _clip1(sn2 / phi, -1.0, 1.0)
    # eq. (36): w x (J w) + J (w_c' + K2 w_e) + rho2 sw(s_n) + k s_n
    T0 = (w1 * Jw2 - w2 * Jw1) + (j00 * u0 + j01 * u1 + j02 * u2) + rho2 * s0 + kk0 * sn0
    T1 = (w2 * Jw0 - w0 * Jw2) + (j10 * u0 + j11 * u1 + j12 * u2) + rho2 * s1 + kk1 * sn1
    T2 = (w0 * Jw1 - w1 * Jw0) + (j20 * u0 + j21 * u1 + j22 * u2) + rho2 * s2 + kk2 * sn2
    lim = g.torque_limit
    if g.anti_windup:
        # conditional integration (not in the paper): on saturated axes keep the
        # integrals of the previous sample, so a long saturation cannot wind them up
        (q10, q11, q12), (q20, q21, q22) = st.I1.tolist(), st.I2.tolist()
        if abs(T0) > lim:
            I10, I20 = q10, q20
        if abs(T1) > lim:
            I11, I21 = q11, q21
        if abs(T2) > lim:
            I12, I22 = q12, q22
    a = np.array
    out = {"Tc": a([_clip1(T0, -lim, lim), _clip1(T1, -lim, lim), _clip1(T2, -lim, lim)]),
           "Tc_unsat": a([T0, T1, T2]), "w_cmd": a([wc0, wc1, wc2]), "w_cmd_dot": a([wd0, wd1, wd2]),
           "s_w": a([sw0, sw1, sw2]), "s_n": a([sn0, sn1, sn2])}
    return out, SMCState(a([I10, I11, I12]), a([I20, I21, I22]), a([wc0, wc1, wc2]), True)


class _Sampler:
    """Sample-instant bookkeeping shared by the discrete controllers."""

    @staticmethod
    def due(t: float, h: float, next_k: int, ts: float) -> bool:
        return next_k * ts < t + h - 1e-9 * min(h, ts)

    @staticmethod
    def next_index(t: float, ts: float) -> int:
        return int(np.floor(t / ts + 1e-9)) + 1


def _measurement_ports() -> list:
    """The inputs and the torque output that both controllers share (swappable in a system)."""
    return [
        input_port("euler", "rad", "measured roll, pitch, yaw (3-2-1)", size=3),
        input_port("w", "rad/s", "measured body rate", size=3),
        input_port("euler_cmd", "rad", "commanded roll, pitch, yaw", size=3),
        output_port("Tc", "N.m", "control torque, saturated per axis", size=3),
    ]


class SlidingModeController(Component):
    """The paper's double-loop integral sliding-mode attitude controller, discrete (ZOH).

    Ports
    -----
    parameters
        ``rho1`` (1/s), ``K1`` (3, 1/s), ``rho2`` (N.m), ``K2`` (3, 1/s), ``k``
        (3, N.m.s), ``J`` (9, kg.m2, row-major; default the effective inertia
        ``J - delta^T delta`` of the default spacecraft, eq. 24), ``torque_limit``
        (N.m per axis), ``switching`` ('sat' or 'sign'), ``phi`` (boundary
        layer of ``sat``), ``sample_time`` (s), ``derivative`` ('analytic' or
        'backward', how ``w_c'`` is obtained).
    inputs
        ``euler`` (3, rad), ``w`` (3, rad/s), ``euler_cmd`` (3, rad).
    outputs
        ``Tc`` (3, N.m, saturated), ``w_cmd`` (3, rad/s), ``s_w`` (3, rad),
        ``s_n`` (3, rad/s).
    """

    model_name = "SlidingModeController"
    #: a sampled-data law: the first command comes with the first sample (a step)
    initial_dependencies: dict[str, tuple[str, ...]] = {}
    #: a sampled-data law: every output holds from one sample to the next (zero-order hold)
    held_outputs = frozenset({"Tc", "w_cmd", "s_w", "s_n"})
    model_description = ("Double-loop integral sliding-mode attitude controller (Liu et al. 2022, "
                         "eq. 28-36), discrete with zero-order hold, per-axis torque limit")
    default_experiment = (0.0, 10.0, 1e-3)

    def declare_ports(self):
        pos = Range(0.0, None, lo_open=True)
        nonneg = Range(0.0, None)
        return [
            parameter("rho1", 3.0, "1/s", "outer-loop reaching gain (paper: 3)", check=pos),
            parameter("K1", [10.0] * 3, "1/s", "outer integral gain diag (paper: 10)", size=3, check=pos),
            parameter("rho2", 3.0, "N.m", "inner switching gain (paper: 3)", check=nonneg),
            parameter("K2", [100.0] * 3, "1/s", "inner integral gain diag (paper: 100)", size=3, check=pos),
            parameter("k", [300.0] * 3, "N.m.s", "inner linear gain diag (paper: 300)", size=3, check=nonneg),
            parameter("J", default_controller_inertia("effective"), "kg.m2",
                      "inertia used by the law, row-major (default: J - delta^T delta of the default "
                      "spacecraft, the J of eq. 24)", size=9, check=InertiaCheck(rigid=False)),
            parameter("torque_limit", 0.03, "N.m", "per-axis wheel torque limit (paper: 0.03)", check=pos),
            parameter("switching", "sat", "", "'sign' (paper) or 'sat' (boundary layer phi)",
                      type="String", check=Choice(("sign", "sat"))),
            parameter("phi", 1e-4, "rad/s", "boundary-layer width of sat(s_n/phi)", check=pos),
            parameter("sample_time", 1e-3, "s", "controller sample period (zero-order hold)", check=pos),
            parameter("derivative", "analytic", "",
                      "rate-command derivative: 'analytic' (eq. 31 differentiated along eq. 27) or "
                      "'backward' (difference of samples)", type="String",
                      check=Choice(("analytic", "backward"))),
            parameter("anti_windup", False, "", "freeze both integrals on saturated axes (not in the paper)",
                      type="Boolean"),
            *_measurement_ports(),
            output_port("w_cmd", "rad/s", "rate command w_c (eq. 31)", size=3),
            output_port("s_w", "rad", "outer sliding surface (eq. 28)", size=3),
            output_port("s_n", "rad/s", "inner sliding surface (eq. 34)", size=3),
        ]

    def gains(self) -> SMCGains:
        """The current parameters as an :class:`SMCGains`."""
        return SMCGains(float(self["rho1"]), np.asarray(self["K1"], float), float(self["rho2"]),
                        np.asarray(self["K2"], float), np.asarray(self["k"], float),
                        np.asarray(self["J"], float).reshape(3, 3), float(self["torque_limit"]),
                        self["switching"], float(self["phi"]), self["derivative"],
                        bool(self["anti_windup"]))

    def on_initialize(self, t0: float) -> None:
        self.state = {"smc": SMCState.zero(), "next_k": int(np.ceil(t0 / self["sample_time"] - 1e-9)),
                      "t_last": t0}
        self._gains = self.gains()
        for name in ("Tc", "w_cmd", "s_w", "s_n"):
            self[name] = np.zeros(3)

    def on_parameter(self, name: str, value: Any) -> None:
        if self.initialized:
            self._gains = self.gains()

    def on_step(self, t: float, h: float) -> None:
        st = self.state
        ts = self["sample_time"]
        if not _Sampler.due(t, h, st["next_k"], ts):
            return
        out, st["smc"] = smc_sample(self["euler"], self["w"], self["euler_cmd"], st["smc"],
                                    t - st["t_last"], self._gains)
        st["t_last"] = t
        st["next_k"] = max(st["next_k"] + 1, _Sampler.next_index(t, ts))
        for name in ("Tc", "w_cmd", "s_w", "s_n"):
            self.put(name, out[name])  # fresh float arrays of the right shape

    def set_state(self, snapshot) -> None:
        super().set_state(snapshot)
        self._gains = self.gains()


# --------------------------------------------------------------------------- comparison PID (LQR)
@dataclass(frozen=True)
class PIDGains:
    """Per-axis PID gains (N m/rad, N m s/rad, N m/(rad s)) and the torque limit."""

    Kp: np.ndarray
    Kd: np.ndarray
    Ki: np.ndarray
    torque_limit: float


def design_pid_lqr(J: np.ndarray, bandwidth: float = 1.0, integral: bool = True) -> PIDGains:
    """Per-axis PID gains from an LQR design (python-control) on the rigid-body axis model.

    The axis model is ``J_ii theta'' = T`` with state ``[int theta, theta, theta']``.
    Bryson-style weights put the closed-loop poles near ``bandwidth``:
    ``Q = diag((bw^3)^2... )`` scaled so that an angle error ``e`` costs like a
    torque ``J_ii bw^2 e``. The flexible modes are not in the design model; the
    margins on the full linearised rigid-flexible plant are checked separately
    (:func:`loop_margins`, docs/attitude.md).

    Parameters
    ----------
    J : array (3, 3) or 9
        Inertia of the design model (its diagonal is used), kg m^2.
    bandwidth : float
        Target closed-loop bandwidth (rad/s).
    integral : bool
        Include the integral state (PID) or not (PD).

    Returns
    -------
    PIDGains
        (``torque_limit`` left at 0.03 N m.)
    """
    import control

    J = np.asarray(J, dtype=float).reshape(3, 3)
    wb = float(bandwidth)
    if not wb > 0:
        raise ParameterError(f"design_pid_lqr.bandwidth = {bandwidth!r}: expected > 0 rad/s")
    kp, kd, ki = np.zeros(3), np.zeros(3), np.zeros(3)
    for i in range(3):
        j = J[i, i]
        if integral:
            A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
            B = np.array([[0.0], [0.0], [1.0 / j]])
            Q = np.diag([wb ** 2, 1.0, 1.0 / wb ** 2]) * (j * wb ** 2) ** 2
            K, _, _ = control.lqr(A, B, Q, np.eye(1))
            ki[i], kp[i], kd[i] = K[0]
        else:
            A = np.array([[0.0, 1.0], [0.0, 0.0]])
            B = np.array([[0.0], [1.0 / j]])
            Q = np.diag([1.0, 1.0 / wb ** 2]) * (j * wb ** 2) ** 2
            K, _, _ = control.lqr(A, B, Q, np.eye(1))
            kp[i], kd[i] = K[0]
    return PIDGains(kp, kd, ki, 0.03)


def pd_lqr_closed_form(J: np.ndarray, bandwidth: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The PD gains of :func:`design_pid_lqr` (``integral=False``) in closed form.

    For ``J theta'' = T`` with ``Q = diag(q1, q2)`` and ``R = 1`` the Riccati
    solution gives ``Kp = sqrt(q1)`` and ``Kd = sqrt(q2 + 2 J sqrt(q1))``.
    Used for the component's defaults so that its FMU does not need python-control
    on the host; a test checks it against ``control.lqr``.
    """
    jd = np.diag(np.asarray(J, dtype=float).reshape(3, 3))
    wb = float(bandwidth)
    scale = (jd * wb ** 2) ** 2
    q1, q2 = scale, scale / wb ** 2
    kp = np.sqrt(q1)
    return kp, np.sqrt(q2 + 2.0 * jd * kp)


@functools.lru_cache(maxsize=4)
def _default_pid(bandwidth: float) -> tuple[tuple, tuple, tuple]:
    kp, kd = pd_lqr_closed_form(np.asarray(default_controller_inertia("total")), bandwidth)
    return tuple(kp), tuple(kd), (0.0, 0.0, 0.0)


#: Default design bandwidth of the comparison controller (rad/s). The default is a
#: PD (no integral): with the flexible modes (free-free 1.67-2.2 rad/s) near
#: 1 rad/s the LQR PID is unstable on the rigid-flexible plant above ~0.5 rad/s,
#: while the collocated PD keeps > 40 dB gain and > 40 deg phase margin
#: (docs/attitude.md).
PID_BANDWIDTH = 1.0


def pid_sample(euler: np.ndarray, w: np.ndarray, euler_cmd: np.ndarray, integ: np.ndarray, dt: float,
               g: PIDGains, rate_cmd: np.ndarray | None = None,
               torque_ff: np.ndarray | None = None) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """One sample of the PID law ``Tc = Kp e + Ki int e - Kd (w - w_c) + T_ff`` (saturated, anti-windup).

    ``e = theta_c - theta`` (wrapped). The integral is frozen on axes whose
    torque is saturated in the direction that would grow it (conditional
    integration), so a long saturation does not wind it up. ``rate_cmd``
    (``w_c``, the commanded rate) and ``torque_ff`` (a feedforward torque) track
    a moving command (:class:`components.guidance.SlewCommand`); both default to
    zero, the regulator ``Tc = Kp e + Ki int e - Kd w``, with the same
    floating-point operations.

    Returns
    -------
    out : dict
        ``Tc``, ``Tc_unsat``, ``w_cmd`` (``w_c + (Kp e + Ki int e + T_ff) / Kd``,
        the rate at which the law's torque vanishes).
    integ : ndarray (3,)
        Updated integral of the angle error (rad s).
    """
    e = wrap_angle(np.asarray(euler_cmd, float) - np.asarray(euler, float))
    w = np.asarray(w, float)
    w_err = w if rate_cmd is None else w - np.asarray(rate_cmd, float)
    ff = None if torque_ff is None or not np.any(torque_ff) else np.asarray(torque_ff, float)
    trial = integ + dt * e
    T = g.Kp * e + g.Ki * trial - g.Kd * w_err
    if ff is not None:
        T = T + ff
    windup = (np.abs(T) > g.torque_limit) & (np.sign(T) == np.sign(e))
    integ = np.where(windup, integ, trial)
    T = g.Kp * e + g.Ki * integ - g.Kd * w_err
    if ff is not None:
        T = T + ff
        w_cmd = (g.Kp * e + g.Ki * integ + ff) / g.Kd
    else:
        w_cmd = (g.Kp * e + g.Ki * integ) / g.Kd
    if rate_cmd is not None:
        w_cmd = w_cmd + np.asarray(rate_cmd, float)
    return {"Tc": np.clip(T, -g.torque_limit, g.torque_limit), "Tc_unsat": T, "w_cmd": w_cmd}, integ


class PDController(Component):
    """Comparison attitude controller: per-axis PD (PID when ``Ki > 0``), LQR-designed gains, discrete (ZOH).

    Gains default to :func:`design_pid_lqr` (PD, no integral) on the
    whole-spacecraft inertia (from the structural FEM) at
    :data:`PID_BANDWIDTH`; ``Ki > 0`` makes it a PID. Same torque limit and
    sampling as the sliding-mode controller, so the two can be swapped in a
    system file.

    Ports
    -----
    parameters
        ``Kp`` (3, N.m/rad), ``Kd`` (3, N.m.s/rad), ``Ki`` (3, N.m/(rad.s)),
        ``torque_limit`` (N.m), ``sample_time`` (s), ``integral0`` (3, rad s: the initial
        integral state; 0 by default).
    inputs
        ``euler`` (3, rad), ``w`` (3, rad/s), ``euler_cmd`` (3, rad); to track a
        moving command, ``rate_cmd`` (3, rad/s) and ``torque_ff`` (3, N.m), both
        0 by default (:class:`components.guidance.SlewCommand` gives them).
    outputs
        ``Tc`` (3, N.m), ``w_cmd`` (3, rad/s).
    """

    model_name = "PDController"
    #: a sampled-data law: the first command comes with the first sample (a step)
    initial_dependencies: dict[str, tuple[str, ...]] = {}
    #: a sampled-data law: every output holds from one sample to the next (zero-order hold)
    held_outputs = frozenset({"Tc", "w_cmd"})
    model_description = ("Comparison PD attitude controller (PID with Ki > 0), gains from an LQR design, "
                         "discrete with zero-order hold, per-axis torque limit")
    default_experiment = (0.0, 10.0, 1e-3)

    def declare_ports(self):
        kp, kd, ki = _default_pid(PID_BANDWIDTH)
        pos = Range(0.0, None, lo_open=True)
        return [
            parameter("Kp", list(kp), "N.m/rad", "proportional gain per axis", size=3, check=pos),
            parameter("Kd", list(kd), "N.m.s/rad", "rate gain per axis", size=3, check=pos),
            parameter("Ki", list(ki), "N.m/(rad.s)", "integral gain per axis (default 0: PD)", size=3,
                      check=Range(0.0, None)),
            parameter("torque_limit", 0.03, "N.m", "per-axis wheel torque limit", check=pos),
            parameter("sample_time", 1e-3, "s", "controller sample period (zero-order hold)", check=pos),
            parameter("integral0", [0.0] * 3, "rad.s", "initial integral of the angle error; the initial Tc is "
                      "then the law at rest, Ki integral0 (a loop starting in equilibrium with a constant "
                      "disturbance torque)", size=3, check=Range()),
            *_measurement_ports(),
            input_port("rate_cmd", "rad/s", "commanded body rate (rate feedback on w - rate_cmd; 0: a regulator)",
                       size=3),
            input_port("torque_ff", "N.m", "feedforward torque added to the law before the limit (0: none)",
                       size=3),
            output_port("w_cmd", "rad/s", "rate the loop drives towards", size=3),
        ]

    def gains(self) -> PIDGains:
        """The current parameters as a :class:`PIDGains`."""
        return PIDGains(np.asarray(self["Kp"], float), np.asarray(self["Kd"], float),
                        np.asarray(self["Ki"], float), float(self["torque_limit"]))

    def on_initialize(self, t0: float) -> None:
        integ0 = np.asarray(self["integral0"], dtype=float).copy()
        self.state = {"integ": integ0, "next_k": int(np.ceil(t0 / self["sample_time"] - 1e-9)),
                      "t_last": t0, "started": False}
        lim = float(self["torque_limit"])
        self["Tc"] = np.clip(np.asarray(self["Ki"], float) * integ0, -lim, lim) if integ0.any() else np.zeros(3)
        self["w_cmd"] = np.zeros(3)

    def on_step(self, t: float, h: float) -> None:
        st = self.state
        ts = self["sample_time"]
        if not _Sampler.due(t, h, st["next_k"], ts):
            return
        dt = (t - st["t_last"]) if st["started"] else 0.0
        rc, ff = self["rate_cmd"], self["torque_ff"]
        out, st["integ"] = pid_sample(self["euler"], self["w"], self["euler_cmd"], st["integ"], dt,
                                      self.gains(), rc if np.any(rc) else None, ff if np.any(ff) else None)
        st["t_last"], st["started"] = t, True
        st["next_k"] = max(st["next_k"] + 1, _Sampler.next_index(t, ts))
        self["Tc"] = out["Tc"]
        self["w_cmd"] = out["w_cmd"]


# --------------------------------------------------------------------------- linear analysis
def linearized_plant(J: np.ndarray, delta: np.ndarray, omega: np.ndarray, zeta: float = 0.0):
    """Linearised rigid-flexible plant about rest (eq. 22-23, 27 at theta = w = 0).

    State ``[theta (3), w (3), eta (n), eta' (n)]``, input the torque (3),
    outputs ``[theta, w]`` (6). Thermal forcing is a disturbance and is left out.

    Returns
    -------
    control.StateSpace
    """
    import control

    J = np.asarray(J, float).reshape(3, 3)
    delta = np.asarray(delta, float).reshape(-1, 3)
    omega = np.asarray(omega, float)
    n = omega.size
    Ji = np.linalg.inv(J - delta.T @ delta)
    Lam = np.diag(omega**2)
    C2 = np.diag(2.0 * zeta * omega)
    A = np.zeros((6 + 2 * n, 6 + 2 * n))
    A[0:3, 3:6] = np.eye(3)                                   # theta' = w
    A[3:6, 6:6 + n] = Ji @ delta.T @ Lam                      # w' = Jeff^-1 (T + delta^T (Lam eta + C eta'))
    A[3:6, 6 + n:] = Ji @ delta.T @ C2
    A[6:6 + n, 6 + n:] = np.eye(n)
    A[6 + n:, 6:6 + n] = -Lam - delta @ A[3:6, 6:6 + n]       # eta'' = -Lam eta - C eta' - delta w'
    A[6 + n:, 6 + n:] = -C2 - delta @ A[3:6, 6 + n:]
    B = np.zeros((6 + 2 * n, 3))
    B[3:6] = Ji
    B[6 + n:] = -delta @ Ji
    C = np.zeros((6, 6 + 2 * n))
    C[0:6, 0:6] = np.eye(6)
    return control.ss(A, B, C, np.zeros((6, 3)))


def pid_continuous(g: PIDGains):
    """The PID of :func:`pid_sample` (no saturation) as a continuous system ``[theta, w] -> Tc``.

    ``Tc = -(Kp + Ki / s) theta - Kd w`` with ``theta_c = 0``; no integrator
    states when ``Ki = 0`` (a PD).
    """
    import control

    D = np.hstack([-np.diag(g.Kp), -np.diag(g.Kd)])
    if not np.any(g.Ki):
        return control.ss(np.zeros((0, 0)), np.zeros((0, 6)), np.zeros((3, 0)), D)
    return control.ss(np.zeros((3, 3)), np.hstack([-np.eye(3), np.zeros((3, 3))]), np.diag(g.Ki), D)


def loop_margins(plant, ctrl, axis: int, delay: float = 0.0, n_freq: int = 20000,
                 w_range: tuple[float, float] = (1e-3, 1e4)) -> dict[str, float]:
    """Loop-at-a-time stability margins at one torque channel, the other two loops closed.

    The loop is ``L = -K(s) P(s)`` (negative feedback), broken at the plant's
    torque input ``axis``; the sampled controller's zero-order hold and
    computation are represented by a pure delay ``delay`` (typically half a
    sample, or 1.5 samples with a one-sample computational delay) as a
    3rd-order Pade approximation on every channel. Margins are computed by
    python-control (:func:`control.stability_margins`) on a frequency-response
    grid (robust with the lightly damped flexible modes).

    Parameters
    ----------
    plant : control.StateSpace
        Continuous plant ``Tc -> [theta, w]`` (:func:`linearized_plant`).
    ctrl : control.StateSpace
        Continuous controller ``[theta, w] -> Tc`` (:func:`pid_continuous`).
    axis : int
        0, 1, 2 for roll, pitch, yaw.
    delay : float
        Loop delay (s).
    n_freq : int
        Frequency grid points (log spaced over ``w_range``, rad/s).

    Returns
    -------
    dict
        ``gain_margin`` (ratio; inf if the phase never crosses -180 deg),
        ``gain_margin_dB``, ``phase_margin_deg``, ``stability_margin``
        (min |1 + L|), ``w_gain_crossover``, ``w_phase_crossover`` (rad/s),
        ``closed_loop_stable`` (all poles of the full MIMO loop in the open
        left half plane, max real part below -1e-9), ``max_real_pole``.
    """
    import control

    P = plant
    if delay > 0:
        num, den = control.pade(delay, 3)
        d1 = control.ss(control.tf(num, den))
        Dl = control.append(d1, d1, d1)
        P = plant * Dl
    L = -(ctrl * P)
    F = np.diag([0.0 if j == axis else 1.0 for j in range(3)])
    Li = control.feedback(L, F, sign=-1)[axis, axis]
    w = np.logspace(np.log10(w_range[0]), np.log10(w_range[1]), n_freq)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(control.frd(Li, w))
    cl = control.feedback(L, np.eye(3), sign=-1)
    pr = float(np.max(cl.poles().real))
    return {"gain_margin": float(gm),
            "gain_margin_dB": float(20 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else float("inf"),
            "phase_margin_deg": float(pm), "stability_margin": float(sm),
            "w_gain_crossover": float(wgc), "w_phase_crossover": float(wpc),
            "closed_loop_stable": pr < -1e-9, "max_real_pole": pr}


def smc_linear(g: SMCGains):
    """The sliding-mode law linearised at rest inside its boundary layer, ``[theta, w] -> Tc``.

    With ``switching = 'sat'`` and ``|s_n| < phi`` the law of eq. (28)-(36) is
    linear: ``rho2 sat(s_n/phi) + k s_n = (rho2/phi + k) s_n``; at
    ``theta = w = 0`` ``E = I`` and the gyroscopic term is second order. The
    analytic ``w_c'`` is used. States ``[int theta_e, int w_e]``. (With
    ``'sign'`` there is no linearisation: the relay's describing-function gain
    is unbounded at small ``s_n``, i.e. a limit cycle at the sample rate.)
    """
    import control

    K1, K2, r1 = g.K1, g.K2, g.rho1
    kk = (g.rho2 / g.phi if g.switching == "sat" else 0.0) + g.k
    J = g.J
    I3 = np.eye(3)
    A = np.zeros((6, 6))
    A[3:6, 0:3] = np.diag(r1 * K1)                          # I2' = w_e, w_e = w_c - w
    B = np.zeros((6, 6))
    B[0:3, 0:3] = -I3                                       # I1' = theta_e = -theta
    B[3:6, 0:3] = -np.diag(K1 + r1)
    B[3:6, 3:6] = -I3
    # w_c = -(K1 + rho1) theta + rho1 K1 I1; w_c' = -(K1 + rho1) w - rho1 K1 theta
    C = np.hstack([J @ np.diag(K2 * r1 * K1) + np.diag(kk * r1 * K1), np.diag(kk * K2)])
    D = np.hstack([J @ (-np.diag(r1 * K1) - np.diag(K2 * (K1 + r1))) - np.diag(kk * (K1 + r1)),
                   J @ (-np.diag(K1 + r1) - np.diag(K2)) - np.diag(kk)])
    return control.ss(A, B, C, D)
