"""Rigid-flexible coupling data for the attitude model (paper eq. 10-11, 22-26).

:func:`modal_model` is the one computation both the structural-modal and the
attitude components use: the clamped antenna's modes, the coupling matrix
``delta`` and the spacecraft's rigid inertia. It is cached on its (hashable)
arguments, so two components asking for the same spacecraft share one result.

Frames and points
-----------------
* Antenna frame: that of :mod:`components.structure.geometry` (origin at the
  centre of the bottom ring, ``z`` along the ring axis, ``x`` through the
  clamped post, paper nodes 1 and 17).
* Body frame: axes parallel to the antenna frame, origin at the hub's mass
  centre, which sits at ``(R + boom_length, 0, H/2)`` in the antenna frame
  (:class:`components.spacecraft.SpacecraftConfig`; the boom is massless and rigid).
* ``delta``, ``J_total`` and the antenna inertia ``antenna_inertia_about_system_cm``
  are about the SYSTEM mass centre (hub + antenna), body/antenna axes: this is the
  point of eq. (24) ``(J - delta^T delta) w' = -w x (J w + delta^T eta') + Tc + D``.

``delta = Phi^T M G`` where ``G`` maps a small rotation ``theta`` of the whole
spacecraft about the system mass centre to the antenna's nodal DOFs:
translations ``theta x r = -[r]x theta`` (``r`` from the system mass centre),
rotations ``theta``. The clamped DOFs take part (they move rigidly with the
hub), the modes are zero there.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..blas_threads import blas_threads
from ..errors import ParameterError
from ..spacecraft import HUB, STEEL, TRUSS, TUBE, SpacecraftConfig
from .beam import Material, tube_section
from .fem import FEModel, build_model, modal_analysis, mode_labels
from .thermal_loads import thermal_load_matrices
from .geometry import HoopTruss, hoop_truss

__all__ = ["ModalModel", "modal_model", "rigid_body_modes", "skew"]


def skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[r]x`` with ``[r]x a = r x a``."""
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rigid_body_modes(nodes: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigid-body translation and rotation fields of a frame mesh.

    Parameters
    ----------
    nodes : ndarray (n, 3)
        Node positions.
    point : ndarray (3,)
        Centre of the rotations.

    Returns
    -------
    Gt, Gr : ndarray (6 n, 3)
        ``Gt`` maps a translation to the nodal DOFs; ``Gr`` maps a small
        rotation ``theta`` about ``point`` (translations ``theta x r``,
        rotations ``theta``).
    """
    n = nodes.shape[0]
    r = nodes - np.asarray(point, dtype=float)[None, :]
    Gt = np.zeros((n, 6, 3))
    Gt[:, 0:3, :] = np.eye(3)
    Gr = np.zeros((n, 6, 3))
    # theta x r = -r x theta: rows of -[r]x
    Gr[:, 0, 1], Gr[:, 0, 2] = r[:, 2], -r[:, 1]
    Gr[:, 1, 0], Gr[:, 1, 2] = -r[:, 2], r[:, 0]
    Gr[:, 2, 0], Gr[:, 2, 1] = r[:, 1], -r[:, 0]
    Gr[:, 3:6, :] = np.eye(3)
    return Gt.reshape(6 * n, 3), Gr.reshape(6 * n, 3)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ModalModel:
    """The clamped antenna's modes and the spacecraft's coupling data.

    All vectors and matrices are read-only numpy arrays. Positions are in the
    antenna frame unless the name says ``_body``; see the module docstring for
    the points.

    Attributes
    ----------
    truss : HoopTruss
    fe : FEModel
        Assembled model (``fe.K``, ``fe.M``, ``fe.mesh``).
    omega : ndarray (n_modes,)
        Circular frequencies (rad/s), ascending.
    Phi : ndarray (n_dof, n_modes)
        Mass-normalised modes, full DOF vector, zeros at the clamped DOFs.
    node_dofs : ndarray (2N, 6) of int
        DOF indices (into ``Phi`` rows) of ``ux, uy, uz, rx, ry, rz`` of every truss node.
    labels : tuple of str
        Mode labels (:func:`components.structure.fem.mode_labels`).
    label_shares : ndarray (n_modes, 4)
        Energy shares (respiration, bend, roll, torsion) behind the labels.
    delta : ndarray (n_modes, 3)
        ``Phi^T M G`` about the system mass centre (kg^0.5 m), eq. (22)-(24).
    antenna_mass : float
        From the consistent mass matrix (kg).
    antenna_cm : ndarray (3,)
        Antenna mass centre, antenna frame (m).
    antenna_inertia_about_cm : ndarray (3, 3)
        Antenna rigid inertia about its own mass centre (kg m^2).
    antenna_inertia_about_system_cm : ndarray (3, 3)
        Antenna rigid inertia about the system mass centre (kg m^2).
    hub_mass : float
    hub_inertia : ndarray (3, 3)
        About the hub's mass centre (kg m^2).
    hub_position : ndarray (3,)
        Hub mass centre, antenna frame (m) (= body-frame origin).
    system_mass : float
    system_cm : ndarray (3,)
        System mass centre, antenna frame (m).
    system_cm_body : ndarray (3,)
        System mass centre in the body frame (from the hub's mass centre, m).
    J_total : ndarray (3, 3)
        Whole spacecraft's rigid inertia (hub + antenna) about the system mass centre.
    Q_mean, Q_y, Q_z : ndarray (n_modes, n_beams)
        ``Phi^T B`` of the thermal load maps: see :meth:`modal_thermal_force`.
    Q_centrifugal : ndarray (n_modes, 3, 3)
        Modal centrifugal load per entry of ``w w^T``: see :meth:`modal_centrifugal_force`.
    """

    truss: HoopTruss
    fe: FEModel
    omega: np.ndarray
    Phi: np.ndarray
    node_dofs: np.ndarray
    labels: tuple
    label_shares: np.ndarray
    delta: np.ndarray
    antenna_mass: float
    antenna_cm: np.ndarray
    antenna_inertia_about_cm: np.ndarray
    antenna_inertia_about_system_cm: np.ndarray
    hub_mass: float
    hub_inertia: np.ndarray
    hub_position: np.ndarray
    system_mass: float
    system_cm: np.ndarray
    system_cm_body: np.ndarray
    J_total: np.ndarray
    Q_mean: np.ndarray
    Q_y: np.ndarray
    Q_z: np.ndarray
    Q_centrifugal: np.ndarray

    def __repr__(self) -> str:
        f = ", ".join(f"{x:.4g}" for x in self.frequencies_hz)
        return (f"<ModalModel {self.truss.n_bays} bays, {self.fe.mesh.n_elements} elements, "
                f"{self.n_modes} modes [{f}] Hz, antenna {self.antenna_mass:.4g} kg>")

    @property
    def n_modes(self) -> int:
        return self.omega.shape[0]

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)

    @property
    def Lambda(self) -> np.ndarray:
        """``diag(omega^2)`` (rad^2/s^2)."""
        return np.diag(self.omega**2)

    def modal_thermal_force(self, T_mean: np.ndarray, T_y: np.ndarray, T_z: np.ndarray,
                            T_ref: float, alpha_T: float) -> np.ndarray:
        """Modal thermal force ``Phi^T P`` (eq. 19-21 projected on the modes).

        Parameters
        ----------
        T_mean, T_y, T_z : array (n_beams,)
            Per-beam mean temperature and perturbation amplitudes along the local
            ``ey``, ``ez`` axes of :mod:`components.structure.geometry` (K),
            uniform along each beam.
        T_ref : float
            Stress-free (initial) temperature T0 (K).
        alpha_T : float
            Thermal expansion coefficient (1/K).

        Returns
        -------
        ndarray (n_modes,)
            In N m / kg^0.5 ... i.e. ``Phi^T P`` with mass-normalised ``Phi``.
        """
        nb = self.truss.n_beams
        tm, ty, tz = (np.broadcast_to(np.asarray(a, dtype=float), (nb,)) for a in (T_mean, T_y, T_z))
        return alpha_T * (self.Q_mean @ (tm - T_ref) + self.Q_y @ ty + self.Q_z @ tz)

    def modal_centrifugal_force(self, w: np.ndarray) -> np.ndarray:
        """Modal centrifugal load of a steady body rate ``w`` (the quadratic term of eq. 23).

        Every antenna point at ``r`` from the system mass centre feels the inertial
        acceleration ``-w x (w x r) = (|w|^2 I - w w^T) r``; its modal force is
        ``Phi^T M a``, linear in the entries of ``w w^T``.

        Parameters
        ----------
        w : array (3,)
            Body rate, body axes (rad/s).

        Returns
        -------
        ndarray (n_modes,)
        """
        w = np.asarray(w, dtype=float)
        return np.einsum("mjk,jk->m", self.Q_centrifugal, np.outer(w, w))

    def node_displacements(self, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Truss-node translations and rotations from modal coordinates ``Phi eta``.

        Returns
        -------
        u, rot : ndarray (2N, 3)
            Antenna frame (m, rad).
        """
        d = self.Phi @ np.asarray(eta, dtype=float)
        return d[self.node_dofs[:, :3]], d[self.node_dofs[:, 3:]]


@lru_cache(maxsize=32)
@blas_threads()  # BLAS threads limited inside (COSIM_BLAS_THREADS, components.blas_threads)
def _modal_model_cached(n_bays: int, bay_width: float, height: float, r_outer: float,
                        r_inner: float, E: float, nu: float, rho: float, n_modes: int,
                        elements_per_beam: int, hub_mass: float, hub_inertia: tuple | None,
                        boom_length: float) -> ModalModel:
    if not (np.isfinite(hub_mass) and hub_mass > 0):
        raise ParameterError(f"modal_model.hub_mass = {hub_mass!r}: expected a mass > 0 (kg)")
    if not (np.isfinite(boom_length) and boom_length >= 0):
        raise ParameterError(f"modal_model.boom_length = {boom_length!r}: expected a length >= 0 (m)")
    if hub_inertia is None:
        jh = np.array(HUB.hub_inertia, dtype=float)
    else:
        if len(hub_inertia) != 9:
            raise ParameterError(
                f"modal_model.hub_inertia: expected 9 values (3x3 row-major, kg m2), got {len(hub_inertia)}"
            )
        jh = np.array(hub_inertia, dtype=float).reshape(3, 3)
        if not (np.all(np.isfinite(jh)) and np.allclose(jh, jh.T)
                and np.all(np.linalg.eigvalsh(0.5 * (jh + jh.T)) > 0)):
            raise ParameterError(
                "modal_model.hub_inertia: expected a symmetric positive definite 3x3 matrix (kg m2)"
            )
    material = Material(E=float(E), nu=float(nu), rho=float(rho))
    section = tube_section(float(r_outer), float(r_inner))
    truss = hoop_truss(n_bays, bay_width, height)
    fe = build_model(truss, elements_per_beam, material, section)
    modes = modal_analysis(fe, n_modes)
    Phi = modes.Phi
    labels, shares = mode_labels(fe, Phi)
    M = fe.M
    nodes = fe.mesh.nodes

    # antenna rigid mass properties from the consistent mass matrix
    Gt, Gr0 = rigid_body_modes(nodes, np.zeros(3))
    mt = Gt.T @ (M @ Gt)
    m_a = float(np.trace(mt) / 3.0)
    # first moment: Gt^T M Gr0 = sum_i m_i (-[r_i]x) = -m [c]x, and [c]x = [[0,-cz,cy],[cz,0,-cx],..]
    s = Gt.T @ (M @ Gr0)
    c_a = -np.array([s[2, 1], s[0, 2], s[1, 0]]) / m_a
    _, Gr_cm = rigid_body_modes(nodes, c_a)
    J_a_cm = Gr_cm.T @ (M @ Gr_cm)
    J_a_cm = 0.5 * (J_a_cm + J_a_cm.T)

    cfg_hub_pos = SpacecraftConfig(hub_mass, jh, boom_length).hub_position(truss.radius, truss.height)
    m_sys = m_a + hub_mass
    c_sys = (m_a * c_a + hub_mass * cfg_hub_pos) / m_sys

    def shift(J: np.ndarray, m: float, d: np.ndarray) -> np.ndarray:
        # parallel-axis theorem: inertia about a point offset by d from the mass centre
        return J + m * (d @ d * np.eye(3) - np.outer(d, d))

    J_a_sys = shift(J_a_cm, m_a, c_a - c_sys)
    J_tot = J_a_sys + shift(jh, hub_mass, cfg_hub_pos - c_sys)

    # delta = Phi^T M G about the system mass centre (eq. 22-24)
    _, G = rigid_body_modes(nodes, c_sys)
    delta = Phi.T @ (M @ G)

    # centrifugal fields: a_i = tr(S) r_i - S r_i, S = w w^T; the (j, k) entry of S
    # contributes delta_jk r_i - e_j r_ik to the translation of node i
    r = nodes - c_sys[None, :]
    qc = np.zeros((Phi.shape[1], 3, 3))
    for j in range(3):
        for k in range(3):
            fld = np.zeros((nodes.shape[0], 6))
            if j == k:
                fld[:, :3] += r
            fld[:, j] -= r[:, k]
            qc[:, j, k] = Phi.T @ (M @ fld.ravel())

    bm, by, bz = thermal_load_matrices(fe)
    nn = truss.n_nodes
    node_dofs = 6 * np.arange(nn)[:, None] + np.arange(6)[None, :]
    return ModalModel(
        truss=truss, fe=fe, omega=_frozen(modes.omega), Phi=_frozen(Phi),
        node_dofs=node_dofs, labels=tuple(labels), label_shares=_frozen(shares),
        delta=_frozen(delta), antenna_mass=m_a, antenna_cm=_frozen(c_a),
        antenna_inertia_about_cm=_frozen(J_a_cm), antenna_inertia_about_system_cm=_frozen(J_a_sys),
        hub_mass=float(hub_mass), hub_inertia=_frozen(jh), hub_position=_frozen(cfg_hub_pos),
        system_mass=m_sys, system_cm=_frozen(c_sys), system_cm_body=_frozen(c_sys - cfg_hub_pos),
        J_total=_frozen(0.5 * (J_tot + J_tot.T)),
        Q_mean=_frozen(np.asarray((bm.T @ Phi).T)), Q_y=_frozen(np.asarray((by.T @ Phi).T)),
        Q_z=_frozen(np.asarray((bz.T @ Phi).T)), Q_centrifugal=_frozen(qc),
    )


def modal_model(n_bays: int = TRUSS.n_bays, bay_width: float = TRUSS.bay_width, height: float = TRUSS.height,
                r_outer: float = TUBE.r_outer, r_inner: float = TUBE.r_inner, E: float = STEEL.E,
                nu: float = STEEL.nu, rho: float = STEEL.rho, n_modes: int = 3,
                elements_per_beam: int = TRUSS.elements_per_beam, hub_mass: float = HUB.hub_mass,
                hub_inertia: tuple | list | np.ndarray | None = None,
                boom_length: float = HUB.boom_length) -> ModalModel:
    """Modes of the clamped antenna and the spacecraft coupling data (cached).

    Parameters
    ----------
    n_bays, bay_width, height : int, float, float
        Hoop-truss geometry (paper: 16 bays, 2 m, 2 m; alternating diagonals,
        nodes 1 and N+1 clamped).
    r_outer, r_inner : float
        Tube radii (m), Table 4.
    E, nu, rho : float
        Material (Pa, -, kg/m3), Table 1.
    n_modes : int
        Number of kept modes (paper: 3).
    elements_per_beam : int
        Frame elements per beam.
    hub_mass : float
        kg (paper: 100).
    hub_inertia : sequence of 9 floats or None
        Hub inertia about its mass centre, 3x3 row-major (kg m^2); ``None``: the
        default of :data:`components.spacecraft.HUB` (fixed, whatever ``hub_mass``).
    boom_length : float
        Post-to-hub-mass-centre distance along x (m).

    Returns
    -------
    ModalModel
        Read-only; the same object for the same arguments.

    Raises
    ------
    ParameterError
        For any invalid argument (one line naming it).
    """
    if hub_inertia is None:  # canonical cache key: the explicit default inertia
        hub_inertia = HUB.hub_inertia
    hi = tuple(float(v) for v in np.ravel(hub_inertia))
    if not isinstance(n_bays, (int, np.integer)) or isinstance(n_bays, bool):
        raise ParameterError(f"modal_model.n_bays = {n_bays!r}: expected an integer >= 3")
    if not isinstance(n_modes, (int, np.integer)) or isinstance(n_modes, bool):
        raise ParameterError(f"modal_model.n_modes = {n_modes!r}: expected an integer >= 1")
    return _modal_model_cached(int(n_bays), float(bay_width), float(height), float(r_outer),
                               float(r_inner), float(E), float(nu), float(rho), int(n_modes),
                               int(elements_per_beam) if isinstance(elements_per_beam, (int, np.integer))
                               else elements_per_beam,
                               float(hub_mass), hi, float(boom_length))
