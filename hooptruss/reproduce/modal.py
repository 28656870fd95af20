"""`cosim reproduce --only modal`: the antenna's natural frequencies beside Table 2.

The paper's hoop truss (16 bays, 2 m chords and height, alternating diagonals,
nodes 1 and 17 clamped, Table 1 tube and steel) with one 12-DOF frame element
per beam, as in the paper's eq. (15); a mesh with four elements per beam checks
that the element count does not matter at this accuracy.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["run", "report", "PAPER_HZ", "PAPER_LABELS", "PAPER_MASS_KG"]

#: Table 2 (Hz), "Equation (15)" column.
PAPER_HZ = (0.0956, 0.1450, 0.2656, 0.5135, 0.5621, 0.9534)
#: Table 2 mode descriptions.
PAPER_LABELS = ("roll", "bend", "respiration", "torsion", "respiration", "respiration")
#: The paper's antenna mass Ma (kg): 128 m of tube, i.e. 64 beams of 2 m.
PAPER_MASS_KG = 12.3595
#: Table 3, first printed row of node 2 (the extracted table lost its layout: which
#: component each row is, is not recoverable; this row compares with our x at node 2).
PAPER_TABLE3_NODE2_ROW1 = (-0.0675, 0.0487, 0.1634, 0.1483, -0.3308, 0.4136)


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
    return lines
