"""Finite-element model of a hoop truss: mesh, sparse assembly, constraints, modes.

The mesh is built from a :class:`~components.structure.geometry.HoopTruss`:
every beam is split into ``elements_per_beam`` equal frame elements (paper
eq. 15-16, element of :mod:`components.structure.beam`). Node numbering: the
``2N`` truss nodes first, in the order of the geometry (paper node ``k`` is
index ``k-1``), then the interior nodes of beam 0, beam 1, ... so a DOF vector
restricted to its first ``6 * 2N`` entries is the truss-node displacement.
DOF ``6 * node + c`` with ``c`` in ``ux, uy, uz, rx, ry, rz`` (global frame).

Modal analysis solves ``K phi = w^2 M phi`` on the free DOFs (all six DOFs of
every clamped node removed; the paper's nodes 1 and 17 by default) and returns
mass-normalised modes expanded to the full DOF vector (zeros at clamped DOFs).
Small models use dense ``scipy.linalg.eigh``; large ones sparse shift-invert
Lanczos (``scipy.sparse.linalg.eigsh``). Both are followed by one inverse
iteration and a Rayleigh-Ritz projection of the shift-inverted operator, which
makes the modes M-orthonormal to round-off (repeated frequencies included) and
keeps the low frequencies of very flexible rings accurate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..blas_threads import blas_threads
from ..errors import ParameterError
from .beam import Material, TubeSection, global_matrices, tube_section
from .geometry import HoopTruss, beam_frame

__all__ = [
    "FrameMesh",
    "FEModel",
    "ModalResult",
    "build_mesh",
    "straight_beam",
    "build_model",
    "modal_analysis",
    "mode_labels",
    "element_dofs",
    "DENSE_LIMIT",
]

#: Free-DOF count up to which :func:`modal_analysis` uses a dense eigensolver by default.
DENSE_LIMIT = 1500


@dataclass(frozen=True)
class FrameMesh:
    """Frame-element mesh of a hoop truss.

    Attributes
    ----------
    truss : HoopTruss
        The geometry the mesh was built from.
    elements_per_beam : int
    nodes : ndarray (n_nodes, 3)
        Truss nodes first (``truss.n_nodes`` of them), then interior nodes.
    elements : ndarray (n_elements, 2) of int
        Node indices of each element; elements of beam ``b`` are
        ``b * elements_per_beam ... (b + 1) * elements_per_beam - 1``, from node i to j.
    element_beam : ndarray (n_elements,) of int
        Parent beam of every element.
    frames : ndarray (n_elements, 3, 3)
        Local frame (rows ex, ey, ez) of every element (that of its beam).
    lengths : ndarray (n_elements,)
    """

    truss: HoopTruss
    elements_per_beam: int
    nodes: np.ndarray
    elements: np.ndarray
    element_beam: np.ndarray
    frames: np.ndarray
    lengths: np.ndarray

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_dof(self) -> int:
        return 6 * self.nodes.shape[0]

    @property
    def n_elements(self) -> int:
        return self.elements.shape[0]

    def fixed_dofs(self) -> np.ndarray:
        """All six DOFs of every clamped truss node (sorted)."""
        c = np.asarray(self.truss.clamped, dtype=int)
        return np.sort((6 * c[:, None] + np.arange(6)[None, :]).ravel())

    def free_dofs(self) -> np.ndarray:
        """DOFs not clamped (sorted)."""
        mask = np.ones(self.n_dof, dtype=bool)
        mask[self.fixed_dofs()] = False
        return np.flatnonzero(mask)


def build_mesh(truss: HoopTruss, elements_per_beam: int = 1) -> FrameMesh:
    """Split every beam of ``truss`` into ``elements_per_beam`` equal elements.

    Raises
    ------
    ParameterError
        If ``elements_per_beam`` is not an integer >= 1.
    """
    if not isinstance(elements_per_beam, (int, np.integer)) or elements_per_beam < 1:
        raise ParameterError(
            f"mesh.elements_per_beam = {elements_per_beam!r}: expected an integer >= 1"
        )
    ne = int(elements_per_beam)
    nb = truss.n_beams
    n0 = truss.n_nodes
    pi = truss.nodes[truss.beams[:, 0]]
    pj = truss.nodes[truss.beams[:, 1]]
    if ne > 1:
        s = np.arange(1, ne) / ne  # interior stations
        interior = pi[:, None, :] + s[None, :, None] * (pj - pi)[:, None, :]  # (nb, ne-1, 3)
        nodes = np.vstack([truss.nodes, interior.reshape(-1, 3)])
        ids = n0 + np.arange(nb * (ne - 1)).reshape(nb, ne - 1)
        chain = np.column_stack([truss.beams[:, 0], ids, truss.beams[:, 1]])  # (nb, ne+1)
    else:
        nodes = truss.nodes.copy()
        chain = truss.beams.copy()
    elements = np.stack([chain[:, :-1], chain[:, 1:]], axis=-1).reshape(-1, 2)
    element_beam = np.repeat(np.arange(nb), ne)
    frames = np.repeat(truss.frames, ne, axis=0)
    lengths = np.repeat(truss.lengths / ne, ne)
    return FrameMesh(truss, ne, nodes, elements.astype(int), element_beam, frames, lengths)


def straight_beam(p0: np.ndarray = (0.0, 0.0, 0.0), p1: np.ndarray = (1.0, 0.0, 0.0),
                  clamped: tuple[int, ...] = (1,)) -> HoopTruss:
    """A single beam from ``p0`` to ``p1`` as a one-beam "truss" (for verification).

    Parameters
    ----------
    p0, p1 : array (3,)
        End points (m); the local frame follows the geometry convention.
    clamped : tuple of int
        1-based clamped ends: ``(1,)`` a cantilever clamped at ``p0``, ``()`` free-free.

    Returns
    -------
    HoopTruss
        With ``n_bays = 0`` (not a ring: :func:`mode_labels` does not apply).
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    bad = [c for c in clamped if c not in (1, 2)]
    if bad:
        raise ParameterError(f"straight_beam.clamped: node(s) {bad} do not exist; nodes are 1, 2")
    L = float(np.linalg.norm(p1 - p0))
    if not L > 0:
        raise ParameterError("straight_beam: expected distinct end points")
    return HoopTruss(0, L, 0.0, 0.0, np.vstack([p0, p1]), np.array([[0, 1]]), np.array([0]),
                     beam_frame(p0, p1)[None], np.array([L]), tuple(int(c) - 1 for c in clamped))


@dataclass(frozen=True)
class FEModel:
    """Assembled finite-element model.

    Attributes
    ----------
    mesh : FrameMesh
    material : Material
    section : TubeSection
    K, M : scipy.sparse.csr_matrix (n_dof, n_dof)
        Global stiffness and consistent mass matrices, unconstrained.
    """

    mesh: FrameMesh
    material: Material
    section: TubeSection
    K: sp.csr_matrix
    M: sp.csr_matrix

    def mass(self) -> float:
        """Total mass from the mass matrix (rigid translation along x), kg."""
        t = np.zeros(self.mesh.n_dof)
        t[0::6] = 1.0
        return float(t @ (self.M @ t))


def element_dofs(elements: np.ndarray) -> np.ndarray:
    """Global DOF indices ``(n_elements, 12)`` of elements given by their node pairs."""
    base = 6 * elements  # (n, 2)
    return np.concatenate([base[:, :1] + np.arange(6), base[:, 1:] + np.arange(6)], axis=1)


def build_model(truss: HoopTruss, elements_per_beam: int = 1, material: Material | None = None,
                section: TubeSection | None = None) -> FEModel:
    """Mesh and assemble the sparse global ``K`` and ``M`` of eq. (15).

    Parameters
    ----------
    truss : HoopTruss
    elements_per_beam : int
    material : Material, optional
        Default: steel of Table 1 (E 210 GPa, nu 0.3, rho 7860 kg/m3).
    section : TubeSection, optional
        Default: the tube of Table 4 (R 9.733 mm, r 9.53 mm).

    Returns
    -------
    FEModel
    """
    material = material or Material()
    section = section or tube_section()
    mesh = build_mesh(truss, elements_per_beam)
    ke, me = global_matrices(mesh.lengths, mesh.frames, material, section)
    dofs = element_dofs(mesh.elements)
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    n = mesh.n_dof
    K = sp.coo_matrix((ke.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    M = sp.coo_matrix((me.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    # remove assembly round-off asymmetry (element matrices are symmetric to round-off)
    K = ((K + K.T) * 0.5).tocsr()
    M = ((M + M.T) * 0.5).tocsr()
    return FEModel(mesh, material, section, K, M)


@dataclass(frozen=True)
class ModalResult:
    """Modes of a finite-element model.

    Attributes
    ----------
    omega : ndarray (n_modes,)
        Circular frequencies (rad/s), ascending; rigid-body modes give ~0.
    Phi : ndarray (n_dof, n_modes)
        Mass-normalised mode shapes (``Phi^T M Phi = I``), full DOF vector with
        zeros at the constrained DOFs.
    constrained : bool
        Whether the clamped DOFs were removed.
    """

    omega: np.ndarray
    Phi: np.ndarray
    constrained: bool

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)


@blas_threads()  # BLAS threads limited inside (COSIM_BLAS_THREADS, components.blas_threads)
def modal_analysis(model: FEModel, n_modes: int = 6, constrained: bool = True,
                   method: str = "auto", sigma: float | None = None) -> ModalResult:
    """Lowest ``n_modes`` modes of ``K phi = w^2 M phi`` (eq. 15 without P).

    Parameters
    ----------
    model : FEModel
    n_modes : int
        Number of modes (>= 1, at most the number of free DOFs; at most
        ``n_free - 1`` for the sparse solver).
    constrained : bool
        Remove the clamped DOFs of the truss (paper: nodes 1 and 17). With
        ``False`` the free-free structure is analysed (six rigid-body modes).
    method : {'auto', 'dense', 'sparse'}
        ``'auto'``: dense up to :data:`DENSE_LIMIT` free DOFs, else sparse.
    sigma : float, optional
        Shift for the sparse shift-invert solver (rad^2/s^2). Default 0 for a
        constrained model, a small negative value for a free-free one (so that
        ``K - sigma M`` stays positive definite).

    Returns
    -------
    ModalResult

    Raises
    ------
    ParameterError
        Bad ``n_modes`` or ``method``, or constrained modes asked for a model
        without clamped nodes.
    """
    mesh = model.mesh
    if method not in ("auto", "dense", "sparse"):
        raise ParameterError(f"modal.method = {method!r}: expected 'auto', 'dense' or 'sparse'")
    if constrained:
        if len(mesh.truss.clamped) == 0:
            raise ParameterError(
                "modal.constrained: the truss has no clamped node; give clamped nodes "
                "or ask for free-free modes (constrained=False)"
            )
        free = mesh.free_dofs()
    else:
        free = np.arange(mesh.n_dof)
    nf = free.size
    if not isinstance(n_modes, (int, np.integer)) or n_modes < 1 or n_modes > nf:
        raise ParameterError(
            f"modal.n_modes = {n_modes!r}: expected an integer in 1..{nf} (the number of free DOFs)"
        )
    Kf = model.K[free][:, free]
    Mf = model.M[free][:, free]
    if method == "auto":
        method = "dense" if nf <= DENSE_LIMIT else "sparse"
    if sigma is None:
        if constrained:
            sigma = 0.0
        else:
            # a shift well below the first elastic eigenvalue, scaled to the model, so that
            # K - sigma M is positive definite even with rigid-body modes
            sigma = -1e-6 * float(Kf.diagonal().mean() / Mf.diagonal().mean())
    # a few extra vectors make the wanted ones converge robustly
    k = min(nf - 1, n_modes + min(10, max(2, n_modes // 2)))
    lu = spla.splu((Kf - sigma * Mf).tocsc())
    if method == "dense" or k <= n_modes:
        k = min(nf, max(k, n_modes))
        _, v = sla.eigh(Kf.toarray(), Mf.toarray(), subset_by_index=[0, k - 1])
    else:
        op = spla.LinearOperator((nf, nf), matvec=lu.solve, dtype=float)
        _, v = spla.eigsh(Kf, k=k, M=Mf, sigma=sigma, which="LM", OPinv=op, tol=1e-12,
                          v0=np.ones(nf))
    # Rayleigh-Ritz on the shift-inverted operator S = (K - sigma M)^-1 M, on the basis
    # X = S V (one inverse iteration). Projecting S rather than K matters: for a flexible
    # ring the low modes move most elements almost rigidly, and v^T K v then loses ~1e-5
    # to cancellation, while S is applied through a backward-stable factorisation.
    # The result is exactly M-orthonormal and clean for repeated frequencies.
    x = lu.solve(np.asarray(Mf @ v))
    mx = np.asarray(Mf @ x)
    a = mx.T @ lu.solve(mx)
    b = x.T @ mx
    nu_, y = sla.eigh(0.5 * (a + a.T), 0.5 * (b + b.T))
    order = np.argsort(nu_)[::-1][:n_modes]  # largest 1/(w^2 - sigma) first
    w2 = sigma + 1.0 / nu_[order]
    v = x @ y[:, order]
    # deterministic signs: the largest-magnitude entry of each mode is positive
    idx = np.argmax(np.abs(v), axis=0)
    v = v * np.sign(v[idx, np.arange(v.shape[1])])
    phi = np.zeros((mesh.n_dof, n_modes))
    phi[free] = v
    omega = np.sqrt(np.clip(w2, 0.0, None))
    return ModalResult(omega, phi, bool(constrained))


def mode_labels(model: FEModel, Phi: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Label modes by how the truss wall moves (a simple, stated rule).

    The hoop truss is treated as a curved beam (the ring) whose cross-section
    is the wall of the truss: at every post ``k`` the top node ``k`` and the
    bottom node ``k + N`` form the section. Their translations are written in
    the post's cylindrical axes (radial ``e_r``, tangential ``e_t``, axial
    ``z``) and split into the in-phase part (mean of the two nodes: the
    section translates) and the anti-phase part (half-difference: the section
    rotates). The squared amplitudes, summed over the posts, are grouped as

    * ``'respiration'``: radial, in phase (in-plane bending of the ring: it breathes/ovalises);
    * ``'roll'``: tangential, in phase (the ring swings in its own plane);
    * ``'bend'``: axial, in or out of phase, and tangential out of phase (the
      section rotates about the radial axis): out-of-plane bending of the ring;
    * ``'torsion'``: radial, out of phase (the section rotates about the ring's
      tangent: torsion of the ring).

    The label is the largest share. Only the ``2N`` truss nodes enter, with
    equal weights (every post carries the same mass), so the labels do not
    depend on the beam subdivision.

    Parameters
    ----------
    model : FEModel
    Phi : ndarray (n_dof, n_modes)

    Returns
    -------
    labels : list of str
    shares : ndarray (n_modes, 4)
        Shares (respiration, bend, roll, torsion); each row sums to 1.
    """
    truss = model.mesh.truss
    N = truss.n_bays
    if N < 3:
        raise ParameterError("mode_labels: expected a hoop truss (>= 3 bays)")
    nodes = truss.nodes
    ang = np.arctan2(nodes[:N, 1], nodes[:N, 0])
    er = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(N)])
    et = np.column_stack([-np.sin(ang), np.cos(ang), np.zeros(N)])
    shares = np.zeros((Phi.shape[1], 4))
    for m in range(Phi.shape[1]):
        u = Phi[: 6 * truss.n_nodes, m].reshape(-1, 6)[:, :3]
        top, bot = u[:N], u[N:]
        avg, dif = 0.5 * (top + bot), 0.5 * (top - bot)
        ra, rd = np.einsum("ij,ij->i", avg, er), np.einsum("ij,ij->i", dif, er)
        ta, td = np.einsum("ij,ij->i", avg, et), np.einsum("ij,ij->i", dif, et)
        za, zd = avg[:, 2], dif[:, 2]
        e = np.array([np.sum(ra**2), np.sum(za**2 + zd**2 + td**2), np.sum(ta**2), np.sum(rd**2)])
        shares[m] = e / e.sum() if e.sum() > 0 else e
    names = ("respiration", "bend", "roll", "torsion")
    labels = [names[i] for i in np.argmax(shares, axis=1)]
    return labels, shares