"""The quasi-static deformation of a run's temperature history, from the full finite-element model.

An independent figure for the orbit scenario's largest node displacement: at every
recorded time, the static thermal deformation of the whole truss, ``K_c u = P(T(t))``,
solved on the full FE model of hub + rigid boom + truss
(:mod:`hooptruss.spacecraft_fe`; no modes, no truncation, no static correction), with the
recorded temperatures ``thermal.T_mean``, ``T_y``, ``T_z`` and the thermal load of
eq. (19)-(21). The displacement is the structure's ``u_nodes``'s: the translation of each
truss node relative to the hub (the hub master node fixed, so the clamped post does not
move; the boom is rigid), antenna frame, its vector norm per node. The structure's
``u_nodes`` in the static limit (``eta = Lambda^-1 Phi^T P`` with its static correction) is
the same ``K_c^-1 P`` (:mod:`components.structure.reduction`, section 1), so the
difference of the two maxima is the dynamics of the run: a start-up transient, or the
modes' response to loads that change within their periods.

The loads left out: the centrifugal load of the body rate (about 1e-3 rad/s under
sun-pointing: its deformation is some 1e-6 of the thermal one) and the inertial load of
the hub's angular acceleration. A validation of the modal model's static solution
(independent model), not a verification.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import scipy.linalg as sla

from components.spacecraft import STEEL, T_STRESS_FREE
from components.structure.thermal_loads import thermal_load_matrices

from .spacecraft_fe import SpacecraftFE, spacecraft_model

__all__ = ["quasi_static_node_displacements", "quasi_static_maximum", "recorded_temperatures"]


def quasi_static_node_displacements(T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                                    T_ref: float = T_STRESS_FREE, alpha_T: float = STEEL.alpha_T,
                                    sc: SpacecraftFE | None = None) -> np.ndarray:
    """Static truss-node translations relative to the hub for every row of a temperature history.

    Parameters
    ----------
    T_mean, T_y, T_z : array (n_times, n_beams) or (n_beams,)
        Per-beam temperatures (K), eq. (19)-(21).
    T_ref : float
        Stress-free temperature (K).
    alpha_T : float
        Thermal expansion coefficient (1/K).
    sc : SpacecraftFE, optional
        The FE model (default :func:`~hooptruss.spacecraft_fe.spacecraft_model` ()).

    Returns
    -------
    ndarray (n_times, 2N, 3)
        Translations (m) of the ``2N`` truss nodes, antenna frame, the hub fixed.
    """
    sc = sc or spacecraft_model()
    tm, ty, tz = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (T_mean, T_y, T_z))
    bm, by, bz = thermal_load_matrices(sc.fe)
    P = alpha_T * (bm @ (tm - T_ref).T + by @ ty.T + bz @ tz.T)        # (n_dof_truss, n_times)
    f = sc.T.T @ P
    nf = sc.n - 6                                                      # the hub master node fixed
    q = np.zeros((sc.n, P.shape[1]))
    q[:nf] = sla.cho_solve(sla.cho_factor(sc.K[:nf, :nf]), f[:nf])
    u = sc.T @ q                                                       # the truss DOFs, hub frame
    n_truss = sc.fe.mesh.truss.nodes.shape[0]
    dofs = 6 * np.arange(n_truss)[:, None] + np.arange(3)
    return np.moveaxis(u[dofs], -1, 0)


def recorded_temperatures(r: Any, n_beams: int, prefix: str = "thermal") -> tuple[np.ndarray, ...]:
    """The columns ``T_mean``, ``T_y``, ``T_z`` (each ``(n_times, n_beams)``) of a run's result."""
    return tuple(np.column_stack([r.column(f"{prefix}.{base}[{i}]") for i in range(1, n_beams + 1)])
                 for base in ("T_mean", "T_y", "T_z"))


def quasi_static_maximum(r: Any, structure: Mapping[str, Any] | None = None) -> dict[str, float]:
    """The largest quasi-static node displacement over a run's recorded temperature history.

    Parameters
    ----------
    r : RunResult
        A run of the orbit scenario (columns ``thermal.T_mean[i]`` etc., ``time``).
    structure : mapping, optional
        The structure's parameters in that run (``T_ref``, ``alpha_T``, the geometry and
        tube; absent ones take the component's defaults).

    Returns
    -------
    dict
        ``max_node_disp_m`` (the largest vector norm of a node's translation relative to the
        hub), ``time_s`` (when) and ``node`` (which, 1-based, the paper's numbering).
    """
    p = dict(structure or {})
    geometry = {k: p[k] for k in ("n_bays", "bay_width", "height", "r_outer", "r_inner", "E", "nu", "rho",
                                  "elements_per_beam", "hub_mass", "boom_length") if k in p}
    if "hub_inertia" in p:
        geometry["hub_inertia"] = np.asarray(p["hub_inertia"], dtype=float).reshape(3, 3)
    sc = spacecraft_model(**geometry)
    tm, ty, tz = recorded_temperatures(r, sc.fe.mesh.truss.n_beams)
    u = quasi_static_node_displacements(tm, ty, tz, float(p.get("T_ref", T_STRESS_FREE)),
                                        float(p.get("alpha_T", STEEL.alpha_T)), sc)
    norms = np.linalg.norm(u, axis=2)
    k, node = np.unravel_index(int(np.argmax(norms)), norms.shape)
    return {"max_node_disp_m": float(norms[k, node]), "time_s": float(r.time[k]), "node": int(node) + 1}
