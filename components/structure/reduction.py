"""Static correction and hub recoil for the reduced (modal) spacecraft model.

Two corrections of the hybrid-coordinate model of paper eq. (22)-(24)
(READING.md sections 3 and 6), as precomputed matrices that the structure and
attitude components can apply at every macro step with a few small
matrix-vector products. Pure numpy/scipy, relative imports only (FMU side).

Notation
--------
``K``, ``M``: the antenna's FE matrices; ``K_c``: ``K`` with the clamped DOFs
(paper nodes 1 and 17, tied rigidly to the hub) removed. ``Phi`` (``n_dof x n``):
the retained mass-normalised clamped modes, ``Lambda = diag(omega^2)``.
``G_t``, ``G_r`` (``n_dof x 3``): rigid translation and small rotation about the
SYSTEM mass centre ``O`` (hub + antenna), clamped DOFs included
(:func:`components.structure.coupling.rigid_body_modes`). ``m``, ``J``: system
mass and rigid inertia about ``O``. ``delta = Phi^T M G_r`` (eq. 22-24),
``P_t = Phi^T M G_t``. Thermal load ``P = alpha_T (B_mean (T_mean - T_ref) + B_y
T_y + B_z T_z)`` (eq. 19-21, :func:`components.structure.thermal_loads.thermal_load_matrices`).

1. Static correction (mode acceleration)
----------------------------------------
The elastic displacement relative to the hub (zero at the clamped post) is

    u = Phi eta + R P,      R = K_c^-1 - Phi Lambda^-1 Phi^T.

``R`` is the residual flexibility of the truncated modes, which respond
quasi-statically (their periods are far below the thermal time constants, about
21 s and 565 s). ``Phi^T M R = 0``: the correction is M-orthogonal to the kept
modes, so it does not feed back on ``eta``. In the static limit
``eta = Lambda^-1 Phi^T P`` and ``u = K_c^-1 P`` exactly, for any number of modes.
:func:`residual_flexibility_maps` precomputes ``R B_*`` on the truss-node DOFs and
its first moments ``G_r^T M R B_*``, ``G_t^T M R B_*``.

2. Free flight with hub recoil
------------------------------
Generalised coordinates ``q = (x, theta, eta)``: translation and small rotation
of the hub-fixed frame whose origin is (in the undeformed state) the system mass
centre, and the constrained modal coordinates. Kinetic energy ``q'^T M_ff q' / 2``
with

    M_ff = [[m I, 0, P_t^T], [0, J, delta^T], [P_t, delta, I]],
    K_ff = diag(0, 0, Lambda),

(the zero block: ``O`` is the mass centre, so the rigid first moment vanishes).
Equations of motion with a control torque ``Tc`` on the hub, no external force,
and the self-equilibrated internal thermal load (``G_t^T P = G_r^T P = 0``)::

    m x'' + P_t^T eta''                       = 0
    J w'  + delta^T eta''  (+ w x h)          = Tc
    P_t x'' + delta w' + eta'' + C eta' + Lambda eta = Phi^T P

with ``w = theta'`` and ``C = 2 zeta Lambda^1/2``. They conserve the linear
momentum ``p = m x' + P_t^T eta'`` and (``Tc = 0``) the angular momentum
``h = J w + delta^T eta'``. Eliminating the translation (``x'' = -P_t^T eta''/m``)::

    J w' + delta^T eta'' (+ w x h) = Tc                                    (22')
    M_eta eta'' + C eta' + Lambda eta + delta w' = Phi^T P,                (23')
    M_eta = I - P_t P_t^T / m

and eliminating ``eta''`` gives the generalisation of eq. (24)::

    (J - delta^T M_eta^-1 delta) w' = -w x h + Tc + D,
    D = -delta^T M_eta^-1 (Phi^T P - Lambda eta - C eta').                 (24')

Without recoil (``P_t`` dropped) ``M_eta = I`` and (24') is the paper's eq. (24).

Recoil modes. Solve ``Lambda psi = nu^2 M_eta psi`` with ``Psi^T M_eta Psi = I``
(:func:`recoil_modes`); then ``M_eta^-1 = Psi Psi^T``, and with ``eta = Psi xi``,
``delta_xi = Psi^T delta``, ``Q_xi = Psi^T Q`` (``Q = Phi^T B``) the equations
take exactly the paper's form again::

    xi'' + 2 zeta nu xi' + nu^2 xi + delta_xi w' = Q_xi T
    (J - delta_xi^T delta_xi) w' = -w x (J w + delta_xi^T xi') + Tc + D_xi,
    D_xi = -delta_xi^T (Q_xi T - nu^2 xi - 2 zeta nu xi')

so the components keep their decoupled ZOH oscillators and their eq. (24)
code: only the data (``nu``, ``delta_xi``, ``Q_xi``, ``Phi_xi = Phi Psi``)
change. (Modal damping is then stated on the recoil modes.) These are the modes of
the antenna on a hub that is free to translate but not to rotate.

3. Quasi-static attitude offset
-------------------------------
To first order the angular momentum about the fixed system mass centre of the
free spacecraft is ``h = J theta' + G_r^T M u'`` (``u`` the elastic displacement
relative to the hub, static correction included) and the linear momentum
``p = m x' + G_t^T M u'``; the rigid cross term vanishes because ``O`` is the
mass centre. Starting from rest and with no external torque, ``h = p = 0`` at all
times, hence exactly (linear theory, any time history)::

    theta = -J^-1 G_r^T M u,     x = -G_t^T M u / m

with ``J`` the RIGID inertia ``J_total`` (not ``J - delta^T delta``). The
translation does not enter the rotation (no coupling about the mass centre). With
``u = Phi eta + R P``: ``G_r^T M u = delta^T eta + S_r``,
``S_r = G_r^T M R P`` (:class:`ResidualMaps`). The modal-only model misses ``S_r``,
which at the thermal steady state is almost all of the offset.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..blas_threads import blas_threads
from ..errors import ParameterError
from .coupling import ModalModel, rigid_body_modes
from .fem import FEModel
from .thermal_loads import thermal_load_matrices

__all__ = [
    "CoupledModes",
    "coupled_modes",
    "ResidualMaps",
    "FreeFlyingParts",
    "RecoilModel",
    "residual_flexibility",
    "residual_flexibility_maps",
    "residual_maps",
    "residual_inertial_maps",
    "translation_participation",
    "free_flying_parts",
    "free_flying_matrices",
    "free_flying_frequencies",
    "recoil_modal_mass",
    "recoil_effective_inertia",
    "recoil_modes",
    "recoil_model",
    "quasi_static_offset",
]


# --------------------------------------------------------------------------- static correction
@blas_threads()
def residual_flexibility(fe: FEModel, Phi: np.ndarray, omega: np.ndarray,
                         loads: np.ndarray | sp.spmatrix) -> np.ndarray:
    """Residual static response ``R F = (K_c^-1 - Phi Lambda^-1 Phi^T) F`` of the truncated modes.

    Parameters
    ----------
    fe : FEModel
        Antenna model; ``K_c`` is ``fe.K`` without the clamped DOFs of ``fe.mesh``.
    Phi : ndarray (n_dof, n_modes)
        Retained mass-normalised clamped modes (zeros at the clamped DOFs).
    omega : ndarray (n_modes,)
        Their circular frequencies (rad/s), all > 0.
    loads : array or sparse matrix (n_dof,) or (n_dof, k)
        Nodal loads on the full DOF vector (rows of clamped DOFs are ignored:
        they are reacted by the hub).

    Returns
    -------
    ndarray (n_dof, k) or (n_dof,)
        Residual displacements, zero at the clamped DOFs.
    """
    omega = np.asarray(omega, dtype=float)
    if np.any(~(omega > 0)):
        raise ParameterError("residual_flexibility: expected constrained modes with omega > 0")
    F = loads.toarray() if sp.issparse(loads) else np.asarray(loads, dtype=float)
    vec = F.ndim == 1
    F = F.reshape(F.shape[0], -1)
    free = fe.mesh.free_dofs()
    Kf = fe.K[free][:, free].tocsc()
    out = np.zeros_like(F, dtype=float)
    out[free] = spla.splu(Kf).solve(np.ascontiguousarray(F[free]))
    out -= Phi @ ((Phi.T @ F) / (omega**2)[:, None])
    return out[:, 0] if vec else out


@dataclass(frozen=True, eq=False)
class ResidualMaps:
    """Precomputed static-correction maps per unit temperature (``alpha_T = 1``).

    ``u_res = alpha_T (node_mean (T_mean - T_ref) + node_y T_y + node_z T_z)`` on the
    truss-node DOFs; the first moments likewise with ``rot_*``, ``lin_*``.

    Attributes
    ----------
    node_mean, node_y, node_z : ndarray (6 n_nodes, n_beams)
        ``R B_*`` restricted to the truss nodes, node-major ``ux uy uz rx ry rz``
        (m/K, rad/K per unit ``alpha_T``).
    rot_mean, rot_y, rot_z : ndarray (3, n_beams)
        ``G_r^T M R B_*``: angular first moment of the residual deformation about the
        system mass centre (kg m^2 rad per K and unit ``alpha_T``).
    lin_mean, lin_y, lin_z : ndarray (3, n_beams)
        ``G_t^T M R B_*``: linear first moment (kg m per K and unit ``alpha_T``).
    """

    node_mean: np.ndarray
    node_y: np.ndarray
    node_z: np.ndarray
    rot_mean: np.ndarray
    rot_y: np.ndarray
    rot_z: np.ndarray
    lin_mean: np.ndarray
    lin_y: np.ndarray
    lin_z: np.ndarray

    @staticmethod
    def _combine(a: np.ndarray, b: np.ndarray, c: np.ndarray, T_mean: np.ndarray, T_y: np.ndarray,
                 T_z: np.ndarray, T_ref: float, alpha_T: float) -> np.ndarray:
        nb = a.shape[1]
        tm, ty, tz = (np.broadcast_to(np.asarray(v, dtype=float), (nb,)) for v in (T_mean, T_y, T_z))
        return alpha_T * (a @ (tm - T_ref) + b @ ty + c @ tz)

    def displacement(self, T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                     T_ref: float, alpha_T: float) -> tuple[np.ndarray, np.ndarray]:
        """Residual truss-node translations and rotations ``R P`` (antenna frame).

        Parameters
        ----------
        T_mean, T_y, T_z : array (n_beams,)
            Per-beam temperatures (K), as for eq. (19)-(21).
        T_ref : float
            Stress-free temperature (K).
        alpha_T : float
            Thermal expansion coefficient (1/K).

        Returns
        -------
        u, rot : ndarray (n_nodes, 3)
            m and rad.
        """
        d = self._combine(self.node_mean, self.node_y, self.node_z, T_mean, T_y, T_z, T_ref,
                          alpha_T).reshape(-1, 6)
        return d[:, :3], d[:, 3:]

    def first_moments(self, T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                      T_ref: float, alpha_T: float) -> tuple[np.ndarray, np.ndarray]:
        """Angular and linear first moments ``S_r = G_r^T M R P``, ``S_t = G_t^T M R P``.

        Returns
        -------
        S_r : ndarray (3,)
            kg m^2 (times rad): enters the attitude as ``theta_res = -J^-1 S_r``.
        S_t : ndarray (3,)
            kg m: enters the hub translation as ``x_res = -S_t / m``.
        """
        return (self._combine(self.rot_mean, self.rot_y, self.rot_z, T_mean, T_y, T_z, T_ref, alpha_T),
                self._combine(self.lin_mean, self.lin_y, self.lin_z, T_mean, T_y, T_z, T_ref, alpha_T))


def residual_flexibility_maps(fe: FEModel, Phi: np.ndarray, omega: np.ndarray,
                              B_mean: sp.spmatrix | np.ndarray, B_y: sp.spmatrix | np.ndarray,
                              B_z: sp.spmatrix | np.ndarray, point: np.ndarray) -> ResidualMaps:
    """Dense static-correction maps from per-beam temperatures (see :class:`ResidualMaps`).

    Parameters
    ----------
    fe : FEModel
        Antenna model (clamped nodes from ``fe.mesh.truss.clamped``).
    Phi, omega : ndarray
        Retained clamped modes and frequencies.
    B_mean, B_y, B_z : (n_dof, n_beams)
        Thermal load maps of eq. (19)-(21) (per unit ``alpha_T``).
    point : array (3,)
        Reference point of the rotations (the system mass centre, antenna frame).

    Returns
    -------
    ResidualMaps
        One factorisation of ``K_c`` and ``3 n_beams`` solves, done once; applying
        the maps costs three ``(6 n_nodes x n_beams)`` products per step.
    """
    nb = B_mean.shape[1]
    B = sp.hstack([sp.csr_matrix(B_mean), sp.csr_matrix(B_y), sp.csr_matrix(B_z)]).tocsc()
    RB = residual_flexibility(fe, Phi, omega, B)
    Gt, Gr = rigid_body_modes(fe.mesh.nodes, np.asarray(point, dtype=float))
    MRB = np.asarray(fe.M @ RB)
    rot = Gr.T @ MRB
    lin = Gt.T @ MRB
    nn = fe.mesh.truss.n_nodes
    nodes = RB[:6 * nn]
    s = [slice(0, nb), slice(nb, 2 * nb), slice(2 * nb, 3 * nb)]
    return ResidualMaps(*(np.ascontiguousarray(nodes[:, k]) for k in s),
                        *(np.ascontiguousarray(rot[:, k]) for k in s),
                        *(np.ascontiguousarray(lin[:, k]) for k in s))


def residual_maps(mm: ModalModel) -> ResidualMaps:
    """:func:`residual_flexibility_maps` for a :class:`~components.structure.coupling.ModalModel`.

    Rotations about ``mm.system_cm``, the point of ``delta`` and ``J_total``.
    """
    bm, by, bz = thermal_load_matrices(mm.fe)
    return residual_flexibility_maps(mm.fe, np.asarray(mm.Phi), np.asarray(mm.omega), bm, by, bz,
                                     np.asarray(mm.system_cm))


def residual_inertial_maps(mm: ModalModel) -> tuple[np.ndarray, np.ndarray]:
    """Residual response to the hub's rigid accelerations, on the truss-node DOFs.

    The complete mode-acceleration formula is
    ``u = Phi eta + R (P - M G_r w' - M G_t x'')``: the truncated modes also respond
    quasi-statically to the inertial load of the hub's angular and linear
    acceleration. Valid only while ``w'`` varies slowly compared with the first
    truncated mode (not for the 300 rad/s rate loop's transients).

    Returns
    -------
    A_r, A_t : ndarray (6 n_nodes, 3)
        ``R M G_r`` (m per rad/s^2) and ``R M G_t`` (m per m/s^2); the correction is
        ``-(A_r w' + A_t x'')``.
    """
    Gt, Gr = rigid_body_modes(mm.fe.mesh.nodes, np.asarray(mm.system_cm))
    nn = mm.fe.mesh.truss.n_nodes
    out = residual_flexibility(mm.fe, np.asarray(mm.Phi), np.asarray(mm.omega),
                               np.asarray(mm.fe.M @ np.hstack([Gr, Gt])))
    return np.ascontiguousarray(out[:6 * nn, :3]), np.ascontiguousarray(out[:6 * nn, 3:])


# --------------------------------------------------------------------------- free flight, recoil
@dataclass(frozen=True, eq=False)
class FreeFlyingParts:
    """What the free-flying reduced model needs (about the system mass centre).

    Attributes
    ----------
    m : float
        System mass (kg).
    J : ndarray (3, 3)
        System rigid inertia ``J_total`` (kg m^2).
    delta : ndarray (n, 3)
        ``Phi^T M G_r`` (kg^0.5 m).
    P_t : ndarray (n, 3)
        ``Phi^T M G_t`` (kg^0.5).
    omega : ndarray (n,)
        Clamped-mode circular frequencies (rad/s).
    """

    m: float
    J: np.ndarray
    delta: np.ndarray
    P_t: np.ndarray
    omega: np.ndarray


def translation_participation(fe: FEModel, Phi: np.ndarray) -> np.ndarray:
    """``P_t = Phi^T M G_t`` (n_modes x 3, kg^0.5): modal linear momentum per unit modal rate."""
    Gt, _ = rigid_body_modes(fe.mesh.nodes, np.zeros(3))
    return np.asarray(Phi).T @ np.asarray(fe.M @ Gt)


def free_flying_parts(mm: ModalModel) -> FreeFlyingParts:
    """:class:`FreeFlyingParts` of a :class:`~components.structure.coupling.ModalModel`."""
    return FreeFlyingParts(float(mm.system_mass), np.array(mm.J_total), np.array(mm.delta),
                           translation_participation(mm.fe, mm.Phi), np.array(mm.omega))


def _parts(x: ModalModel | FreeFlyingParts) -> FreeFlyingParts:
    return free_flying_parts(x) if isinstance(x, ModalModel) else x


def free_flying_matrices(model: ModalModel | FreeFlyingParts,
                         recoil: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness of the free spacecraft in ``q = (x, theta, eta)``.

    ``M_ff = [[m I, 0, P_t^T], [0, J, delta^T], [P_t, delta, I]]``,
    ``K_ff = diag(0, 0, Lambda)`` (module docstring, section 2). With
    ``recoil=False`` the ``P_t`` blocks are zero: the hybrid-coordinate model
    of eq. (22)-(23), in which the translation decouples.

    Returns
    -------
    M_ff, K_ff : ndarray (6 + n, 6 + n)
    """
    p = _parts(model)
    n = p.omega.shape[0]
    M = np.zeros((6 + n, 6 + n))
    M[:3, :3] = p.m * np.eye(3)
    M[3:6, 3:6] = p.J
    M[6:, 3:6] = p.delta
    M[3:6, 6:] = p.delta.T
    if recoil:
        M[6:, :3] = p.P_t
        M[:3, 6:] = p.P_t.T
    M[6:, 6:] = np.eye(n)
    K = np.zeros_like(M)
    K[6:, 6:] = np.diag(p.omega**2)
    return M, K


def free_flying_frequencies(model: ModalModel | FreeFlyingParts, recoil: bool = True) -> np.ndarray:
    """Elastic circular frequencies (rad/s, ascending) of the free reduced spacecraft.

    The six rigid-body coordinates carry no stiffness; eliminating them (Schur
    complement of ``M_ff``) leaves ``Lambda v = w^2 (M_eta - delta J^-1 delta^T) v``
    with ``M_eta = I - P_t P_t^T / m`` (``I`` without recoil).
    """
    p = _parts(model)
    Mel = recoil_modal_mass(p.P_t, p.m) if recoil else np.eye(p.omega.shape[0])
    Mel = Mel - p.delta @ np.linalg.solve(p.J, p.delta.T)
    w2 = sla.eigh(np.diag(p.omega**2), 0.5 * (Mel + Mel.T), eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None))


def recoil_modal_mass(P_t: np.ndarray, m: float) -> np.ndarray:
    """``M_eta = I - P_t P_t^T / m``: modal mass with the hub free to translate (eq. 23')."""
    P_t = np.asarray(P_t, dtype=float)
    return np.eye(P_t.shape[0]) - P_t @ P_t.T / float(m)


def recoil_effective_inertia(J: np.ndarray, delta: np.ndarray, P_t: np.ndarray, m: float) -> np.ndarray:
    """``J - delta^T M_eta^-1 delta``: the effective inertia of eq. (24') (kg m^2).

    Raises
    ------
    ParameterError
        If ``M_eta`` or the result is not positive definite (inconsistent data).
    """
    Me = recoil_modal_mass(P_t, m)
    if np.linalg.eigvalsh(Me)[0] <= 0.0:
        raise ParameterError("recoil_effective_inertia: I - P_t P_t^T / m is not positive definite")
    delta = np.asarray(delta, dtype=float)
    je = np.asarray(J, dtype=float) - delta.T @ np.linalg.solve(Me, delta)
    je = 0.5 * (je + je.T)
    if np.linalg.eigvalsh(je)[0] <= 0.0:
        raise ParameterError("recoil_effective_inertia: J - delta^T M_eta^-1 delta is not positive definite")
    return je


def recoil_modes(omega: np.ndarray, P_t: np.ndarray, m: float) -> tuple[np.ndarray, np.ndarray]:
    """Modes of the antenna on a hub free to translate: ``Lambda psi = nu^2 M_eta psi``.

    Parameters
    ----------
    omega : ndarray (n,)
        Clamped-mode frequencies (rad/s).
    P_t : ndarray (n, 3)
    m : float
        System mass (kg).

    Returns
    -------
    nu : ndarray (n,)
        Ascending circular frequencies (rad/s), ``nu >= omega`` mode by mode
        (a lighter effective mass).
    Psi : ndarray (n, n)
        ``Psi^T M_eta Psi = I``, ``Psi^T Lambda Psi = diag(nu^2)``; deterministic signs
        (largest entry of each column positive). ``M_eta^-1 = Psi Psi^T``.
    """
    w2, Psi = sla.eigh(np.diag(np.asarray(omega, dtype=float) ** 2), recoil_modal_mass(P_t, m))
    idx = np.argmax(np.abs(Psi), axis=0)
    Psi = Psi * np.sign(Psi[idx, np.arange(Psi.shape[1])])
    return np.sqrt(np.clip(w2, 0.0, None)), Psi


@dataclass(frozen=True, eq=False)
class RecoilModel:
    """The reduced model with recoil in recoil-mode coordinates ``eta = Psi xi``.

    Drop-in data for the paper-form equations (module docstring, section 2).

    Attributes
    ----------
    nu : ndarray (n,)
        Recoil-mode frequencies (rad/s), replacing ``omega``.
    Psi : ndarray (n, n)
        ``eta = Psi xi``.
    Phi_xi : ndarray (n_dof, n)
        ``Phi Psi``: nodal shapes of the recoil modes (relative to the hub).
    delta_xi : ndarray (n, 3)
        ``Psi^T delta``, replacing ``delta``.
    P_t_xi : ndarray (n, 3)
        ``Psi^T P_t``; the hub translation is ``x = -P_t_xi^T xi / m`` (+ residual).
    Q_mean, Q_y, Q_z : ndarray (n, n_beams)
        ``Psi^T Phi^T B_*``, replacing the modal thermal maps.
    J : ndarray (3, 3)
        Rigid inertia about the system mass centre (unchanged).
    J_eff : ndarray (3, 3)
        ``J - delta_xi^T delta_xi = J - delta^T M_eta^-1 delta``.
    m : float
        System mass (kg).
    """

    nu: np.ndarray
    Psi: np.ndarray
    Phi_xi: np.ndarray
    delta_xi: np.ndarray
    P_t_xi: np.ndarray
    Q_mean: np.ndarray
    Q_y: np.ndarray
    Q_z: np.ndarray
    J: np.ndarray
    J_eff: np.ndarray
    m: float


def recoil_model(mm: ModalModel) -> RecoilModel:
    """Transform a :class:`~components.structure.coupling.ModalModel` to recoil modes."""
    p = free_flying_parts(mm)
    nu, Psi = recoil_modes(p.omega, p.P_t, p.m)
    dxi = Psi.T @ p.delta
    je = p.J - dxi.T @ dxi
    return RecoilModel(nu, Psi, np.asarray(mm.Phi) @ Psi, dxi, Psi.T @ p.P_t,
                       Psi.T @ mm.Q_mean, Psi.T @ mm.Q_y, Psi.T @ mm.Q_z, p.J,
                       0.5 * (je + je.T), p.m)


def quasi_static_offset(J: np.ndarray, m: float, S_r: np.ndarray,
                        S_t: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Rigid-body offset of zero total momentum for an elastic deformation ``u``.

    ``theta = -J^-1 S_r``, ``x = -S_t / m`` with ``S_r = G_r^T M u`` and
    ``S_t = G_t^T M u`` about the system mass centre (module docstring, section 3);
    for the reduced model ``S_r = delta^T eta + G_r^T M R P``.

    Parameters
    ----------
    J : ndarray (3, 3)
        Rigid system inertia about the system mass centre (kg m^2).
    m : float
        System mass (kg).
    S_r : ndarray (3,)
        Angular first moment of ``u`` (kg m^2).
    S_t : ndarray (3,), optional
        Linear first moment of ``u`` (kg m).

    Returns
    -------
    theta : ndarray (3,)
        Small rotation of the hub (rad), body axes (roll, pitch, yaw to first order).
    x : ndarray (3,) or None
        Translation of the hub frame (m).
    """
    theta = -np.linalg.solve(np.asarray(J, dtype=float), np.asarray(S_r, dtype=float))
    x = None if S_t is None else -np.asarray(S_t, dtype=float) / float(m)
    return theta, x


# --------------------------------------------------------------------------- what the components use
@dataclass(frozen=True, eq=False)
class CoupledModes:
    """The modal data the coupled components integrate, with recoil and static correction as chosen.

    With ``recoil`` the coordinates are the recoil modes ``xi`` (section 2:
    ``eta = Psi xi``, frequencies ``nu``); without, the clamped modes ``eta`` of
    the paper's hybrid-coordinate model (the hub pinned to the system mass
    centre). In both cases the structure and attitude equations keep the form
    of eq. (23)-(24) with the data below.

    Attributes
    ----------
    omega : ndarray (n,)
        Circular frequencies of the coordinates (rad/s).
    Phi : ndarray (n_dof, n)
        Nodal shapes of the coordinates (relative to the hub).
    delta : ndarray (n, 3)
        Rotational coupling (kg^0.5 m), about the system mass centre.
    P_t : ndarray (n, 3)
        Translational coupling (kg^0.5); the hub translation is
        ``x = -(P_t^T q + S_t) / m``; zero without recoil.
    Q_mean, Q_y, Q_z : ndarray (n, n_beams)
        Modal thermal maps per unit ``alpha_T`` (eq. 19-21 projected).
    Q_centrifugal : ndarray (n, 3, 3)
        Modal centrifugal load per entry of ``w w^T``.
    J : ndarray (3, 3)
        Rigid system inertia about the system mass centre.
    J_eff : ndarray (3, 3)
        ``J - delta^T delta`` (eq. 24, or 24' with recoil).
    J_inv : ndarray (3, 3)
        ``J^-1``, for the quasi-static offset of the residual.
    mass : float
        System mass (kg).
    residual : ResidualMaps or None
        Static-correction maps (``None`` when off).
    node_dofs : ndarray (n_nodes, 6)
        Row indices of each truss node's DOFs in ``Phi``.
    """

    omega: np.ndarray
    Phi: np.ndarray
    delta: np.ndarray
    P_t: np.ndarray
    Q_mean: np.ndarray
    Q_y: np.ndarray
    Q_z: np.ndarray
    Q_centrifugal: np.ndarray
    J: np.ndarray
    J_eff: np.ndarray
    J_inv: np.ndarray
    mass: float
    residual: ResidualMaps | None
    node_dofs: np.ndarray
    recoil: bool

    @property
    def n_modes(self) -> int:
        """Number of modal coordinates."""
        return self.omega.shape[0]

    def modal_thermal_force(self, T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                            T_ref: float, alpha_T: float) -> np.ndarray:
        """Modal thermal force (eq. 19-21 projected on the coordinates)."""
        return alpha_T * (self.Q_mean @ (np.asarray(T_mean, dtype=float) - T_ref)
                          + self.Q_y @ np.asarray(T_y, dtype=float) + self.Q_z @ np.asarray(T_z, dtype=float))

    def modal_centrifugal_force(self, w: np.ndarray) -> np.ndarray:
        """Modal centrifugal load of the body rate ``w`` (quadratic term of eq. 23)."""
        w = np.asarray(w, dtype=float)
        return np.einsum("mjk,jk->m", self.Q_centrifugal, np.outer(w, w))

    def node_displacements(self, q: np.ndarray, T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                           T_ref: float, alpha_T: float) -> tuple[np.ndarray, np.ndarray]:
        """Truss-node translations and rotations relative to the hub, ``Phi q (+ R P)`` (m, rad)."""
        d = self.Phi @ np.asarray(q, dtype=float)
        u, r = d[self.node_dofs[:, :3]], d[self.node_dofs[:, 3:]]
        if self.residual is not None:
            du, dr = self.residual.displacement(T_mean, T_y, T_z, T_ref, alpha_T)
            u, r = u + du, r + dr
        return u, r

    def residual_offsets(self, T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                         T_ref: float, alpha_T: float) -> tuple[np.ndarray, np.ndarray]:
        """Hub rotation and translation that cancel the momentum of the residual deformation.

        ``theta_res = -J^-1 S_r`` (rad) and ``x_res = -S_t / m`` (m), section 3;
        zeros without static correction (or ``S_t`` without recoil).
        """
        if self.residual is None:
            return np.zeros(3), np.zeros(3)
        S_r, S_t = self.residual.first_moments(T_mean, T_y, T_z, T_ref, alpha_T)
        x = -S_t / self.mass if self.recoil else np.zeros(3)
        return -self.J_inv @ S_r, x

    def hub_translation(self, q: np.ndarray, x_res: np.ndarray) -> np.ndarray:
        """Hub translation relative to the system mass centre, ``-(P_t^T q) / m + x_res`` (m)."""
        return -(self.P_t.T @ np.asarray(q, dtype=float)) / self.mass + x_res


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@lru_cache(maxsize=32)
@blas_threads()  # BLAS threads limited inside (COSIM_BLAS_THREADS, components.blas_threads)
def coupled_modes(mm: ModalModel, recoil: bool = True, static_correction: bool = True) -> CoupledModes:
    """The :class:`CoupledModes` of a modal model (cached per model object and flags).

    Parameters
    ----------
    mm : ModalModel
        From :func:`components.structure.coupling.modal_model` (itself cached,
        so equal parameters give the same object and the same result here).
    recoil : bool
        Hub free to translate (section 2); ``False``: the paper's pinned form.
    static_correction : bool
        Add the truncated modes' quasi-static response (section 1).
    """
    if recoil:
        rm = recoil_model(mm)
        Psi = rm.Psi
        omega, Phi, delta, P_t = rm.nu, rm.Phi_xi, rm.delta_xi, rm.P_t_xi
        Qm, Qy, Qz = rm.Q_mean, rm.Q_y, rm.Q_z
        Qc = np.einsum("mi,mjk->ijk", Psi, np.asarray(mm.Q_centrifugal))
    else:
        omega, Phi, delta = np.asarray(mm.omega), np.asarray(mm.Phi), np.asarray(mm.delta)
        P_t = np.zeros_like(delta)
        Qm, Qy, Qz, Qc = mm.Q_mean, mm.Q_y, mm.Q_z, mm.Q_centrifugal
    J = np.asarray(mm.J_total, dtype=float)
    je = J - delta.T @ delta
    je = 0.5 * (je + je.T)
    if np.linalg.eigvalsh(je)[0] <= 0.0:
        raise ParameterError("coupled_modes: J - delta^T delta is not positive definite; the coupling "
                             "data is inconsistent")
    return CoupledModes(
        omega=_frozen(omega), Phi=_frozen(Phi), delta=_frozen(delta), P_t=_frozen(P_t),
        Q_mean=_frozen(Qm), Q_y=_frozen(Qy), Q_z=_frozen(Qz), Q_centrifugal=_frozen(Qc),
        J=_frozen(J), J_eff=_frozen(je), J_inv=_frozen(np.linalg.inv(J)), mass=float(mm.system_mass),
        residual=residual_maps(mm) if static_correction else None, node_dofs=mm.node_dofs,
        recoil=bool(recoil))
