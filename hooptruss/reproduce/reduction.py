"""`cosim reproduce --only reduction`: what the static correction and the hub recoil change.

The coupled model departs from the paper's hybrid-coordinate reduction in two
ways (docs/structure.md): the truncated modes' quasi-static response is kept
(static correction) and the hub is free to translate (recoil). Both are
switches of the structure and attitude components, so the paper's reduction
("before": ``recoil = false``, ``static_correction = false``) and ours
("after", the defaults) run side by side here, on the paper's scenario, with
the reason for each change. Every number is computed by the same code that
the co-simulation runs; the full FE of the free spacecraft
(:mod:`hooptruss.spacecraft_fe`) is the yardstick where there is one.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

__all__ = ["run", "report", "MODELS"]

#: The two models compared: component parameters for structure and attitude.
MODELS: dict[str, dict[str, dict[str, Any]]] = {
    "paper_reduction": {"structure": {"recoil": False, "static_correction": False},
                        "attitude": {"recoil": False}},
    "corrected": {"structure": {}, "attitude": {}},
}
T_UNCONTROLLED = 600.0
T_CONTROLLED = 2.0


def _modal(model: str) -> dict[str, Any]:
    from components.attitude import coupling_data
    from components.controller import (PDController, SlidingModeController, linearized_plant, loop_margins,
                                       pid_continuous, smc_linear)
    from components.structure.coupling import modal_model
    from components.structure.reduction import coupled_modes, free_flying_frequencies

    recoil = model == "corrected"
    cd = coupling_data(recoil=recoil)
    mm = modal_model()
    cm = coupled_modes(mm, recoil, recoil)
    plant = linearized_plant(cd.J, cd.delta, cd.omega)
    margins = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, C in (("pd", pid_continuous(PDController().gains())),
                        ("smc_sat", smc_linear(SlidingModeController(J=list(cd.J_eff.ravel())).gains()))):
            m = [loop_margins(plant, C, a, delay=0.5e-3) for a in range(3)]
            margins[name] = {"gain_margin_dB": [float(x["gain_margin_dB"]) for x in m],
                             "phase_margin_deg": [float(x["phase_margin_deg"]) for x in m]}
    return {
        "coordinate_frequencies_hz": [float(v) for v in cm.omega / (2 * np.pi)],
        "free_flying_frequencies_hz": [float(v) for v in free_flying_frequencies(mm, recoil=recoil)
                                       / (2 * np.pi)],
        "effective_inertia_eigenvalues_kg_m2": [float(v) for v in np.linalg.eigvalsh(cd.J_eff)],
        "margins": margins,
    }


def _static(model: str) -> dict[str, Any]:
    from components.structure.coupling import modal_model
    from components.structure.reduction import coupled_modes

    from ..spacecraft_fe import paper_steady_temperatures

    recoil = model == "corrected"
    cm = coupled_modes(modal_model(), recoil, recoil)
    T = paper_steady_temperatures(60.0)
    alpha, T_ref = 1e-8, 330.0
    q = cm.modal_thermal_force(*T, T_ref, alpha) / cm.omega**2      # static modal state
    u, _ = cm.node_displacements(q, *T, T_ref, alpha)
    theta_res, _ = cm.residual_offsets(*T, T_ref, alpha)
    theta = -cm.J_inv @ (cm.delta.T @ q) + theta_res                # zero momentum, rigid J
    return {"node9_displacement_m": [float(v) for v in u[8]],
            "max_node_displacement_m": float(np.linalg.norm(u, axis=1).max()),
            "quasi_static_attitude_deg": [float(v) for v in np.degrees(theta)]}


def _exact_static() -> dict[str, Any]:
    from ..spacecraft_fe import paper_steady_temperatures, static_thermal_response

    st = static_thermal_response(*paper_steady_temperatures(60.0), T_ref=330.0, alpha_T=1e-8)
    u = np.asarray(st.u_rel).reshape(-1, 6)[:32, :3]  # relative to the hub, truss nodes
    att = st.attitude_deg
    return {"node9_displacement_m": [float(v) for v in u[8]],
            "max_node_displacement_m": float(np.linalg.norm(u, axis=1).max()),
            "quasi_static_attitude_deg": [float(v) for v in att]}


def _runs(model: str) -> dict[str, Any]:
    from ..reference import run_reference

    p = MODELS[model]
    un = run_reference(T_UNCONTROLLED, None, structure=p["structure"], attitude=p["attitude"], t_segment=1.0)
    co = run_reference(T_CONTROLLED, "smc", structure=p["structure"], attitude=p["attitude"])
    err = np.degrees(np.abs(co.euler))
    return {"uncontrolled_peak_attitude_deg": [float(v) for v in np.degrees(np.abs(un.euler)).max(axis=0)],
            "uncontrolled_angular_momentum_drift_rel": un.momentum_drift()[1],
            "controlled_peak_attitude_deg": [float(v) for v in err.max(axis=0)],
            "controlled_max_torque_Nm": [float(v) for v in np.abs(co.Tc).max(axis=0)]}


def run(section: str = "reduction") -> dict[str, Any]:
    """Both models on the paper's scenario; the ``reduction`` JSON object."""
    out: dict[str, Any] = {"models": {k: {"structure": v["structure"], "attitude": v["attitude"]}
                                      for k, v in MODELS.items()}}
    for model in MODELS:
        out[model] = {**_modal(model), **_static(model), **_runs(model)}
    out["full_fe"] = _exact_static()
    from ..spacecraft_fe import free_free_modes

    out["full_fe"]["free_flying_frequencies_hz"] = [float(v) for v in
                                                    free_free_modes(3).omega[:3] / (2 * np.pi)]
    return out


def _v(x: list[float], fmt: str = "{:.3g}") -> str:
    return ", ".join(fmt.format(v) for v in x)


def report(section: str, r: dict[str, Any]) -> list[str]:
    """Markdown: before (the paper's reduction) and after (static correction and recoil), and why."""
    b, a, f = r["paper_reduction"], r["corrected"], r["full_fe"]
    rows = [
        ("first 3 free-flying elastic frequencies (Hz)", _v(b["free_flying_frequencies_hz"][:3], "{:.4f}"),
         _v(a["free_flying_frequencies_hz"][:3], "{:.4f}"), _v(f["free_flying_frequencies_hz"], "{:.4f}"),
         "the paper pins the system mass centre to the hub: no recoil, frequencies up to 31 % off"),
        ("frequencies of the integrated coordinates (Hz)", _v(b["coordinate_frequencies_hz"], "{:.4f}"),
         _v(a["coordinate_frequencies_hz"], "{:.4f}"), "-",
         "clamped modes (Table 2) against recoil modes of the antenna on a hub free to translate"),
        ("effective inertia J - delta^T delta, eigenvalues (kg m2)", _v(b["effective_inertia_eigenvalues_kg_m2"], "{:.1f}"),
         _v(a["effective_inertia_eigenvalues_kg_m2"], "{:.1f}"), "-",
         "with recoil more of the antenna's mass moves with its modes; the controller's J changes with it"),
        ("node 9 static displacement, alpha_T 1e-8 (um)", _v([1e6 * v for v in b["node9_displacement_m"]]),
         _v([1e6 * v for v in a["node9_displacement_m"]]), _v([1e6 * v for v in f["node9_displacement_m"]]),
         "three modes miss most of the static thermal deformation; the static correction restores it"),
        ("largest static nodal displacement (um)", f"{1e6 * b['max_node_displacement_m']:.3g}",
         f"{1e6 * a['max_node_displacement_m']:.3g}", f"{1e6 * f['max_node_displacement_m']:.3g}", "same"),
        ("quasi-static attitude offset, roll, pitch, yaw (deg)", _v(b["quasi_static_attitude_deg"]),
         _v(a["quasi_static_attitude_deg"]), _v(f["quasi_static_attitude_deg"]),
         "the hub turns with the momentum of the whole deformation, not only the kept modes'"),
        (f"uncontrolled peak attitude over {T_UNCONTROLLED:g} s (deg)", _v(b["uncontrolled_peak_attitude_deg"]),
         _v(a["uncontrolled_peak_attitude_deg"]), "-", "bounded in both (momentum conserved); larger with the correction"),
        ("uncontrolled angular momentum drift (relative)", f"{b['uncontrolled_angular_momentum_drift_rel']:.1e}",
         f"{a['uncontrolled_angular_momentum_drift_rel']:.1e}", "-", "both conserve it"),
        (f"controlled peak attitude error, {T_CONTROLLED:g} s (deg)", _v(b["controlled_peak_attitude_deg"]),
         _v(a["controlled_peak_attitude_deg"]), "-", "the controller holds the hub against the quasi-static rotation"),
        (f"controlled max torque per axis, {T_CONTROLLED:g} s (N m)", _v(b["controlled_max_torque_Nm"]),
         _v(a["controlled_max_torque_Nm"]), "-", "far inside the 0.03 N m wheels in both"),
        ("PD gain margins, 1/2 sample delay (dB)", _v(b["margins"]["pd"]["gain_margin_dB"], "{:.1f}"),
         _v(a["margins"]["pd"]["gain_margin_dB"], "{:.1f}"), "-", "the plant's effective inertia is lower"),
        ("linearised SMC gain margins (dB)", _v(b["margins"]["smc_sat"]["gain_margin_dB"], "{:.1f}"),
         _v(a["margins"]["smc_sat"]["gain_margin_dB"], "{:.1f}"), "-", "same"),
    ]
    lines = [
        "### What the static correction and the hub recoil change",
        "",
        "The paper's reduction (hub-pinned clamped modes, modal displacements only) beside the",
        "coupled model as it runs by default (recoil modes, static correction), on the paper's",
        "scenario; the full FE of the free spacecraft (hub + boom + truss) where it applies",
        "(docs/structure.md).",
        "",
        "| quantity | paper's reduction (before) | corrected (after) | full FE | why |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {q} | {x} | {y} | {z} | {w} |" for q, x, y, z, w in rows]
    return lines
