"""Attitude guidance: a rest-to-rest slew command with a cycloidal profile.

The commanded Euler angles move from ``euler_start`` to ``euler_end`` along

    theta_c(t) = theta_0 + s(tau) (theta_1 - theta_0),   tau = (t - t_start) / T,
    s(tau) = tau - sin(2 pi tau) / (2 pi)   on [0, 1]   (0 before, 1 after)

the cycloidal (versine-acceleration) profile: the rate ``s' = (1 - cos 2 pi tau) / T``
and the acceleration ``s'' = 2 pi sin(2 pi tau) / T^2`` both start and end at zero,
so the torque a tracking loop asks for rises from zero without a step (a step
command would ask a PID for ``Kp`` times the whole angle at once, far beyond a
reaction wheel's torque). Peaks: rate ``2 / T``, acceleration ``2 pi / T^2`` (times
the angle), which sizes ``T`` for a torque budget: ``T >= sqrt(2 pi J Theta / T_max)``.

Between two attitudes that differ in one Euler angle with the other two at zero
(a yaw slew from roll = pitch = 0) the profile is an eigen-axis rotation and the
Euler-angle rates are the body rates; otherwise the Euler angles are interpolated
each on its own (and ``rate_cmd`` is only the Euler rates).

For a controller that tracks the profile (:class:`components.controller.PDController`'s
``rate_cmd`` and ``torque_ff`` inputs) the command also gives the profile's rate and
the feedforward torque ``T_ff = J theta_c''`` per axis, with ``J`` the inertia the
slew moves (parameter ``inertia``; 0, the default, gives no feedforward). For a slew
much slower than the first flexible mode the modes follow quasi-statically, so ``J``
is the whole spacecraft's, antenna included.

Timing, as a signal source (the master's ``Table`` alike): at initialisation the
output is the command at the start time, after a step from ``t`` over ``h`` the
command at ``t + h``. A controller that reads it before the command steps (stepped
first under Gauss-Seidel, or any member under Jacobi) samples ``theta_c(t_n)``.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from .base import Component, Port, Range, output_port, parameter

__all__ = ["SlewCommand", "cycloidal", "slew_duration_for"]


def cycloidal(t: float, t_start: float, duration: float) -> tuple[float, float, float]:
    """The cycloidal profile ``(s, s', s'')`` at time ``t`` (module docstring).

    Parameters
    ----------
    t, t_start : float
        Time and the slew's start (s).
    duration : float
        The slew's duration ``T`` (s, > 0).

    Returns
    -------
    tuple of float
        ``s`` in [0, 1], its rate (1/s) and acceleration (1/s^2); ``(0, 0, 0)``
        before the start, ``(1, 0, 0)`` after the end.
    """
    tau = (t - t_start) / duration
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    a = 2.0 * math.pi * tau
    if a < 1e-2:   # a - sin a cancels: its series (relative error below 1e-17 here), never negative
        a2 = a * a
        s = a * a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0)) / (2.0 * math.pi)
    else:
        s = min(1.0, tau - math.sin(a) / (2.0 * math.pi))
    # 1 - cos a = 2 sin^2(a / 2): no cancellation near the ends
    return s, 2.0 * math.sin(0.5 * a) ** 2 / duration, 2.0 * math.pi * math.sin(a) / duration ** 2


def slew_duration_for(angle: float, inertia: float, torque: float) -> float:
    """The shortest cycloidal duration (s) whose peak torque ``J angle 2 pi / T^2`` is ``torque``.

    Parameters
    ----------
    angle : float
        Slew angle (rad).
    inertia : float
        Inertia about the slew axis (kg m^2): the whole spacecraft's, the modes
        following a slow slew quasi-statically.
    torque : float
        Torque budget (N m, > 0).
    """
    return math.sqrt(2.0 * math.pi * inertia * abs(angle) / torque)


class SlewCommand(Component):
    """Rest-to-rest slew command: Euler angles along a cycloidal profile (module docstring).

    Ports
    -----
    parameters
        ``euler_start`` (3, rad), ``euler_end`` (3, rad), ``t_start`` (s),
        ``duration`` (s, > 0), ``inertia`` (3, kg.m2, per axis, for the feedforward).
    outputs
        ``euler_cmd`` (3, rad), ``rate_cmd`` (3, rad/s: the Euler-angle rates
        of the profile), ``torque_ff`` (3, N.m, ``inertia * theta_c''``),
        ``progress`` (``s`` in [0, 1]).
    """

    model_name = "SlewCommand"
    initial_dependencies: dict[str, tuple[str, ...]] = {}  # no inputs
    model_description = "Rest-to-rest attitude slew command, cycloidal profile between two Euler attitudes"
    default_experiment = (0.0, 100.0, 0.1)

    def declare_ports(self) -> Iterable[Port]:
        return [
            parameter("euler_start", [0.0, 0.0, 0.0], "rad", "roll, pitch, yaw before the slew", size=3,
                      check=Range()),
            parameter("euler_end", [0.0, 0.0, 0.0], "rad", "roll, pitch, yaw after the slew", size=3,
                      check=Range()),
            parameter("t_start", 0.0, "s", "start of the slew", check=Range(0.0, None)),
            parameter("duration", 100.0, "s", "duration of the slew", check=Range(0.0, None, lo_open=True)),
            parameter("inertia", [0.0, 0.0, 0.0], "kg.m2", "inertia per axis for the feedforward torque "
                      "(0: none)", size=3, check=Range(0.0, None)),
            output_port("euler_cmd", "rad", "commanded roll, pitch, yaw", size=3),
            output_port("rate_cmd", "rad/s", "rates of the commanded Euler angles", size=3),
            output_port("torque_ff", "N.m", "feedforward torque inertia * (commanded angular acceleration)",
                        size=3),
            output_port("progress", "1", "fraction of the slew done, s(tau) in [0, 1]"),
        ]

    def command(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(euler_cmd, rate_cmd, torque_ff, s)`` at time ``t``."""
        a = np.asarray(self["euler_start"], dtype=float)
        d = np.asarray(self["euler_end"], dtype=float) - a
        s, sd, sdd = cycloidal(t, float(self["t_start"]), float(self["duration"]))
        return a + s * d, sd * d, np.asarray(self["inertia"], dtype=float) * (sdd * d), s

    def _publish(self, t: float) -> None:
        e, r, f, s = self.command(t)
        self["euler_cmd"] = e
        self["rate_cmd"] = r
        self["torque_ff"] = f
        self["progress"] = s

    def on_initialize(self, t0: float) -> None:
        self._publish(t0)

    def on_step(self, t: float, h: float) -> None:
        self._publish(t + h)
