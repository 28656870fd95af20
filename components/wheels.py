"""Reaction wheels: torque limit, momentum capacity, viscous and Coulomb friction.

Model (docs/orbit.md, section "Reaction wheels")
------------------------------------------------
``n`` wheels (3 orthogonal along the body axes, or 4 in a pyramid) with unit
spin axes ``a_i``, the columns of ``A`` (3 x n). Wheel ``i`` stores the
angular momentum ``h_i`` about its axis (relative to the body, the part the
body's own rigid-body momentum does not contain); the wheels' total momentum in
body axes is ``h_w = A h``. Per wheel::

    h_i' = tau_i - f_i,   f_i = (c_v / I_w) h_i + c_c sign(h_i)

with ``tau_i`` the motor torque and ``f_i`` the bearing friction (viscous
coefficient ``c_v`` on the wheel speed ``h_i / I_w``, Coulomb ``c_c``; stiction
holds a wheel at rest while ``|tau_i| <= c_c``). Both act between wheel and
body, so the body receives ``-A h'``: the exchange is internal and the total
``R(q) (h_body + h_w)`` is conserved (tested in the coupled run).

Command: the body torque ``T_cmd`` (controller output) is distributed with the
pseudo-inverse, ``tau = -pinv(A) T_cmd`` (minimum norm for the pyramid). If a
wheel would exceed ``torque_max`` the whole vector is scaled by
``torque_scale < 1`` (the direction of the torque is kept) and
``torque_saturated`` is set. A wheel at its momentum capacity ``h_max`` gets
no further motor torque in the direction that would increase ``|h_i|`` and its
momentum is held at ``+-h_max`` (``momentum_saturated``). Saturation is
reported in the outputs, never silent.

Step: the command is held over the step; each wheel is advanced exactly on
sub-steps of at most ``max_substep`` (exponential solution for the viscous
term, the Coulomb sign fixed on a sub-step, a crossing of zero speed stops the
wheel). The outputs over a step are the **mean** rates: ``T_body = -A (h(t+h)
- h(t)) / h`` and ``h_w_dot = -T_body``, so the momentum the body receives over
the step equals what the wheels gave up, to rounding.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from .base import Component, Port, Predicate, Range, input_port, output_port, parameter, substep_count
from .errors import ParameterError

__all__ = ["Wheels", "wheel_axes", "distribute", "advance_wheel"]

#: Default per-wheel torque limit (N m): the paper's 0.03 N m.
TORQUE_MAX = 0.03


def wheel_axes(n_wheels: int, elevation_deg: float = math.degrees(math.asin(1.0 / math.sqrt(3.0)))) -> np.ndarray:
    """Unit spin axes as the columns of ``A`` (3 x n).

    Parameters
    ----------
    n_wheels : {3, 4}
        3: along the body axes (``A = I``). 4: a pyramid about ``z``, azimuths
        45, 135, 225, 315 deg, each axis ``elevation_deg`` above the x-y plane
        (default ``asin(1/sqrt 3)`` = 35.26 deg, for which ``A A^T = 4/3 I``:
        the same authority about every axis).
    elevation_deg : float
    """
    if n_wheels == 3:
        return np.eye(3)
    if n_wheels == 4:
        g = math.radians(elevation_deg)
        az = np.radians([45.0, 135.0, 225.0, 315.0])
        return np.vstack([math.cos(g) * np.cos(az), math.cos(g) * np.sin(az), np.full(4, math.sin(g))])
    raise ParameterError(f"n_wheels = {n_wheels!r}: expected 3 (orthogonal) or 4 (pyramid)")


def distribute(T_cmd: np.ndarray, A: np.ndarray, A_pinv: np.ndarray, torque_max: float) -> tuple[np.ndarray, float]:
    """Motor torques ``tau = -pinv(A) T_cmd`` scaled so that ``max |tau_i| <= torque_max``.

    Returns
    -------
    tau : ndarray (n,)
        Motor torques on the wheels (N m); the body receives ``-A tau``.
    scale : float
        The factor in (0, 1] applied to the command (1: not saturated).
    """
    tau = -(A_pinv @ np.asarray(T_cmd, dtype=float))
    peak = float(np.max(np.abs(tau))) if tau.size else 0.0
    scale = 1.0 if peak <= torque_max else torque_max / peak
    return tau * scale, scale


def advance_wheel(h0: float, tau: float, dt: float, k: float, coulomb: float) -> float:
    """Exact wheel momentum after ``dt`` of ``h' = tau - k h - coulomb sign(h)`` (sign fixed on the interval).

    ``k = c_v / I_w`` (1/s). A wheel at rest with ``|tau| <= coulomb`` stays at
    rest (stiction); a solution that crosses zero speed stops at zero.
    """
    if h0 == 0.0:
        if abs(tau) <= coulomb:
            return 0.0
        s = math.copysign(1.0, tau)
    else:
        s = math.copysign(1.0, h0)
    drive = tau - coulomb * s
    if k > 0.0:
        h_eq = drive / k
        h1 = h_eq + (h0 - h_eq) * math.exp(-k * dt)
    else:
        h1 = h0 + drive * dt
    if coulomb > 0.0 and h0 != 0.0 and h1 * s < 0.0:
        return 0.0   # the Coulomb friction stops the wheel at zero speed (it resumes on the next sub-step)
    return h1


class Wheels(Component):
    """Reaction wheel assembly: commanded body torque in, body torque and wheel momentum out.

    Ports
    -----
    parameters
        ``n_wheels`` (structural, 3 or 4), ``elevation_deg`` (pyramid),
        ``torque_max`` (N.m, > 0), ``h_max`` (N.m.s, > 0), ``wheel_inertia``
        (kg.m2, > 0), ``viscous`` (N.m.s/rad), ``coulomb`` (N.m), ``h0`` (n,
        N.m.s), ``max_substep`` (s).
    inputs
        ``T_cmd`` (3, N.m): torque wanted on the body (the controller's ``Tc``).
    outputs
        ``T_body`` (3, N.m, mean over the step), ``h`` (n, N.m.s, per wheel),
        ``h_w`` (3, N.m.s, body axes), ``h_w_dot`` (3, N.m, mean rate over the
        step, ``= -T_body``), ``torque_scale``, ``torque_saturated``,
        ``momentum_saturated`` (Booleans, during the last step).
    """

    model_name = "Wheels"
    #: the initial momentum is h0; the torques start at zero
    #: at t0 the wheels already deliver the torque of their initial command (a start in equilibrium)
    initial_dependencies = {"T_body": ("T_cmd",), "h_w_dot": ("T_cmd",), "torque_scale": ("T_cmd",)}
    model_description = ("Reaction wheels (3 orthogonal or 4 in a pyramid) with a torque limit, a momentum "
                         "capacity and viscous/Coulomb friction; saturation reported")
    default_experiment = (0.0, 100.0, 0.1)
    #: the step's profile of the wheels' action: the means over the step (T_body, h_w_dot) and
    #: h_w, the momentum at the step's end that the attitude takes with its mean rate
    #: (components/attitude_ext.py); a master holds them, never extrapolates them
    held_outputs = frozenset({"T_body", "h_w", "h_w_dot", "torque_scale"})
    structural_defaults = {"n_wheels": 3}

    def declare_ports(self) -> Iterable[Port]:
        n = int(self.structural["n_wheels"]) if self.structural["n_wheels"] in (3, 4) else 3
        pos = Range(0.0, None, lo_open=True)
        return [
            parameter("n_wheels", 3, "", "3 (along the body axes) or 4 (pyramid about z)", type="Integer",
                      structural=True, check=Predicate(lambda v: v in (3, 4), "3 or 4")),
            parameter("elevation_deg", math.degrees(math.asin(1.0 / math.sqrt(3.0))), "deg",
                      "pyramid: elevation of the wheel axes above the x-y plane", check=Range(0.0, 90.0, True, True)),
            parameter("torque_max", TORQUE_MAX, "N.m", "motor torque limit per wheel", check=pos),
            parameter("h_max", 12.0, "N.m.s", "momentum capacity per wheel", check=pos),
            parameter("wheel_inertia", 0.02, "kg.m2", "rotor inertia about its axis (for the friction speed)",
                      check=pos),
            parameter("viscous", 0.0, "N.m.s/rad", "viscous friction coefficient on the wheel speed",
                      check=Range(0.0, None)),
            parameter("coulomb", 0.0, "N.m", "Coulomb friction torque", check=Range(0.0, None)),
            parameter("h0", [0.0] * n, "N.m.s", "initial wheel momenta", size=n, check=Range()),
            parameter("max_substep", 0.1, "s", "largest friction sub-step", check=pos),
            input_port("T_cmd", "N.m", "torque wanted on the body (body axes)", size=3),
            output_port("T_body", "N.m", "torque of the wheels on the body, mean over the step", size=3),
            output_port("h", "N.m.s", "momentum of each wheel about its axis", size=n),
            output_port("h_w", "N.m.s", "total wheel momentum, body axes", size=3),
            output_port("h_w_dot", "N.m", "mean rate of h_w over the step (= -T_body)", size=3),
            output_port("torque_scale", "1", "factor applied to the command by the torque limit (1: none)",
                        start=1.0),
            output_port("torque_saturated", "", "a wheel hit its torque limit in the last step", type="Boolean",
                        start=False),
            output_port("momentum_saturated", "", "a wheel is at its momentum capacity", type="Boolean",
                        start=False),
        ]

    def on_initialize(self, t0: float) -> None:
        n = int(self.structural["n_wheels"])
        A = wheel_axes(n, self["elevation_deg"])
        h0 = np.asarray(self["h0"], dtype=float).copy()
        if np.any(np.abs(h0) > self["h_max"]):
            raise ParameterError(f"{self.instance_name}.h0 = {np.array2string(h0)}: expected |h0| <= "
                                 f"h_max = {self['h_max']!r}")
        self.state = {"A": A, "A_pinv": np.linalg.pinv(A), "h": h0}
        self["h"] = h0
        self["h_w"] = A @ h0
        self["T_body"] = np.zeros(3)
        self["h_w_dot"] = np.zeros(3)
        if np.any(self["T_cmd"]):
            # the torque the initial command gets (a loop starting in equilibrium holds one): the
            # motor torques of the step without friction, at zero wheel speed
            tau, _ = distribute(self["T_cmd"], A, self.state["A_pinv"], self["torque_max"])
            self["h_w_dot"] = A @ tau
            self["T_body"] = -(A @ tau)

    def on_step(self, t: float, h: float) -> None:
        st = self.state
        A, hw = st["A"], st["h"]
        tau, scale = distribute(self["T_cmd"], A, st["A_pinv"], self["torque_max"])
        hmax, cc = self["h_max"], self["coulomb"]
        k = self["viscous"] / self["wheel_inertia"]
        n_sub = substep_count(h, self["max_substep"], self.instance_name, "max_substep is too small")
        dt = h / n_sub
        new = hw.copy()
        msat = False
        for _ in range(n_sub):
            for i in range(new.size):
                ti = tau[i]
                if abs(new[i]) >= hmax and ti * new[i] > 0.0:
                    ti, msat = 0.0, True  # at capacity: no more torque in that direction
                hi = advance_wheel(float(new[i]), float(ti), dt, k, cc)
                if abs(hi) > hmax:
                    hi, msat = math.copysign(hmax, hi), True
                new[i] = hi
        rate = A @ ((new - hw) / h)
        st["h"] = new
        self["h"] = new
        self["h_w"] = A @ new
        self["h_w_dot"] = rate
        self["T_body"] = -rate
        self["torque_scale"] = scale
        self["torque_saturated"] = scale < 1.0
        self["momentum_saturated"] = msat or bool(np.any(np.abs(new) >= hmax))
