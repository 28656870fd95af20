"""Full finite-element model of the free-flying spacecraft: hub + rigid boom + hoop truss.

An independent reference for :mod:`components.structure.reduction`: no modal
truncation, no hybrid coordinates. Only the truss stiffness and mass matrices
(:func:`components.structure.fem.build_model`) and the thermal load definition of
eq. (19)-(21) (:func:`components.structure.thermal_loads.thermal_load_matrices`)
are reused.

Model
-----
* The truss (paper Section 3.1), every DOF free except those of the clamped post
  (paper nodes 1 and 17).
* The hub: a rigid body with a 6-DOF master node at its mass centre
  ``r_h = (R + boom_length, 0, H/2)`` (antenna frame), mass ``m_h`` and inertia
  ``J_h`` (:class:`components.spacecraft.SpacecraftConfig`); nodal mass matrix
  ``diag(m_h I, J_h)``.
* The boom: rigid and massless. The six DOFs of each clamped node ``c`` follow
  the master: ``u_c = u_h + theta_h x (r_c - r_h)``, ``rot_c = theta_h``
  (rigid-link transformation ``u_truss = T q``, ``q = (u_free, u_h, theta_h)``).
* No other constraint: ``K = T^T K_truss T`` and ``M = T^T M_truss T + M_hub`` are
  free-free, with six rigid-body modes.

Static thermal response
-----------------------
The thermal loads of eq. (19)-(21) are self-equilibrated (per element an axial
force pair along the axis and equal and opposite end moments), so ``K q = f``
is solvable for the free body (``f`` is orthogonal to the rigid-body modes) and
needs no inertia relief: inertia relief balances a net external load by rigid
accelerations, and here the net load is zero. The solution is unique up to a
rigid motion; fixing the hub master node picks the one relative to the hub
(which equals the clamped-antenna solution ``K_c^-1 P``, the boom being rigid).
The rigid motion is then fixed by momentum: if the spacecraft starts at rest and
deforms slowly without external torque, linear and angular momentum stay zero,
so the first moments vanish, ``Gamma^T M (q_s + Gamma c) = 0`` (``Gamma``: the six
rigid-body modes). The rotation part of ``c`` is the quasi-static attitude
offset of the hub.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from components.spacecraft import SpacecraftConfig
from components.structure.beam import Material, tube_section
from components.structure.fem import FEModel, build_model
from components.structure.geometry import hoop_truss
from components.structure.thermal_loads import thermal_load_matrices
from components.thermal import TubeThermal, paper_lighting

__all__ = [
    "SpacecraftFE",
    "FreeFreeModes",
    "StaticThermal",
    "spacecraft_model",
    "rigid_modes",
    "free_free_modes",
    "paper_steady_temperatures",
    "static_thermal_response",
]


def _skew(r: np.ndarray) -> np.ndarray:
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True, eq=False)
class SpacecraftFE:
    """Free-free FE model of hub + boom + truss.

    Attributes
    ----------
    fe : FEModel
        The truss model (unconstrained matrices).
    K, M : ndarray (n, n)
        Free-free stiffness and mass in ``q = (truss free DOFs, hub u, hub theta)``.
    T : ndarray (n_dof_truss, n)
        ``u_truss = T q`` (rigid link of the clamped post to the hub).
    free : ndarray of int
        Truss DOFs kept as unknowns (all but the clamped post), order of ``q``.
    hub_position : ndarray (3,)
        Hub mass centre, antenna frame (m).
    hub_mass : float
    hub_inertia : ndarray (3, 3)
    """

    fe: FEModel
    K: np.ndarray
    M: np.ndarray
    T: np.ndarray
    free: np.ndarray
    hub_position: np.ndarray
    hub_mass: float
    hub_inertia: np.ndarray

    @property
    def n(self) -> int:
        """Number of DOFs."""
        return self.K.shape[0]

    @property
    def hub_dofs(self) -> np.ndarray:
        """Indices of the hub master node's ``ux uy uz rx ry rz`` in ``q``."""
        return np.arange(self.n - 6, self.n)

    def mass_properties(self) -> tuple[float, np.ndarray, np.ndarray]:
        """Total mass, mass centre and inertia about it, from ``M`` and rigid modes.

        Returns
        -------
        m : float
        c : ndarray (3,)
            Mass centre, antenna frame (m).
        J : ndarray (3, 3)
            Inertia about ``c`` (kg m^2).
        """
        G = rigid_modes(self, np.zeros(3))
        Mr = G.T @ self.M @ G
        m = float(np.trace(Mr[:3, :3]) / 3.0)
        s = Mr[:3, 3:]  # = -m [c]x
        c = -np.array([s[2, 1], s[0, 2], s[1, 0]]) / m
        Gc = rigid_modes(self, c)
        J = (Gc.T @ self.M @ Gc)[3:, 3:]
        return m, c, 0.5 * (J + J.T)


def spacecraft_model(n_bays: int = 16, bay_width: float = 2.0, height: float = 2.0,
                     r_outer: float = 9.733e-3, r_inner: float = 9.53e-3, E: float = 210e9,
                     nu: float = 0.3, rho: float = 7860.0, elements_per_beam: int = 1,
                     hub_mass: float = 100.0, hub_inertia: np.ndarray | None = None,
                     boom_length: float = 2.5) -> SpacecraftFE:
    """Assemble the free-free FE model of the spacecraft (module docstring).

    Parameters
    ----------
    n_bays, bay_width, height : int, float, float
        Truss geometry (paper: 16, 2 m, 2 m; nodes 1 and N+1 on the boom).
    r_outer, r_inner, E, nu, rho : float
        Tube and material (Tables 1 and 4).
    elements_per_beam : int
    hub_mass : float
        kg.
    hub_inertia : ndarray (3, 3), optional
        About the hub mass centre; default the box of :class:`SpacecraftConfig`
        scaled to ``hub_mass``.
    boom_length : float
        Clamped post to hub mass centre along x (m).

    Returns
    -------
    SpacecraftFE
    """
    cfg = SpacecraftConfig()
    jh = (cfg.hub_inertia * (hub_mass / cfg.hub_mass) if hub_inertia is None
          else np.asarray(hub_inertia, dtype=float).reshape(3, 3))
    truss = hoop_truss(n_bays, bay_width, height)
    fe = build_model(truss, elements_per_beam, Material(E, nu, rho), tube_section(r_outer, r_inner))
    rh = SpacecraftConfig(hub_mass, jh, boom_length).hub_position(truss.radius, truss.height)
    mesh = fe.mesh
    free = mesh.free_dofs()
    nf = free.size
    n = nf + 6
    T = np.zeros((mesh.n_dof, n))
    T[free, np.arange(nf)] = 1.0
    for c in truss.clamped:
        d = mesh.nodes[c] - rh
        T[6 * c:6 * c + 3, nf:nf + 3] = np.eye(3)
        T[6 * c:6 * c + 3, nf + 3:nf + 6] = -_skew(d)  # theta x d = -[d]x theta
        T[6 * c + 3:6 * c + 6, nf + 3:nf + 6] = np.eye(3)
    Kt = fe.K.toarray()
    Mt = fe.M.toarray()
    K = T.T @ Kt @ T
    M = T.T @ Mt @ T
    M[nf:nf + 3, nf:nf + 3] += hub_mass * np.eye(3)
    M[nf + 3:, nf + 3:] += jh
    return SpacecraftFE(fe, 0.5 * (K + K.T), 0.5 * (M + M.T), T, free, rh, float(hub_mass), jh)


def rigid_modes(sc: SpacecraftFE, point: np.ndarray) -> np.ndarray:
    """Exact rigid-body modes ``Gamma`` (n x 6) of ``sc``: translations, then rotations about ``point``."""
    point = np.asarray(point, dtype=float)
    nodes = sc.fe.mesh.nodes
    full = np.zeros((sc.fe.mesh.n_dof, 6))
    full[0::6, 0] = full[1::6, 1] = full[2::6, 2] = 1.0
    r = nodes - point
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        full[0::6, 3 + k], full[1::6, 3 + k], full[2::6, 3 + k] = np.cross(e, r).T
        full[3 + k::6, 3 + k] = 1.0
    G = np.zeros((sc.n, 6))
    G[:-6] = full[sc.free]
    G[-6:-3, :3] = np.eye(3)
    G[-6:-3, 3:] = -_skew(sc.hub_position - point)
    G[-3:, 3:] = np.eye(3)
    return G


@dataclass(frozen=True)
class FreeFreeModes:
    """Free-free modes of :class:`SpacecraftFE`.

    Attributes
    ----------
    omega_rigid : ndarray (6,)
        Signed square roots of the Rayleigh quotients of the six exact rigid-body
        modes (rad/s): round-off only.
    omega : ndarray (n_modes,)
        Elastic circular frequencies, ascending (rad/s).
    Phi : ndarray (n, n_modes)
        Elastic modes, mass-normalised.
    omega_dense : ndarray (6 + n_modes,)
        The plain dense ``eigh`` of the pencil (signed square roots), before the
        refinement: an independent count of the zero eigenvalues.
    """

    omega_rigid: np.ndarray
    omega: np.ndarray
    Phi: np.ndarray
    omega_dense: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Elastic frequencies (Hz)."""
        return self.omega / (2.0 * np.pi)


def free_free_modes(n_modes: int = 6, sc: SpacecraftFE | None = None) -> FreeFreeModes:
    """Six rigid-body modes, then the lowest ``n_modes`` elastic ones, of the free spacecraft.

    Dense ``eigh`` of the pencil gives starting vectors (and an independent
    count of the zero eigenvalues, ``omega_dense``); the exact rigid-body modes
    plus one inverse iteration of the elastic vectors are then projected
    (Rayleigh-Ritz) on the shift-inverted operator ``(K - sigma M)^-1 M``
    (``sigma < 0``, as in :func:`components.structure.fem.modal_analysis`), which
    gives the elastic eigenvalues without the cancellation of ``v^T K v``.

    Parameters
    ----------
    n_modes : int
        Number of elastic modes.
    sc : SpacecraftFE, optional
        Default :func:`spacecraft_model` ().

    Returns
    -------
    FreeFreeModes
    """
    sc = sc or spacecraft_model()
    K, M = sc.K, sc.M
    k = min(sc.n, 6 + n_modes + 10)
    w2_dense, v = sla.eigh(K, M, subset_by_index=[0, k - 1])
    sigma = -1e-2
    lu = sla.lu_factor(K - sigma * M)
    # basis: the exact rigid-body modes and one inverse iteration of the dense elastic vectors
    g = rigid_modes(sc, sc.hub_position)
    x = np.hstack([g, sla.lu_solve(lu, M @ v[:, 6:])])
    mx = M @ x
    a = mx.T @ sla.lu_solve(lu, mx)
    b = x.T @ mx
    nu_, y = sla.eigh(0.5 * (a + a.T), 0.5 * (b + b.T))
    order = np.argsort(nu_)[::-1][:6 + n_modes]
    w2 = sigma + 1.0 / nu_[order]
    vv = x @ y[:, order]
    om = np.sign(w2) * np.sqrt(np.abs(w2))
    # rigid-body "frequencies": Rayleigh quotients of the exact rigid modes (round-off of K Gamma)
    wr = sla.eigh(g.T @ K @ g, g.T @ M @ g, eigvals_only=True)
    om[:6] = np.sign(wr) * np.sqrt(np.abs(wr))
    dense = np.sign(w2_dense) * np.sqrt(np.abs(w2_dense))
    return FreeFreeModes(om[:6], om[6:], vv[:, 6:], dense[:6 + n_modes])


def paper_steady_temperatures(beta0_deg: float = 60.0, n_bays: int = 16,
                              tube: TubeThermal | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-beam thermal steady state of the paper's four beam classes (READING.md section 2).

    ``Tbar = (alpha_s S0 |cos beta| / (pi sigma eps))^1/4`` and the perturbation
    ``alpha_s S0 g / 2 / (G + 4 sigma eps Tbar^3)`` along the beam's projected
    bay-face sun ``g`` (:func:`components.thermal.paper_lighting`): the fixed
    point of the equations the Thermal component integrates in paper mode.

    Returns
    -------
    T_mean, T_y, T_z : ndarray (4 n_bays,)
        K.
    """
    tube = tube or TubeThermal()
    truss = hoop_truss(n_bays, 2.0, 2.0)
    beta, g = paper_lighting(truss, beta0_deg)
    tm = tube.steady_mean(beta)
    from components.thermal import SIGMA

    den = tube.G + 4.0 * SIGMA * tube.eps * tm**3
    tyz = 0.5 * tube.alpha_s * tube.S0 * g / den[:, None]
    return tm, tyz[:, 0], tyz[:, 1]


@dataclass(frozen=True)
class StaticThermal:
    """Static thermal deformation of the free spacecraft.

    Attributes
    ----------
    u_rel : ndarray (n_dof_truss,)
        Truss displacement relative to the hub (hub master node fixed); equals
        the clamped-antenna ``K_c^-1 P``.
    u_abs : ndarray (n_dof_truss,)
        With the momentum-conserving rigid shift (zero linear and angular momentum).
    hub_rotation : ndarray (3,)
        Rotation of the hub (rad): the quasi-static attitude offset.
    hub_translation : ndarray (3,)
        Translation of the hub mass centre (m).
    attitude_deg : ndarray (3,)
        ``hub_rotation`` in degrees (roll, pitch, yaw, small angles, body axes).
    load_resultant : ndarray (6,)
        ``Gamma^T f``: resultant force and moment of the load (should be round-off).
    """

    u_rel: np.ndarray
    u_abs: np.ndarray
    hub_rotation: np.ndarray
    hub_translation: np.ndarray
    attitude_deg: np.ndarray
    load_resultant: np.ndarray


def static_thermal_response(T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                            T_ref: float = 330.0, alpha_T: float = 1e-8,
                            sc: SpacecraftFE | None = None) -> StaticThermal:
    """Static thermal deformation and exact quasi-static attitude offset (module docstring).

    Parameters
    ----------
    T_mean, T_y, T_z : array (n_beams,)
        Per-beam temperatures (K), eq. (19)-(21).
    T_ref : float
        Stress-free temperature (K).
    alpha_T : float
        Thermal expansion coefficient (1/K).
    sc : SpacecraftFE, optional
        Default :func:`spacecraft_model` ().

    Returns
    -------
    StaticThermal
    """
    sc = sc or spacecraft_model()
    nb = sc.fe.mesh.truss.n_beams
    tm, ty, tz = (np.broadcast_to(np.asarray(a, dtype=float), (nb,)) for a in (T_mean, T_y, T_z))
    bm, by, bz = thermal_load_matrices(sc.fe)
    P = alpha_T * (bm @ (tm - T_ref) + by @ ty + bz @ tz)
    f = sc.T.T @ P
    G = rigid_modes(sc, sc.hub_position)
    res = G.T @ f
    nf = sc.n - 6
    q = np.zeros(sc.n)
    q[:nf] = sla.solve(sc.K[:nf, :nf], f[:nf], assume_a="pos")
    # zero momentum: Gamma^T M (q + Gamma c) = 0
    c = -sla.solve(G.T @ sc.M @ G, G.T @ sc.M @ q)
    qa = q + G @ c
    return StaticThermal(sc.T @ q, sc.T @ qa, c[3:].copy(), c[:3].copy(), np.degrees(c[3:]), res)
