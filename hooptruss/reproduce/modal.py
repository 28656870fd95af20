"""`cosim reproduce --only modal`: the antenna's natural frequencies beside Table 2.

The paper's hoop truss (16 bays, 2 m chords and height, alternating diagonals,
nodes 1 and 17 clamped, Table 1 tube and steel) with one 12-DOF frame element
per beam, as in the paper's eq. (15); a mesh with four elements per beam checks
that the element count does not matter at this accuracy.

The section also carries the convergence study of the free-flying reduced model
(:func:`convergence`): for 3 to 100 retained clamped modes, the
first six free-flying elastic frequencies with and without hub recoil, the
static thermal deformation with and without the static (mode-acceleration)
correction, and the quasi-static attitude offset, all against the full FE of
hub + rigid boom + truss (:mod:`hooptruss.spacecraft_fe`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["run", "report", "convergence", "PAPER_HZ", "PAPER_LABELS", "PAPER_MASS_KG", "CONVERGENCE_MODES"]

#: Table 2 (Hz), "Equation (15)" column.
PAPER_HZ = (0.0956, 0.1450, 0.2656, 0.5135, 0.5621, 0.9534)
#: Table 2 mode descriptions.
PAPER_LABELS = ("roll", "bend", "respiration", "torsion", "respiration", "respiration")
#: The paper's antenna mass Ma (kg): 128 m of tube, i.e. 64 beams of 2 m.
PAPER_MASS_KG = 12.3595
#: Table 3, first printed row of node 2 (the extracted table lost its layout: which
#: component each row is, is not recoverable; this row compares with our x at node 2).
PAPER_TABLE3_NODE2_ROW1 = (-0.0675, 0.0487, 0.1634, 0.1483, -0.3308, 0.4136)
#: Numbers of retained clamped modes of the convergence study.
CONVERGENCE_MODES = (3, 6, 10, 20, 30, 50, 100)
#: Load case of the convergence study: Table 4's alpha_T, stress-free 330 K, the thermal
#: steady state of the paper's lighting at beta0 = 60 deg.
ALPHA_T, T_REF, BETA0_DEG = 1e-8, 330.0, 60.0


def convergence(n_modes: tuple[int, ...] = CONVERGENCE_MODES) -> dict[str, Any]:
    """Convergence of the free-flying reduced model against the full FE.

    For each number ``n`` of retained clamped modes:

    * ``freq_rel_error_recoil`` / ``freq_rel_error_pinned``: the first ``min(n, 6)``
      free-flying elastic frequencies of the reduced model
      (:func:`components.structure.reduction.free_flying_frequencies`) with hub
      recoil / with the hub pinned to the system mass centre (the paper's hybrid
      coordinates), relative to the full free-free FE
      (:func:`hooptruss.spacecraft_fe.free_free_modes`);
    * ``disp_rel_error_modal_only`` / ``disp_rel_error_corrected``: at the thermal
      steady state (``eta = Lambda^-1 Q T``, in the recoil coordinates of
      :func:`components.structure.reduction.coupled_modes`), the largest nodal
      translation error over the 32 truss nodes relative to the largest nodal
      translation of the static FE solution (hub fixed), modal only and with the
      static correction ``R P``;
    * ``attitude_deg_modal_only`` / ``attitude_deg_corrected``: the quasi-static
      attitude offset (roll, pitch, yaw) ``-J^-1 delta^T eta``, and with the
      residual's ``theta_res`` added; ``attitude_deg_exact`` is the full FE's
      (zero total momentum, :func:`hooptruss.spacecraft_fe.static_thermal_response`).

    The full FE is assembled and solved once; the modal models are cached.
    """
    from components.structure.coupling import modal_model
    from components.structure.reduction import coupled_modes, free_flying_frequencies
    from hooptruss.spacecraft_fe import (free_free_modes, paper_steady_temperatures, spacecraft_model,
                                         static_thermal_response)

    sc = spacecraft_model()
    full = free_free_modes(6, sc)
    temps = paper_steady_temperatures(BETA0_DEG)
    st = static_thermal_response(*temps, T_ref=T_REF, alpha_T=ALPHA_T, sc=sc)
    nn = sc.fe.mesh.truss.n_nodes
    ref = st.u_rel[:6 * nn].reshape(nn, 6)[:, :3]
    scale = float(np.abs(ref).max())
    rows = []
    for n in n_modes:
        mm = modal_model(n_modes=n)
        k = min(n, 6)
        e_rec = free_flying_frequencies(mm, recoil=True)[:k] / full.omega[:k] - 1.0
        e_pin = free_flying_frequencies(mm, recoil=False)[:k] / full.omega[:k] - 1.0
        cm = coupled_modes(mm, recoil=True, static_correction=True)
        eta = cm.modal_thermal_force(*temps, T_REF, ALPHA_T) / cm.omega**2
        u_c, _ = cm.node_displacements(eta, *temps, T_REF, ALPHA_T)
        u_m, _ = coupled_modes(mm, recoil=True, static_correction=False).node_displacements(
            eta, *temps, T_REF, ALPHA_T)
        th_m = -cm.J_inv @ (cm.delta.T @ eta)
        th_r, _ = cm.residual_offsets(*temps, T_REF, ALPHA_T)
        rows.append({
            "n_modes": n,
            "freq_rel_error_recoil": [float(x) for x in e_rec],
            "freq_rel_error_pinned": [float(x) for x in e_pin],
            "disp_rel_error_modal_only": float(np.abs(u_m - ref).max() / scale),
            "disp_rel_error_corrected": float(np.abs(u_c - ref).max() / scale),
            "attitude_deg_modal_only": [float(x) for x in np.degrees(th_m)],
            "attitude_deg_corrected": [float(x) for x in np.degrees(th_m + th_r)],
        })
    return {
        "alpha_T": ALPHA_T, "T_ref_K": T_REF, "beta0_deg": BETA0_DEG,
        "full_frequencies_hz": [float(x) for x in full.frequencies_hz],
        "static_fe_max_node_disp_m": scale,
        "attitude_deg_exact": [float(x) for x in st.attitude_deg],
        "rows": rows,
    }


def run(section: str = "modal") -> dict[str, Any]:
    """Modal analysis of the paper's truss; returns the ``modal`` JSON object.

    Returns
    -------
    dict
        ``frequencies_hz`` (6, ascending), ``paper_hz``, ``relative_error``
        (ours / paper - 1), ``mass_kg``, ``paper_mass_kg``, ``labels``,
        ``paper_labels``, ``label_shares`` (respiration, bend, roll, torsion
        energy shares per mode), ``frequencies_hz_4_elements_per_beam``,
        ``max_abs_relative_error``.
    """
    from components.structure.coupling import modal_model

    n = len(PAPER_HZ)
    mm = modal_model(n_modes=n)
    fine = modal_model(n_modes=n, elements_per_beam=4)
    f = mm.frequencies_hz
    paper = np.array(PAPER_HZ)
    # Table 3's normalisation is not stated; unit largest nodal translation per mode
    # reproduces its magnitudes (signs of modes are arbitrary)
    trans = mm.Phi[mm.node_dofs[:, :3].ravel()]
    scale = np.abs(trans).max(axis=0)
    table3 = {str(k): (mm.Phi[mm.node_dofs[k - 1, :3]] / scale).tolist() for k in (2, 32)}
    rel = f / paper - 1.0
    return {
        "frequencies_hz": [float(x) for x in f],
        "paper_hz": list(PAPER_HZ),
        "relative_error": [float(x) for x in rel],
        "max_abs_relative_error": float(np.abs(rel).max()),
        "mass_kg": float(mm.antenna_mass),
        "paper_mass_kg": PAPER_MASS_KG,
        "labels": list(mm.labels),
        "paper_labels": list(PAPER_LABELS),
        "label_shares": [[float(x) for x in row] for row in mm.label_shares],
        "frequencies_hz_4_elements_per_beam": [float(x) for x in fine.frequencies_hz],
        "table3_unit_max_translation": table3,
        "paper_table3_node2_row1": list(PAPER_TABLE3_NODE2_ROW1),
        "convergence": convergence(),
    }


def report(section: str, result: dict[str, Any]) -> list[str]:
    """Markdown lines: our frequencies and labels beside Table 2, and the mass."""
    lines = [
        "### Modal analysis (Table 2)",
        "",
        "| mode | ours (Hz) | paper (Hz) | error | ours, 4 el./beam (Hz) | our label | paper label |",
        "|---|---|---|---|---|---|---|",
    ]
    for i, (f, p, e, f4, lab, plab) in enumerate(zip(
            result["frequencies_hz"], result["paper_hz"], result["relative_error"],
            result["frequencies_hz_4_elements_per_beam"], result["labels"], result["paper_labels"])):
        lines.append(f"| {i + 1} | {f:.4f} | {p:.4f} | {100 * e:+.2f} % | {f4:.4f} | {lab} | {plab} |")
    lines += [
        "",
        f"Antenna mass: ours {result['mass_kg']:.3f} kg (diagonals 2*sqrt(2) m), paper "
        f"{result['paper_mass_kg']:.4f} kg (= 128 m of tube, as if every beam were 2 m long).",
        "Labels: largest share of the posts' motion (top and bottom node as the ring's section): "
        "radial in phase = respiration, axial or section rotation about the radius = bend, "
        "tangential in phase = roll, radial in anti-phase (section twist) = torsion.",
    ]
    if "table3_unit_max_translation" in result:
        ours = result["table3_unit_max_translation"]["2"][0]
        lines += [
            "",
            "Table 3 (normalisation not stated; with the largest nodal translation of each mode set to 1):",
            "",
            "| mode | 1 | 2 | 3 | 4 | 5 | 6 |",
            "|---|---|---|---|---|---|---|",
            "| node 2 x, ours | " + " | ".join(f"{v:+.4f}" for v in ours) + " |",
            "| node 2 first row, paper | " + " | ".join(f"{v:+.4f}" for v in result["paper_table3_node2_row1"]) + " |",
            "",
            "The extracted Table 3 lost its row layout, so only magnitudes are compared; mode signs are arbitrary.",
        ]
    if "convergence" in result:
        lines += _convergence_report(result["convergence"])
    return lines


def _vec(v: list[float]) -> str:
    return ", ".join(f"{x:.4g}" for x in v)


def _convergence_report(c: dict[str, Any]) -> list[str]:
    lines = [
        "",
        "#### Free-flying spacecraft: convergence of the reduced model",
        "",
        "Reduced model = n retained clamped modes coupled to the free hub; reference = full free-free FE of "
        "hub + rigid boom + truss (first six elastic modes "
        f"{_vec(c['full_frequencies_hz'])} Hz). Frequency errors: first min(n, 6) free-flying elastic modes, "
        "with hub recoil and with the hub pinned to the system mass centre (the paper's hybrid coordinates). "
        f"Static thermal steady state (alpha_T = {c['alpha_T']:g} 1/K, T_ref = {c['T_ref_K']:g} K, "
        f"beta0 = {c['beta0_deg']:g} deg): largest nodal translation error over the largest static FE "
        f"displacement ({c['static_fe_max_node_disp_m']:.3g} m), modal only and with the static correction; "
        "quasi-static attitude offset (roll, pitch, yaw; deg) of zero total momentum.",
        "",
        "| n | freq. error with recoil, max (%) | freq. error, hub pinned (%) | disp. error modal only | "
        "disp. error corrected | attitude modal only (deg) | attitude corrected (deg) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in c["rows"]:
        lines.append(
            f"| {r['n_modes']} | {100 * max(map(abs, r['freq_rel_error_recoil'])):.3g} | "
            + ", ".join(f"{100 * e:+.2f}" for e in r["freq_rel_error_pinned"])
            + f" | {r['disp_rel_error_modal_only']:.3f} | {r['disp_rel_error_corrected']:.0e} | "
            f"{_vec(r['attitude_deg_modal_only'])} | {_vec(r['attitude_deg_corrected'])} |")
    lines += [
        "",
        f"Exact attitude offset (full FE): {_vec(c['attitude_deg_exact'])} deg. With recoil the frequencies "
        "converge from above as modes are added (a Ritz projection on nested bases); with the hub pinned the "
        "error saturates (mode 2 stays about 31 % low) and cannot converge. The modal-only deformation misses "
        "most of the static response at any n (the thermal load excites high modes), and its attitude offset "
        "misses all of the roll with 3 modes and still 7 % with 100; the static correction makes both exact in "
        "the static limit for every n (to round-off).",
    ]
    return lines
