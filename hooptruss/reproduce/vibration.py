"""`cosim reproduce --only vibration`: thermally induced deformation of nodes 5, 9, 25 (Figures 10-12).

The antenna alone, clamped at nodes 1 and 17, under the thermal shock of
Section 3.2 (paper lighting, beta0 = 60 deg, T0 = 330 K, eclipse exit at 0):

* **steady deformation**: the full finite-element static solution
  ``K d = P`` (eq. 15 without inertia) for the steady per-beam temperatures of
  the thermal component, thermal loads of eq. (19)-(21);
* **vibration**: the transient ``M d'' + K d = P(t)`` over the first 300 s,
  split as ``d = d_qs(t) + d_vib(t)`` with the quasi-static part
  ``d_qs = K^-1 P(t)`` and the vibration ``d_vib`` from the lowest 20 modes
  (each mode's ``eta'' + w^2 eta = f(t)`` stepped exactly with ``f`` held
  over 0.05 s); the paper's statement that "thermal deformations dominate
  and thermal vibrations are not obvious" is the ratio of the two.

Both are linear in ``alpha_T``. Table 4 gives ``alpha_T = 1e-8 1/K``, with which
the deformations are micrometres, while the paper's Figures 10-12 quote
centimetres; steel's coefficient is about ``1.2e-5 1/K``, and we report both
(the model is never tuned to the figures). The ``alpha_T`` that would make
our node-9 axial displacement equal the paper's is reported too.

Static correction: the same steady thermal load through the structure
component's own reduced data, the default three modes with hub recoil
(:func:`components.structure.reduction.coupled_modes`), at the static modal state
``eta = Lambda^-1 Q T`` (the steady state the component's oscillators settle to;
computed directly rather than by stepping the component): the largest nodal
displacement modal only and with the static correction ``R P``, beside the full FE
solution above (largest over the truss nodes of the translation magnitude), and
the quasi-static attitude offset of zero total momentum,
modal only ``-J^-1 delta^T eta`` (recoil coordinates), corrected (plus the
residual's ``theta_res``) and exact (full FE of hub + boom + truss,
:func:`hooptruss.spacecraft_fe.static_thermal_response`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from components.spacecraft import T_INITIAL

__all__ = ["run", "report", "figures", "PAPER", "STEEL_ALPHA_T"]

#: Paper, Section 3.2 text for Figures 10 and 11 (node 25: Figure 12 only, no numbers in the text).
PAPER: dict[str, dict[str, list[float]] | None] = {
    "5": {"displacement_m": [-0.027, -0.044, -0.008], "rotation_deg": [-0.0038, -0.008, 0.015]},
    "9": {"displacement_m": [-0.027, -0.044, -0.3], "rotation_deg": [-0.0038, -0.05, 0.015]},
    "25": None,
}
#: Typical thermal expansion coefficient of steel (1/K).
STEEL_ALPHA_T = 1.2e-5
NODES = (5, 9, 25)
T0 = T_INITIAL


def _temperatures(t_end: float, dt: float):
    from components.thermal import Thermal

    th = Thermal("thermal", mode="paper", beta0_deg=60.0, T0=T0, t_eclipse_exit=0.0)
    th.initialize(0.0)
    n = int(round(t_end / dt))
    hist = [(th.get("T_mean"), th.get("T_y"), th.get("T_z"))]
    for k in range(n):
        th.step(k * dt, dt)
        hist.append((th.get("T_mean"), th.get("T_y"), th.get("T_z")))
    return hist


def run(section: str = "vibration") -> dict[str, Any]:
    """Static and transient thermal response of the paper's truss; the ``vibration`` JSON object."""
    from components.structure.fem import build_model, modal_analysis
    from components.structure.geometry import hoop_truss
    from components.structure.thermal_loads import thermal_load_matrices

    truss = hoop_truss()
    model = build_model(truss)
    free = model.mesh.free_dofs()
    K = model.K[free][:, free].tocsc()
    solve = spla.factorized(K)
    bm, by, bz = thermal_load_matrices(model)

    def load(tm, ty, tz, alpha):
        return alpha * (bm @ (tm - T0) + by @ ty + bz @ tz)

    def static(p):
        d = np.zeros(model.mesh.n_dof)
        d[free] = solve(p[free])
        return d

    def node_values(d, node):
        i = node - 1
        return d[6 * i:6 * i + 3], np.degrees(d[6 * i + 3:6 * i + 6])

    # steady state: thermal run long enough for the slowest class (tau ~ 926 s)
    steady = _temperatures(20000.0, 20.0)[-1]
    out_nodes: dict[str, Any] = {}
    d_unit = static(load(*steady, 1.0))  # per unit alpha_T
    for alpha, key in ((1e-8, "table4"), (STEEL_ALPHA_T, "steel")):
        d = alpha * d_unit
        out_nodes[key] = {str(n): {"displacement_m": [float(x) for x in node_values(d, n)[0]],
                                   "rotation_deg": [float(x) for x in node_values(d, n)[1]]}
                          for n in NODES}
    # alpha_T that would match the paper's node-9 z displacement
    dz9 = d_unit[6 * 8 + 2]
    implied = PAPER["9"]["displacement_m"][2] / dz9 if dz9 != 0 else float("nan")

    # transient: quasi-static + modal vibration (20 modes) over 300 s
    n_modes = 20
    modes = modal_analysis(model, n_modes=n_modes)
    Phi = modes.Phi
    w = modes.omega
    dt, t_end = 0.05, 300.0
    hist = _temperatures(t_end, dt)
    eta = np.zeros(n_modes)
    eta_dot = np.zeros(n_modes)
    c, s = np.cos(w * dt), np.sin(w * dt)
    idx = {n: 6 * (n - 1) + np.arange(3) for n in NODES}
    peak_vib = {n: np.zeros(3) for n in NODES}
    peak_qs = {n: np.zeros(3) for n in NODES}
    for k in range(len(hist) - 1):
        p = load(*hist[k], 1.0)
        f = Phi.T @ p
        x_s = f / w**2  # static modal response to the held load
        e = eta - x_s
        eta = x_s + e * c + eta_dot / w * s
        eta_dot = -e * w * s + eta_dot * c
        p1 = load(*hist[k + 1], 1.0)
        d_qs = static(p1)
        vib = Phi @ (eta - (Phi.T @ p1) / w**2)  # modal part beyond the quasi-static response
        for n in NODES:
            peak_vib[n] = np.maximum(peak_vib[n], np.abs(vib[idx[n]]))
            peak_qs[n] = np.maximum(peak_qs[n], np.abs(d_qs[idx[n]]))
    ratio = {str(n): float(peak_vib[n].max() / max(peak_qs[n].max(), 1e-300)) for n in NODES}
    corr = _static_correction(steady, 1e-8 * d_unit)
    return {
        "alpha_T_table4": 1e-8,
        "alpha_T_steel": STEEL_ALPHA_T,
        "T0_K": T0,
        "nodes": out_nodes["table4"],
        "nodes_steel": out_nodes["steel"],
        "paper": PAPER,
        "alpha_T_matching_paper_node9_z": float(implied),
        "transient": {
            "t_end_s": t_end, "dt_s": dt, "n_modes": n_modes,
            "peak_vibration_per_unit_alpha_m": {str(n): [float(x) for x in peak_vib[n]] for n in NODES},
            "peak_quasistatic_per_unit_alpha_m": {str(n): [float(x) for x in peak_qs[n]] for n in NODES},
            "vibration_to_deformation_ratio": ratio,
        },
        **corr,
    }


def _static_correction(steady, d_static: np.ndarray, alpha_T: float = 1e-8, n_modes: int = 3) -> dict[str, Any]:
    """``static_correction`` and ``quasi_static_attitude_deg`` (module docstring).

    Parameters
    ----------
    steady : tuple of arrays
        Steady ``T_mean, T_y, T_z`` (K).
    d_static : ndarray
        Full FE static displacement of the clamped antenna for that load (all DOFs).
    """
    from components.structure.coupling import modal_model
    from components.structure.reduction import coupled_modes
    from hooptruss.spacecraft_fe import static_thermal_response

    mm = modal_model(n_modes=n_modes)
    cm = coupled_modes(mm, recoil=True, static_correction=True)
    eta = cm.modal_thermal_force(*steady, T0, alpha_T) / cm.omega**2
    u_c, _ = cm.node_displacements(eta, *steady, T0, alpha_T)
    u_m, _ = coupled_modes(mm, recoil=True, static_correction=False).node_displacements(eta, *steady, T0, alpha_T)
    u_fe = d_static[mm.node_dofs[:, :3]]
    th_m = -cm.J_inv @ (cm.delta.T @ eta)
    th_r, _ = cm.residual_offsets(*steady, T0, alpha_T)
    exact = static_thermal_response(*steady, T_ref=T0, alpha_T=alpha_T).attitude_deg

    def peak(u):
        return float(np.linalg.norm(u, axis=1).max())

    return {
        "static_correction": {
            "n_modes": n_modes,
            "max_node_disp_m": {"static_fe": peak(u_fe), "modal_only": peak(u_m), "corrected": peak(u_c)},
            "max_node_disp_error_m": {"modal_only": peak(u_m - u_fe), "corrected": peak(u_c - u_fe)},
        },
        "quasi_static_attitude_deg": {
            "exact": [float(x) for x in exact],
            "modal_only": [float(x) for x in np.degrees(th_m)],
            "corrected": [float(x) for x in np.degrees(th_m + th_r)],
        },
    }


def _fmt(v: list[float] | None, unit: str) -> str:
    if v is None:
        return "not in the text"
    return ", ".join(f"{x:+.3g}" for x in v) + f" {unit}"


def report(section: str, result: dict[str, Any]) -> list[str]:
    """Markdown lines: steady deformations of nodes 5, 9, 25 beside Figures 10-12."""
    r = result
    lines = [
        "## Vibration: thermally induced deformation of the antenna (paper Section 3.2, Figures 10-12)",
        "",
        f"Antenna clamped at nodes 1 and 17, steady temperatures of the thermal section (paper lighting, "
        f"beta0 = 60 deg, T0 = {r['T0_K']:g} K), full finite-element static solution of eq. (15) with the "
        "loads of eq. (19)-(21). Displacements x, y, z (m) and rotations about x, y, z (deg), antenna frame.",
        "",
        "| node | ours, alpha_T = 1e-8 (Table 4) | ours, alpha_T = 1.2e-5 (steel) | paper (Figures 10-12 text) |",
        "|---|---|---|---|",
    ]
    for n in ("5", "9", "25"):
        a, b, p = r["nodes"][n], r["nodes_steel"][n], r["paper"][n]
        lines.append(f"| {n} | {_fmt(a['displacement_m'], 'm')}<br>{_fmt(a['rotation_deg'], 'deg')} | "
                     f"{_fmt(b['displacement_m'], 'm')}<br>{_fmt(b['rotation_deg'], 'deg')} | "
                     f"{_fmt(p['displacement_m'] if p else None, 'm')}<br>{_fmt(p['rotation_deg'] if p else None, 'deg')} |")
    tr = r["transient"]
    ratios = ", ".join(f"node {k}: {v:.2g}" for k, v in tr["vibration_to_deformation_ratio"].items())
    lines += [
        "",
        f"- With Table 4's alpha_T = 1e-8 1/K the deformations are micrometres, three to four orders below the "
        f"paper's centimetres. The response is linear in alpha_T: matching the paper's node-9 z displacement "
        f"(-0.3 m) would take alpha_T = {r['alpha_T_matching_paper_node9_z']:.3g} 1/K, which no steel has "
        "(about 1.2e-5 1/K); even steel's value does not reach it. We keep Table 4's value as the default and "
        "do not tune the model to the figures; the paper's frames, load directions and the exact sun geometry "
        "behind Figures 10-12 are not stated either, so signs and the split among axes need not agree.",
        f"- Vibration against deformation (first {tr['t_end_s']:g} s, {tr['n_modes']} modes, peak modal vibration "
        f"over peak quasi-static displacement): {ratios}. As the paper says, the thermal deformation dominates "
        "and the vibration it excites is small: the loads rise over tens of seconds, slower than the antenna's "
        "first period (10.6 s).",
        "- Node numbering: ours is the one of the paper's Section 3.1 (top ring 1-16, bottom ring 17-32, node "
        "k + 16 below node k, nodes 1 and 17 clamped). The mode shapes of Table 3 fit our truss with the rings "
        "swapped (see the modal section above), under which the paper's nodes 5, 9, 25 would be our nodes "
        "21, 25, 9; this table and Figures 10-12 use our numbering.",
    ]
    if "static_correction" in r:
        sc, qa = r["static_correction"], r["quasi_static_attitude_deg"]
        d, e = sc["max_node_disp_m"], sc["max_node_disp_error_m"]
        lines += [
            "",
            f"Static correction: the same steady load through the structure component's reduced data "
            f"({sc['n_modes']} modes, hub recoil) at its static modal state; largest nodal displacement (m) and "
            "quasi-static attitude offset of zero total momentum (roll, pitch, yaw; deg):",
            "",
            "| | full FE | modal only | with static correction |",
            "|---|---|---|---|",
            f"| largest nodal displacement (m) | {d['static_fe']:.4g} | {d['modal_only']:.4g} | {d['corrected']:.4g} |",
            f"| largest nodal error (m) | | {e['modal_only']:.3g} | {e['corrected']:.3g} |",
            f"| attitude offset (deg) | {_fmt(qa['exact'], 'deg')} | {_fmt(qa['modal_only'], 'deg')} | "
            f"{_fmt(qa['corrected'], 'deg')} |",
            "",
            "Three modes carry only a fraction of the thermal deformation (the load excites high modes), and the "
            "attitude offset they imply misses almost all of the roll; the truncated modes' quasi-static response "
            "R P restores both (the full FE attitude: hub + rigid boom + truss, free).",
        ]
    return lines


def figures(section: str, result: dict[str, Any], out_dir: Any) -> list[Any]:
    """The steady deformation against the paper's text (:func:`hooptruss.figures_json.plot_steady_deformation`)."""
    from pathlib import Path

    from hooptruss.figures_json import plot_steady_deformation

    return [plot_steady_deformation(result, Path(out_dir))]
