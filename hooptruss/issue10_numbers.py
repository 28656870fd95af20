"""Numbers of docs/structure.md (static correction, recoil) and docs/attitude.md (Figure 14): convergence table, transient check.

Run from the repository root: ``python -m hooptruss.issue10_numbers``.
"""

from __future__ import annotations

import numpy as np

from components.structure import reduction as rd
from components.structure.component import discrete_modal_step
from components.structure.coupling import modal_model
from components.structure.fem import modal_analysis
from components.structure.thermal_loads import thermal_load_matrices
from components.thermal import Thermal
from hooptruss.spacecraft_fe import (free_free_modes, paper_steady_temperatures, spacecraft_model,
                                     static_thermal_response)

__all__ = ["convergence_table", "thermal_history", "transient_check", "figure14", "main"]

T_REF = 330.0
ALPHA = 1e-8
NMODES = (3, 6, 10, 20, 30, 50, 100)


def convergence_table() -> list[dict]:
    """Free-flying frequency, static displacement and attitude-offset errors against the full FE.

    Returns
    -------
    list of dict
        One row per number of modes in :data:`NMODES`.
    """
    sc = spacecraft_model()
    full = free_free_modes(6, sc)
    temps = paper_steady_temperatures(60.0)
    st = static_thermal_response(*temps, T_ref=T_REF, alpha_T=ALPHA, sc=sc)
    ref = st.u_rel[:192].reshape(32, 6)[:, :3]
    scale = np.abs(ref).max()
    rows = []
    for n in NMODES:
        mm = modal_model(n_modes=n)
        k = min(n, 6)
        e1 = rd.free_flying_frequencies(mm, True)[:k] / full.omega[:k] - 1
        e0 = rd.free_flying_frequencies(mm, False)[:k] / full.omega[:k] - 1
        maps = rd.residual_maps(mm)
        eta = mm.modal_thermal_force(*temps, T_REF, ALPHA) / mm.omega**2
        um, _ = mm.node_displacements(eta)
        ur, _ = maps.displacement(*temps, T_REF, ALPHA)
        S_r, _ = maps.first_moments(*temps, T_REF, ALPHA)
        th_m, _ = rd.quasi_static_offset(mm.J_total, mm.system_mass, mm.delta.T @ eta)
        th_c, _ = rd.quasi_static_offset(mm.J_total, mm.system_mass, mm.delta.T @ eta + S_r)
        rows.append(dict(n=n, freq_err_recoil=e1, freq_err_norecoil=e0,
                         disp_err_modal=np.abs(um - ref).max() / scale,
                         disp_err_corrected=np.abs(um + ur - ref).max() / scale,
                         att_modal_deg=np.degrees(th_m), att_corrected_deg=np.degrees(th_c),
                         att_exact_deg=st.attitude_deg))
    return rows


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


def figure14(t_end: float = 600.0) -> dict:
    """The "paper_as_written" reading of Figure 14: ``D = -delta^T Phi^T P`` as an external torque.

    Without the restoring ``Lambda eta`` term the thermal modal force acts on the hub
    like an external torque, so the attitude of the uncontrolled spacecraft grows
    like ``t^2``: ``theta = (J - delta^T delta)^-1 D t^2 / 2`` for a constant ``D``.
    Both a constant steady-state ``D`` and the thermal transient from 330 K are given.

    Returns
    -------
    dict
    """
    mm = modal_model(n_modes=3)
    Je = mm.J_total - mm.delta.T @ mm.delta
    temps = paper_steady_temperatures(60.0)
    D = -mm.delta.T @ mm.modal_thermal_force(*temps, T_REF, ALPHA)
    a = np.linalg.solve(Je, D)
    t, T = thermal_history(t_end, 1.0)
    Ds = np.array([-mm.delta.T @ mm.modal_thermal_force(*T[k], T_REF, ALPHA) for k in range(t.size)])
    acc = np.linalg.solve(Je, Ds.T).T
    w = np.vstack([np.zeros(3), np.cumsum(0.5 * (acc[1:] + acc[:-1]) * np.diff(t)[:, None], axis=0)])
    th = np.vstack([np.zeros(3), np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t)[:, None], axis=0)])
    i100 = int(np.argmin(np.abs(t - 100.0)))
    return dict(D_ss=D, theta_const_deg={s: np.degrees(a * s * s / 2) for s in (100.0, 600.0)},
                theta_transient_deg={100.0: np.degrees(th[i100]), 600.0: np.degrees(th[-1])},
                D_transient={100.0: Ds[i100], 600.0: Ds[-1]})


def main() -> None:
    """Print all numbers."""
    np.set_printoptions(precision=4, linewidth=150)
    print("n | freq err with recoil (%) | freq err without recoil (%) | disp err modal / corrected | "
          "attitude deg modal / corrected / exact")
    for r in convergence_table():
        print(r["n"], 100 * r["freq_err_recoil"], 100 * r["freq_err_norecoil"],
              f"{r['disp_err_modal']:.3f} / {r['disp_err_corrected']:.1e}",
              r["att_modal_deg"], r["att_corrected_deg"], r["att_exact_deg"])
    print("transient (3 modes):", transient_check(3))
    print("figure 14:", figure14())


if __name__ == "__main__":
    main()
