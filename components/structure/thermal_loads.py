"""Thermal loads of the hoop truss (paper eq. 19-21) as global nodal loads.

Each beam carries a mean temperature ``T_mean`` and the amplitudes ``T_y``, ``T_z``
of the ``cos(phi)`` perturbation along its local ``ey``, ``ez`` axes
(:mod:`components.structure.geometry`), uniform along the beam. Each element of
the beam gets the work-equivalent loads of :func:`components.structure.beam.thermal_load_local`:
the axial force ``E A alpha_T (T_mean - T0)`` (eq. 19) and the thermal end
moments ``E I alpha_T T / R`` (eq. 20-21). The loads are linear in the
temperatures, so they are kept as three sparse maps (one column per beam).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .beam import thermal_load_local
from .fem import FEModel, element_dofs

__all__ = ["thermal_load_matrices", "thermal_load"]


def thermal_load_matrices(model: FEModel) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """Linear maps from per-beam temperatures to global nodal loads (eq. 19-21).

    ``P = alpha_T * (B_mean @ (T_mean - T0) + B_y @ T_y + B_z @ T_z)``: columns are
    the global nodal loads of a unit (1 K, with ``alpha_T = 1``) value on one
    beam, applied to every element of that beam (the temperatures are uniform
    along a beam).

    Returns
    -------
    B_mean, B_y, B_z : scipy.sparse.csr_matrix (n_dof, n_beams)
    """
    mesh = model.mesh
    ne = mesh.n_elements
    nb = mesh.truss.n_beams
    one = np.ones(ne)
    zero = np.zeros(ne)
    dofs = element_dofs(mesh.elements)
    T = mesh.frames  # (ne, 3, 3), rows = local axes
    out = []
    for a, b, c in ((one, zero, zero), (zero, one, zero), (zero, zero, one)):
        fl = thermal_load_local(model.material.E, model.section, 1.0, a, b, c)  # (ne, 12)
        fg = np.einsum("eji,ebj->ebi", T, fl.reshape(ne, 4, 3)).reshape(ne, 12)  # T^T f
        rows = dofs.ravel()
        cols = np.repeat(mesh.element_beam, 12)
        out.append(sp.coo_matrix((fg.ravel(), (rows, cols)), shape=(mesh.n_dof, nb)).tocsr())
    return out[0], out[1], out[2]


def thermal_load(model: FEModel, T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                 T_ref: float, alpha_T: float) -> np.ndarray:
    """Global nodal thermal load vector ``P`` of eq. (19)-(21).

    Parameters
    ----------
    model : FEModel
    T_mean, T_y, T_z : array (n_beams,)
        Per-beam mean temperature and perturbation amplitudes along the local
        ``ey``, ``ez`` axes (K).
    T_ref : float
        Stress-free temperature T0 (K).
    alpha_T : float
        Thermal expansion coefficient (1/K).

    Returns
    -------
    ndarray (n_dof,)
    """
    nb = model.mesh.truss.n_beams
    T_mean, T_y, T_z = (np.broadcast_to(np.asarray(a, dtype=float), (nb,)) for a in (T_mean, T_y, T_z))
    bm, by, bz = thermal_load_matrices(model)
    return alpha_T * (bm @ (T_mean - T_ref) + by @ T_y + bz @ T_z)
