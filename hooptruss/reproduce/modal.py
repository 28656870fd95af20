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

__all__ = ["run", "report", "figures", "convergence", "PAPER_HZ", "PAPER_FEA_HZ", "PAPER_LABELS", "PAPER_MASS_KG",
           "PAPER_TABLE3", "TABLE3_NODES", "CONVERGENCE_MODES"]

#: Table 2 (Hz), "Results by Equation (15)" row.
PAPER_HZ = (0.0956, 0.1450, 0.2656, 0.5135, 0.5621, 0.9534)
#: Table 2 (Hz), "Multiphysics FEA" row.
PAPER_FEA_HZ = (0.0945, 0.1453, 0.2660, 0.5151, 0.5632, 0.9541)
#: Table 2 mode descriptions.
PAPER_LABELS = ("roll", "bend", "respiration", "torsion", "respiration", "respiration")
#: The paper's antenna mass Ma (kg): 128 m of tube, i.e. 64 beams of 2 m.
PAPER_MASS_KG = 12.3595
#: Table 3, the three printed rows (modes 1-6 each) of nodes 2 and 32 (node 1's are zero: clamped).
#: The extracted table lost its layout: which component each row is, is not printed (read
#: here as x, y, z). Node 32's third row is printed "0.0648-0.03360.1410.10310.23960.3014"
#: (read as 0.141 and 0.1031) and its second row ends in a stray "0".
PAPER_TABLE3: dict[str, tuple[tuple[float, ...], ...]] = {
    "2": ((-0.0675, 0.0487, 0.1634, 0.1483, -0.3308, 0.4136),
          (-3.3781e-7, -6.9022e-8, -9.9813e-7, -6.1993e-5, 1.2884e-5, -1.1044e-5),
          (-2.0289e-7, -1.0936e-5, -1.4794e-6, 1.1054e-4, 1.9173e-5, -7.9880e-6)),
    "32": ((-6.2998e-5, -0.0212, 6.7216e-5, 0.0650, -0.0055, 0.0047),
           (0.0001, -0.0488, 0.0005, 0.1555, -0.0128, 0.0115),
           (0.0648, -0.0336, 0.141, 0.1031, 0.2396, 0.3014)),
}
#: Our nodes compared with Table 3: the four neighbours of the clamped post (nodes 1 and 17),
#: 2 and 16 on the top ring, 18 and 32 on the bottom one.
TABLE3_NODES = (2, 16, 18, 32)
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
      static correction ``R P``; translations and errors as vector norms per node
      (``static_fe_max_node_disp_m``: the vibration section's static FE figure);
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
    # displacement: the vector norm of a node's translation (the definition of every reported figure)
    scale = float(np.linalg.norm(ref, axis=1).max())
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
            "disp_rel_error_modal_only": float(np.linalg.norm(u_m - ref, axis=1).max() / scale),
            "disp_rel_error_corrected": float(np.linalg.norm(u_c - ref, axis=1).max() / scale),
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


def _table3_match(shapes: np.ndarray) -> dict[str, Any]:
    """Which of our nodes matches each Table 3 node, by the per-mode size of the nodal translation.

    ``shapes``: (n_nodes, 3, n_modes) translations, unit largest translation per mode. For
    each paper node: per our node, the largest over the modes of ``|our size / paper size
    - 1|`` (sizes are Euclidean norms over x, y, z: independent of the axes and of the sign
    of the mode), the best node and its error, and the largest axial (z) entry of the
    clamped post's four neighbours.
    """
    sizes = np.linalg.norm(shapes, axis=1)
    out: dict[str, Any] = {}
    for key, rows in PAPER_TABLE3.items():
        paper = np.linalg.norm(np.array(rows), axis=0)
        err = np.abs(sizes / paper - 1.0).max(axis=1)
        err[[0, sizes.shape[0] // 2]] = np.inf  # the clamped nodes 1 and N + 1
        best = int(np.argmin(err))
        out[key] = {"max_size_error": {str(k): float(err[k - 1]) for k in TABLE3_NODES},
                    "best_node": best + 1, "best_max_size_error": float(err[best]),
                    "paper_sizes": [float(x) for x in paper]}
    out["neighbours_max_abs_z"] = float(np.abs(shapes[[k - 1 for k in TABLE3_NODES], 2, :]).max())
    return out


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
    # (signs of modes are arbitrary)
    trans = mm.Phi[mm.node_dofs[:, :3].ravel()]
    scale = np.abs(trans).max(axis=0)
    table3 = {str(k): (mm.Phi[mm.node_dofs[k - 1, :3]] / scale).tolist() for k in TABLE3_NODES}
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
        "paper_table3": {k: [list(r) for r in v] for k, v in PAPER_TABLE3.items()},
        "table3_match": _table3_match(mm.Phi[mm.node_dofs[:, :3].ravel()].reshape(-1, 3, n) / scale),
        "paper_fea_hz": list(PAPER_FEA_HZ),
        "relative_error_fea": [float(x) for x in f / np.array(PAPER_FEA_HZ) - 1.0],
        "convergence": convergence(),
    }


def report(section: str, result: dict[str, Any]) -> list[str]:
    """Markdown lines: our frequencies and labels beside Table 2, and the mass."""
    lines = [
        "### Modal analysis (Table 2)",
        "",
        "| mode | ours (Hz) | paper, eq. (15) (Hz) | error | paper, FEA (Hz) | error | ours, 4 el./beam (Hz) "
        "| our label | paper label |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    n = len(result["frequencies_hz"])
    fea = result.get("paper_fea_hz", [float("nan")] * n)
    efea = result.get("relative_error_fea", [float("nan")] * n)
    for i, (f, p, e, pf, ef, f4, lab, plab) in enumerate(zip(
            result["frequencies_hz"], result["paper_hz"], result["relative_error"], fea, efea,
            result["frequencies_hz_4_elements_per_beam"], result["labels"], result["paper_labels"])):
        lines.append(f"| {i + 1} | {f:.4f} | {p:.4f} | {100 * e:+.2f} % | {pf:.4f} | {100 * ef:+.2f} % | {f4:.4f} "
                     f"| {lab} | {plab} |")
    lines += [
        "",
        f"Antenna mass: ours {result['mass_kg']:.3f} kg (diagonals 2*sqrt(2) m), paper "
        f"{result['paper_mass_kg']:.4f} kg (= 128 m of tube, as if every beam were 2 m long).",
        "Labels: largest share of the posts' motion (top and bottom node as the ring's section): "
        "radial in phase = respiration, axial or section rotation about the radius = bend, "
        "tangential in phase = roll, radial in anti-phase (section twist) = torsion.",
    ]
    if "table3_match" in result:
        lines += _table3_report(result)
    if "convergence" in result:
        lines += _convergence_report(result["convergence"])
    return lines


def _abs4(row: list[float]) -> str:
    return ", ".join(f"{abs(v):.2g}" for v in row[:4])


def _table3_report(result: dict[str, Any]) -> list[str]:
    """Table 3 against our nodes, and what it says about the node numbering."""
    ours, paper, m = result["table3_unit_max_translation"], result["paper_table3"], result["table3_match"]
    n = len(paper["2"][0])
    hdr = "| node, row | " + " | ".join(str(i + 1) for i in range(n)) + " |"
    lines = [
        "",
        "Table 3 (mode shapes at nodes 1, 2, 32; normalisation not stated, here the largest nodal translation "
        "of each mode is 1; the extracted table does not say which row is which component, read as x, y, z):",
        "",
        hdr,
        "|---" * (n + 1) + "|",
    ]
    for k in ("2", "32"):
        for j, row in enumerate(paper[k]):
            lines.append(f"| paper {k}, row {j + 1} | " + " | ".join(f"{v:+.4g}" for v in row) + " |")
    for k in ours:
        for j, row in enumerate(ours[k]):
            lines.append(f"| ours {k}, {'xyz'[j]} | " + " | ".join(f"{v:+.4g}" for v in row) + " |")
    e2, e32 = m["2"]["max_size_error"], m["32"]["max_size_error"]
    lines += [
        "",
        "Largest over the six modes of |our size / paper size - 1|, size = length of the nodal translation "
        "(independent of the axes and of the mode's sign):",
        "",
        "| paper node | " + " | ".join(f"our {k}" for k in e2) + " | best of all 30 free nodes |",
        "|---" * (len(e2) + 2) + "|",
        "| 2 | " + " | ".join(f"{100 * v:.0f} %" for v in e2.values())
        + f" | {m['2']['best_node']} ({100 * m['2']['best_max_size_error']:.0f} %) |",
        "| 32 | " + " | ".join(f"{100 * v:.0f} %" for v in e32.values())
        + f" | {m['32']['best_node']} ({100 * m['32']['best_max_size_error']:.0f} %) |",
        "",
        "What matches and what does not:",
        "",
        "- The paper's node 2 has one large row and two below 2e-4: it moves in one direction only. So do the "
        "four neighbours of our clamped post (2, 16, 18, 32): in the ring plane, normal to their chord, with |z| "
        f"at most {m['neighbours_max_abs_z']:.2g}; and the sizes of our z entries at node 2 match the paper's "
        f"third row of node 2 ({_abs4(ours['2'][2])} for modes 1-4 against {_abs4(paper['2'][2])}). "
        "Our in-plane motion has x and y parts (y = 0.2 x at node 2), the paper's second row is about 1e-7: "
        "its horizontal axes are not ours (they are not stated), or its rows are not x, y, z.",
        f"- Sizes: our node 18 (and its mirror image 32) matches the paper's node 2 within "
        f"{100 * e2['18']:.0f} % on all six modes; our node 2 (and its mirror image 16) is off by up to "
        f"{100 * e2['2']:.0f} %. Our 2 and 18 differ by the diagonal of the first bay: ours runs from node 1 "
        "(top ring) to node 18, which holds node 18 by two beams to the clamped post. The paper's sizes fit "
        "the other phase of the alternating diagonals (node 17 to node 2), i.e. its rings are ours swapped "
        "top for bottom. Under that relabelling the paper's nodes 5, 9, 25 of Figures 10-12 are our nodes "
        "21, 25, 9 (node k <-> k + 16). We keep our numbering in every table and figure: its diagonal phase "
        "is the one whose frequencies are checked against Table 2 above (the phase does not change them).",
        f"- The paper's node 32 is not reproduced by any node of ours: its third row is 0.065-0.30 in every "
        f"mode and mode 1 moves along it alone, while every neighbour of our clamped post moves in the ring "
        f"plane; the best size match, node {m['32']['best_node']}, is off by "
        f"{100 * m['32']['best_max_size_error']:.0f} %. Either those rows are garbled in the extracted text "
        "or the paper's node 32 is not the neighbour of node 17 that the numbering of Section 3.1 makes it.",
    ]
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


def figures(section: str, result: dict[str, Any], out_dir: Any) -> list[Any]:
    """Table 2 drawn from the section's JSON (:func:`hooptruss.figures_json.plot_frequencies`)."""
    from pathlib import Path

    from hooptruss.figures_json import plot_frequencies

    if "paper_fea_hz" not in result:
        return []
    return [plot_frequencies(result, Path(out_dir))]
