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
equations exactly when ``T_ext = 0`` (docs/orbit.md). The attitude integrates
it with :func:`components.attitude.rk4_attitude_step_tv`, the time-dependent
form of its one RK4. With all three inputs zero the attitude component does
not call anything here: the paper's run is unchanged bit for bit.
"""

from __future__ import annotations

import numpy as np

__all__ = ["angular_acceleration_ext"]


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
