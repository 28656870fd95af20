"""Two-node 12-DOF 3D Euler-Bernoulli frame element (paper eq. 15-16).

Degrees of freedom, per node and in this order: ``ux, uy, uz, rx, ry, rz``
(three translations, three small rotations); an element's 12 DOFs are node
``i``'s six followed by node ``j``'s six.

Local frame: the rows ``ex, ey, ez`` of :mod:`components.structure.geometry`
(``ex`` from node i to node j). In the local frame

* axial: ``u`` along ``ex``, stiffness ``EA/L``;
* torsion: ``rx``, stiffness ``GJ/L`` with ``G = E / (2 (1 + nu))``;
* bending in the x-y plane: ``v = uy`` with ``rz = dv/dx``, stiffness ``E Iz``;
* bending in the x-z plane: ``w = uz`` with ``ry = -dw/dx``, stiffness ``E Iy``.

The mass matrix is the consistent one (cubic Hermite shape functions for
bending, linear for axial and torsion, torsional rotary inertia ``rho Ip``
included, bending rotary inertia neglected as in Euler-Bernoulli theory). The
thermal load vector of eq. (19)-(21) is the work-equivalent nodal load of a
uniform thermal strain and a uniform thermal curvature.

Every function takes arrays of element properties and returns stacked
``(n_elements, 12, 12)`` or ``(n_elements, 12)`` arrays, so a whole mesh is
handled in a few numpy operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..spacecraft import STEEL, TUBE

__all__ = [
    "TubeSection",
    "Material",
    "tube_section",
    "local_stiffness",
    "local_mass",
    "transformation",
    "global_matrices",
    "thermal_load_local",
]


@dataclass(frozen=True)
class TubeSection:
    """Section properties of a circular tube.

    Attributes
    ----------
    r_outer, r_inner : float
        Radii (m).
    A : float
        Area ``pi (R^2 - r^2)`` (m^2).
    I : float
        Second moment of area about either section axis ``pi/4 (R^4 - r^4)`` (m^4);
        ``Iy = Iz = I``.
    J : float
        Torsion constant ``2 I`` (exact for a circular tube, m^4).
    Ip : float
        Polar moment ``Iy + Iz = 2 I`` (m^4), for the torsional rotary inertia.
    """

    r_outer: float
    r_inner: float
    A: float
    I: float
    J: float
    Ip: float


@dataclass(frozen=True)
class Material:
    """Linear elastic isotropic material.

    Attributes
    ----------
    E : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio.
    rho : float
        Density (kg/m^3).
    """

    E: float = STEEL.E
    nu: float = STEEL.nu
    rho: float = STEEL.rho

    def __post_init__(self) -> None:
        if not (np.isfinite(self.E) and self.E > 0):
            raise ParameterError(f"material.E = {self.E!r}: expected a Young's modulus > 0 (Pa)")
        if not (np.isfinite(self.rho) and self.rho > 0):
            raise ParameterError(f"material.rho = {self.rho!r}: expected a density > 0 (kg/m3)")
        if not (np.isfinite(self.nu) and -1.0 < self.nu < 0.5):
            raise ParameterError(f"material.nu = {self.nu!r}: expected a Poisson ratio in (-1, 0.5)")

    @property
    def G(self) -> float:
        """Shear modulus ``E / (2 (1 + nu))`` (Pa)."""
        return self.E / (2.0 * (1.0 + self.nu))


def tube_section(r_outer: float = TUBE.r_outer, r_inner: float = TUBE.r_inner) -> TubeSection:
    """Section of a thin-walled tube (paper Table 1 and 4: R = 9.733 mm, r = 9.53 mm).

    Raises
    ------
    ParameterError
        If a radius is not positive or the inner radius is not below the outer one.
    """
    if not (np.isfinite(r_outer) and r_outer > 0):
        raise ParameterError(f"section.r_outer = {r_outer!r}: expected an outer radius > 0 (m)")
    if not (np.isfinite(r_inner) and r_inner > 0):
        raise ParameterError(f"section.r_inner = {r_inner!r}: expected an inner radius > 0 (m)")
    if r_inner >= r_outer:
        raise ParameterError(
            f"section.r_inner = {r_inner!r}: expected an inner radius below r_outer = {r_outer!r} (m)"
        )
    A = np.pi * (r_outer**2 - r_inner**2)
    I = np.pi / 4.0 * (r_outer**4 - r_inner**4)
    return TubeSection(float(r_outer), float(r_inner), float(A), float(I), float(2 * I), float(2 * I))


def _bending_blocks(L: np.ndarray):
    """Hermite stiffness (times L^3/EI) and mass (times 420/(rho A L)) 4x4 blocks.

    For the x-y plane, DOFs ``(v_i, rz_i, v_j, rz_j)``.
    """
    n = L.shape[0]
    k = np.empty((n, 4, 4))
    m = np.empty((n, 4, 4))
    L2 = L * L
    k[:, 0] = np.column_stack([12 + 0 * L, 6 * L, -12 + 0 * L, 6 * L])
    k[:, 1] = np.column_stack([6 * L, 4 * L2, -6 * L, 2 * L2])
    k[:, 2] = np.column_stack([-12 + 0 * L, -6 * L, 12 + 0 * L, -6 * L])
    k[:, 3] = np.column_stack([6 * L, 2 * L2, -6 * L, 4 * L2])
    m[:, 0] = np.column_stack([156 + 0 * L, 22 * L, 54 + 0 * L, -13 * L])
    m[:, 1] = np.column_stack([22 * L, 4 * L2, 13 * L, -3 * L2])
    m[:, 2] = np.column_stack([54 + 0 * L, 13 * L, 156 + 0 * L, -22 * L])
    m[:, 3] = np.column_stack([-13 * L, -3 * L2, -22 * L, 4 * L2])
    return k, m


_XY = np.array([1, 5, 7, 11])  # v, rz at i and j
_XZ = np.array([2, 4, 8, 10])  # w, ry at i and j
_FLIP = np.array([1.0, -1.0, 1.0, -1.0])  # ry = -dw/dx: flip the rotation DOFs of the x-y block


def local_stiffness(L: np.ndarray, E: float, G: float, A: float, Iy: float, Iz: float,
                    J: float) -> np.ndarray:
    """Local stiffness matrices of frame elements.

    Parameters
    ----------
    L : array (n,)
        Element lengths (m).
    E, G : float
        Young's and shear moduli (Pa).
    A, Iy, Iz, J : float
        Area, second moments about local y and z, torsion constant.

    Returns
    -------
    ndarray (n, 12, 12)
    """
    L = np.atleast_1d(np.asarray(L, dtype=float))
    n = L.shape[0]
    k = np.zeros((n, 12, 12))
    ea = E * A / L
    gj = G * J / L
    for a, b, s in ((0, 0, 1), (0, 6, -1), (6, 0, -1), (6, 6, 1)):
        k[:, a, b] = s * ea
        k[:, a + 3, b + 3] = s * gj
    kb, _ = _bending_blocks(L)
    L3 = (L**3)[:, None, None]
    k[:, _XY[:, None], _XY[None, :]] = E * Iz * kb / L3
    flip = np.outer(_FLIP, _FLIP)
    k[:, _XZ[:, None], _XZ[None, :]] = E * Iy * kb * flip / L3
    return k


def local_mass(L: np.ndarray, rho: float, A: float, Ip: float) -> np.ndarray:
    """Consistent local mass matrices of frame elements.

    Parameters
    ----------
    L : array (n,)
        Element lengths (m).
    rho : float
        Density (kg/m^3).
    A, Ip : float
        Area and polar moment of the section (torsional rotary inertia ``rho Ip``).

    Returns
    -------
    ndarray (n, 12, 12)
    """
    L = np.atleast_1d(np.asarray(L, dtype=float))
    n = L.shape[0]
    m = np.zeros((n, 12, 12))
    mt = rho * A * L
    mr = rho * Ip * L
    for a, b, c in ((0, 0, 2), (0, 6, 1), (6, 0, 1), (6, 6, 2)):
        m[:, a, b] = c * mt / 6.0
        m[:, a + 3, b + 3] = c * mr / 6.0
    _, mb = _bending_blocks(L)
    s = (mt / 420.0)[:, None, None]
    m[:, _XY[:, None], _XY[None, :]] = mb * s
    m[:, _XZ[:, None], _XZ[None, :]] = mb * np.outer(_FLIP, _FLIP) * s
    return m


def transformation(frames: np.ndarray) -> np.ndarray:
    """Global-to-local transformation lambda of eq. (16).

    Parameters
    ----------
    frames : array (n, 3, 3)
        Rows ``ex, ey, ez`` of each element's local frame in global coordinates.

    Returns
    -------
    ndarray (n, 12, 12)
        Block-diagonal ``T`` with four copies of the frame, so that
        ``d_local = T d_global`` and ``K_global = T^T K_local T``.
    """
    frames = np.asarray(frames, dtype=float).reshape(-1, 3, 3)
    t = np.zeros((frames.shape[0], 12, 12))
    for b in range(4):
        t[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = frames
    return t


def global_matrices(L: np.ndarray, frames: np.ndarray, material: Material,
                    section: TubeSection) -> tuple[np.ndarray, np.ndarray]:
    """Element stiffness and mass matrices in global coordinates.

    Returns
    -------
    k, m : ndarray (n, 12, 12)
        ``T^T k_local T`` and ``T^T m_local T``.
    """
    t = transformation(frames)
    kl = local_stiffness(L, material.E, material.G, section.A, section.I, section.I, section.J)
    ml = local_mass(L, material.rho, section.A, section.Ip)
    k = np.einsum("eji,ejk,ekl->eil", t, kl, t, optimize=True)
    m = np.einsum("eji,ejk,ekl->eil", t, ml, t, optimize=True)
    return k, m


def thermal_load_local(E: float, section: TubeSection, alpha_T: float, dT_mean: np.ndarray,
                       T_y: np.ndarray, T_z: np.ndarray) -> np.ndarray:
    """Work-equivalent thermal nodal loads of frame elements, local frame (eq. 19-21).

    The temperature over the tube wall is ``T = Tbar + T_y cos(phi_y) + T_z cos(phi_z)``
    where ``cos(phi_y) = y / R`` and ``cos(phi_z) = z / R`` on the wall. The free
    thermal strain ``alpha_T (T - T0)`` then has a uniform part
    ``alpha_T (Tbar - T0)`` (axial force ``N_T = E A alpha_T (Tbar - T0)``, eq. 19)
    and a linear part. The hot side expands, so a positive ``T_y`` makes the
    beam curve away from ``+ey``: free curvature ``d2v/dx2 = -alpha_T T_y / R``;
    likewise ``d2w/dx2 = -alpha_T T_z / R``. The work-equivalent loads are the
    end moments ``E I alpha_T T / R`` (eq. 20-21), equal and opposite at the two
    ends, and the end forces ``-N_T, +N_T`` along ``ex``.

    Parameters
    ----------
    E : float
        Young's modulus (Pa).
    section : TubeSection
    alpha_T : float
        Thermal expansion coefficient (1/K).
    dT_mean : array (n,)
        Mean temperature minus the stress-free temperature, ``Tbar - T0`` (K).
    T_y, T_z : array (n,)
        Perturbation amplitudes along the local ``ey`` and ``ez`` axes (K).

    Returns
    -------
    ndarray (n, 12)
        Local nodal loads (forces N, moments N m), DOF order of the module docstring.
    """
    dT_mean = np.atleast_1d(np.asarray(dT_mean, dtype=float))
    T_y = np.broadcast_to(np.asarray(T_y, dtype=float), dT_mean.shape)
    T_z = np.broadcast_to(np.asarray(T_z, dtype=float), dT_mean.shape)
    f = np.zeros((dT_mean.shape[0], 12))
    nt = E * section.A * alpha_T * dT_mean  # eq. (19)
    f[:, 0] = -nt
    f[:, 6] = nt
    # x-y plane: free curvature kappa = -alpha T_y / R, load E Iz kappa * integral(N'') over
    # (v_i, rz_i, v_j, rz_j) = E Iz kappa * (0, -1, 0, 1)
    kz = -alpha_T * T_y / section.r_outer
    f[:, 5] = -E * section.I * kz
    f[:, 11] = E * section.I * kz
    # x-z plane, ry = -dw/dx: E Iy kappa * (0, +1, 0, -1) over (w_i, ry_i, w_j, ry_j)
    ky = -alpha_T * T_z / section.r_outer
    f[:, 4] = E * section.I * ky
    f[:, 10] = -E * section.I * ky
    return f
