"""Start-up window and momentum balance of an orbit-scenario run (figures of :func:`hooptruss.orbit_scenario.scenario_metrics`).

Start-up window. A structure started away from its static state vibrates in its kept
modes, and that free vibration decays as ``exp(-zeta omega_1 t)`` (``omega_1``: the lowest
kept frequency, recoil modes, :func:`components.attitude.coupling_data`). The start-up is
over when it has decayed to 1 % and the closed loop has settled (``SETTLED_S``):
:func:`startup_window_s`; with the scenario's 0.5 % damping 1495 s.

Momentum balance. The attitude's output ``H`` is the inertial total angular momentum
``R(q) (J w + delta^T eta' + h_w)`` (``q`` the integrated attitude, the hub's turned back by
the structure's ``theta_res``); the external torque is what drives ``attitude.T_ext`` (body
axes): in the scenario ``orbit.T_env``, the gravity gradient plus solar radiation pressure. :func:`momentum_drift` is the largest
``|H(t) - H(0) - integral_0^t R(q) T_ext dt|``: the torque of each recorded row held until the
next one, the hold of a zero-order-hold exchange, so the integral is what the attitude
received when the rows are every macro step (``record_every = 1``); from coarser rows it is a
quadrature of the recorded torque (the integral's error is then of the order of the row
interval times the torque's change over it).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from components.kinematics import quat_from_rotation_vector, quat_multiply, quat_to_dcm

__all__ = ["STARTUP_DECAY", "startup_window_s", "momentum_drift"]

#: The start-up is over when the kept modes' free vibration has decayed by this factor.
STARTUP_DECAY = 0.01


def startup_window_s(zeta: float, settled_s: float, structure: Mapping[str, Any] | None = None) -> float:
    """Length of the start-up (s): ``max(ln(1 / STARTUP_DECAY) / (zeta omega_1), settled_s)``.

    Parameters
    ----------
    zeta : float
        Modal damping ratio of the structure (> 0; 0 gives ``inf``).
    settled_s : float
        When the closed loop has settled (s).
    structure : mapping, optional
        The structure's parameters (``n_modes``, ``recoil``, hub and truss data; defaults otherwise).
    """
    from components.attitude import TRUSS_DEFAULTS, coupling_data

    p = dict(structure or {})
    kw = {k: p[k] for k in ("n_bays", "hub_mass", "hub_inertia", "boom_length", *TRUSS_DEFAULTS) if k in p}
    omega = coupling_data(n_modes=int(p.get("n_modes", 3)), recoil=bool(p.get("recoil", True)), **kw).omega
    if not zeta > 0.0:
        return math.inf
    return max(math.log(1.0 / STARTUP_DECAY) / (zeta * float(np.min(omega))), float(settled_s))


def _cols(r: Any, base: str, n: int) -> np.ndarray:
    return np.column_stack([r.column(f"{base}[{i}]") for i in range(1, n + 1)])


def momentum_drift(r: Any, torque: str = "orbit.T_env") -> dict[str, float]:
    """The largest departure of the inertial momentum from its balance with the external torque.

    Parameters
    ----------
    r : RunResult
        Columns ``attitude.H``, ``attitude.q``, ``structure.theta_res``, the torque ``torque``,
        ``wheels.h_w`` (every row; the module docstring says when the integral is exact).
    torque : str
        The recorded output that drives ``attitude.T_ext`` (body axes, N m).

    Returns
    -------
    dict
        ``drift_Nms`` (the largest norm over the run), ``time_s`` (when), ``exchanged_Nms``
        (the largest wheel momentum norm, what the wheels and the body trade),
        ``relative`` (their ratio), ``external_impulse_Nms`` (the largest norm of the
        integral of the external torque).
    """
    t = np.asarray(r.time, float)
    H = _cols(r, "attitude.H", 3)
    q_hub = _cols(r, "attitude.q", 4)
    th = _cols(r, "structure.theta_res", 3)
    T = _cols(r, torque, 3)
    # the integrated attitude: the hub's output q turned back by theta_res (Attitude.hub_quaternion)
    Ti = np.array([quat_to_dcm(quat_multiply(q_hub[k], quat_from_rotation_vector(-th[k]))) @ T[k]
                   for k in range(len(t))])
    impulse = np.vstack([np.zeros(3), np.cumsum(Ti[:-1] * np.diff(t)[:, None], axis=0)])
    d = np.linalg.norm(H - H[0] - impulse, axis=1)
    k = int(np.argmax(d))
    exchanged = float(np.linalg.norm(_cols(r, "wheels.h_w", 3), axis=1).max())
    return {"drift_Nms": float(d[k]), "time_s": float(t[k]), "exchanged_Nms": exchanged,
            "relative": float(d[k]) / exchanged if exchanged > 0.0 else math.inf,
            "external_impulse_Nms": float(np.linalg.norm(impulse, axis=1).max())}
