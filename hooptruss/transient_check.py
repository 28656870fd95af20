"""The static correction along the thermal transient, against all constrained modes (validation).

The check behind docs/structure.md's row "the same along the 600 s thermal transient against
all 180 constrained modes": the clamped antenna under the paper's thermal shock, the reduced
model (kept modes plus the residual ``R P(t)``) against modal superposition over every
constrained mode (exact), both stepped with the same zero-order hold. Used by
``tests/test_reduction_freeflying.py``.
"""

from __future__ import annotations

import numpy as np

from components.structure import reduction as rd
from components.structure.component import discrete_modal_step
from components.structure.coupling import modal_model
from components.structure.fem import modal_analysis
from components.structure.thermal_loads import thermal_load_matrices
from components.thermal import Thermal

__all__ = ["thermal_history", "transient_check"]

T_REF = 330.0
ALPHA = 1e-8


def thermal_history(t_end: float = 600.0, h: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Paper-mode thermal transient from T0 = 330 K (Thermal component, beta0 = 60 deg).

    Returns
    -------
    t : ndarray (n,)
    T : ndarray (n, 3, n_beams)
        ``T_mean, T_y, T_z`` at every time.
    """
    th = Thermal()
    th.initialize(0.0)
    ts, out = [0.0], [np.array([th["T_mean"], th["T_y"], th["T_z"]])]
    for k in range(int(round(t_end / h))):
        th.step(k * h, h)
        ts.append((k + 1) * h)
        out.append(np.array([th["T_mean"], th["T_y"], th["T_z"]]))
    return np.array(ts), np.array(out)


def transient_check(n_modes: int = 3, t_end: float = 600.0, h: float = 0.1) -> dict:
    """Mode acceleration along the thermal transient (clamped antenna, no attitude motion).

    Reference: all constrained modes of the clamped antenna (modal superposition is
    then exact), stepped with the same zero-order hold as the reduced model
    (temperatures linear between the thermal component's 1 s samples, held over
    each step ``h``). Reduced: ``n_modes`` modes plus the residual ``R P(t)``.

    Returns
    -------
    dict
        Largest nodal displacement error over the run relative to the largest
        reference displacement, with and without the correction.
    """
    mm = modal_model(n_modes=n_modes)
    fe = mm.fe
    nfree = fe.mesh.free_dofs().size
    allm = modal_analysis(fe, nfree, method="dense")
    bm, by, bz = thermal_load_matrices(fe)
    t, T = thermal_history(t_end, 1.0)
    maps = rd.residual_maps(mm)

    def run(Phi, omega):
        Q = [np.asarray((b.T @ Phi).T) for b in (bm, by, bz)]
        F = discrete_modal_step(omega, 0.0, h)
        eta = np.zeros(omega.size)
        ed = np.zeros(omega.size)
        out = []
        for k in range(int(round(t_end / h))):
            tk = k * h
            Tk = np.array([np.interp(tk + 0.5 * h, t, T[:, j, b]) for j in range(3)
                           for b in range(T.shape[2])]).reshape(3, -1)
            f = ALPHA * (Q[0] @ (Tk[0] - T_REF) + Q[1] @ Tk[1] + Q[2] @ Tk[2])
            eta, ed = (F[:, 0, 0] * eta + F[:, 0, 1] * ed + F[:, 0, 2] * f,
                       F[:, 1, 0] * eta + F[:, 1, 1] * ed + F[:, 1, 2] * f)
            if (k + 1) % int(round(1.0 / h)) == 0:
                out.append(eta.copy())
        return np.array(out)

    eta_all = run(allm.Phi, allm.omega)
    eta_red = run(np.asarray(mm.Phi), np.asarray(mm.omega))
    nn = fe.mesh.truss.n_nodes
    u_ref = (allm.Phi[:6 * nn] @ eta_all.T).T.reshape(-1, nn, 6)[:, :, :3]
    u_mod = (np.asarray(mm.Phi)[:6 * nn] @ eta_red.T).T.reshape(-1, nn, 6)[:, :, :3]
    u_res = np.array([maps.displacement(*T[k + 1], T_REF, ALPHA)[0] for k in range(eta_red.shape[0])])
    scale = np.abs(u_ref).max()
    return dict(n_modes=n_modes, err_modal=np.abs(u_mod - u_ref).max() / scale,
                err_corrected=np.abs(u_mod + u_res - u_ref).max() / scale, scale=scale)
