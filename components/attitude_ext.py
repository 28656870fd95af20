"""Terms the orbit scenario adds to the attitude equation: external torque and reaction-wheel momentum.

With wheels of body-frame momentum ``h_w`` and an external torque ``T_ext``
(gravity gradient), Euler's law for the total momentum
``h = J w + delta^T eta' + h_w`` (body axes) becomes, in the effective-inertia
form of eq. (24)::

    (J - delta^T delta) w' = -w x (J w + delta^T eta' + h_w) + Tc + D + T_ext

where ``Tc`` is the torque of the wheels on the body, ``-h_w'``. Over a step
``[t, t + h]`` the attitude component takes ``h_w(s) = h_w - (t + h - s) h_w_dot``
from its inputs ``h_w`` (the wheel momentum at the end of the step: the
wheels step first, Gauss-Seidel) and ``h_w_dot`` (its mean rate), so with
``Tc = -h_w_dot`` the inertial ``R(q) h`` is conserved by the continuous
equations exactly when ``T_ext = 0`` (docs/orbit.md). With all three inputs
zero the attitude component does not call anything here: the paper's run is
unchanged bit for bit.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .kinematics import quat_derivative

__all__ = ["angular_acceleration_ext", "rk4_attitude_step_tv"]


def angular_acceleration_ext(w: np.ndarray, torque: np.ndarray, eta_dot: np.ndarray, h_w: np.ndarray,
                             J: np.ndarray, delta: np.ndarray, J_eff_inv: np.ndarray) -> np.ndarray:
    """``(J - delta^T delta)^-1 (torque - w x (J w + delta^T eta' + h_w))`` (rad/s^2).

    Parameters
    ----------
    w : array (3,)
        Body rate (rad/s).
    torque : array (3,)
        ``Tc + D + T_ext`` (N m).
    eta_dot : array (n_modes,)
        Modal rates.
    h_w : array (3,)
        Wheel momentum, body axes (N m s).
    J, delta, J_eff_inv : ndarray
        Inertia (3, 3), modal coupling (n_modes, 3), inverse effective inertia (3, 3).
    """
    h = J @ w + delta.T @ eta_dot + h_w
    # the cross product written out: np.cross costs ~15 us on 3-vectors, the hot path here
    wxh = np.array([w[1] * h[2] - w[2] * h[1], w[2] * h[0] - w[0] * h[2], w[0] * h[1] - w[1] * h[0]])
    return J_eff_inv @ (torque - wxh)


def rk4_attitude_step_tv(q: np.ndarray, w: np.ndarray, h: float, n_sub: int,
                         wdot: Callable[[float, np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``(q, w)`` by ``h`` with ``n_sub`` RK4 sub-steps of ``w' = wdot(s, w)``, ``s`` from 0 to ``h``.

    The time-dependent twin of :func:`components.attitude.rk4_attitude_step`
    (``q`` renormalised after every sub-step).
    """
    dt = h / n_sub
    for i in range(n_sub):
        s = i * dt
        k1q, k1w = quat_derivative(q, w), wdot(s, w)
        w2 = w + 0.5 * dt * k1w
        k2q, k2w = quat_derivative(q + 0.5 * dt * k1q, w2), wdot(s + 0.5 * dt, w2)
        w3 = w + 0.5 * dt * k2w
        k3q, k3w = quat_derivative(q + 0.5 * dt * k2q, w3), wdot(s + 0.5 * dt, w3)
        w4 = w + dt * k3w
        k4q, k4w = quat_derivative(q + dt * k3q, w4), wdot(s + dt, w4)
        q = q + dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w + dt / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
        q = q / np.linalg.norm(q)
    return q, w
