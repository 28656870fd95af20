"""Rigid-flexible coupled attitude dynamics of the spacecraft (paper eq. 22-24, 27).

Model
-----
Hybrid coordinates (paper Sections 2 and 4.1): the body frame has its origin at the
system mass centre and axes parallel to the antenna frame; the antenna's
clamped modes ``eta`` (mass-normalised, eigenvalues ``Lambda = diag(omega^2)``)
couple to the body rate ``w`` through ``delta = Phi^T M G``::

    J w' + delta^T eta'' + w x (J w + delta^T eta') = Tc                 (22)
    eta'' + 2 zeta Lambda^1/2 eta' + Lambda eta + delta w' = Phi^T P      (23)

Eliminating ``eta''`` gives the effective-inertia form of eq. (24) that this
component integrates::

    (J - delta^T delta) w' = -w x (J w + delta^T eta') + Tc + D,
    D = -delta^T (Phi^T P - Lambda eta - 2 zeta Lambda^1/2 eta')

``D`` (the flexible torque) comes from the structure component, computed from
its own state; ``eta'`` from the structure too (input ``eta_dot``, default 0).

Which gyroscopic term. Eq. (22) is Euler's law ``h' + w x h = Tc`` for the
total body-frame angular momentum ``h = J w + delta^T eta'`` (hub plus antenna,
to first order in the elastic motion), so the gyroscopic term is
``w x h = w x (J w + delta^T eta')``. With it, the inertial momentum
``R(q) h`` is conserved *exactly* by the model when ``Tc = 0`` whatever the
thermal load (internal forces); with the paper's ``w x (J w)`` it drifts at
``O(|w| |delta^T eta'|)``. We keep the full term; the difference is second
order in small quantities and invisible in the paper's figures.

Kinematics: a scalar-first unit quaternion ``q`` (body -> inertial),
``q' = 1/2 q (x) [0, w]``, renormalised after every sub-step; the Euler angles
are outputs only, in the 3-2-1 sequence of :mod:`components.kinematics`.

Step: classical RK4 over ``ceil(h / max_substep)`` equal sub-steps with the
inputs ``Tc``, ``D``, ``eta_dot`` held (zero-order hold).

Inputs linear in time (input derivatives, :attr:`Attitude.interpolates_inputs`): when
the master gives the inputs' first time derivatives at the start of the step, the
RK4 stages see ``Tc(s) = Tc + Tc' s``, ``D(s)``, ``eta_dot(s)`` and ``T_ext(s)`` likewise
at their own times ``s`` (:func:`linear_acceleration`, the time-dependent form of the
one RK4), so the step keeps RK4's order for inputs linear in time instead of the
``O(h^2)`` local error of holding them; ``theta_res``, ``eta_dot`` and the torques in the
outputs ``w_dot``, ``H``, ``euler``, ``q`` at the end of the step are the inputs there,
``u + u' h``. ``h_w`` and ``h_w_dot`` carry their own profile over the step (below) and
their derivatives are not used.

Outputs and inputs: like every component, the outputs are computed in
``initialize`` and at the end of ``step`` only, never when an input is set, so
the FMU has no direct feedthrough (``dependencies=""``). ``w_dot`` is the
right-hand side of eq. (24) at the new state with the inputs ``Tc``, ``D``,
``eta_dot`` held over the step just taken, and ``H`` uses the held ``eta_dot``;
a master that moves new inputs sees them reflected after the next step (a
coupling delay of one macro step, part of the co-simulation error the
monolithic reference measures).

``exchange = 'mean'`` makes the output ``w_dot`` the mean over the step just taken,
``(w(t + h) - w(t)) / h``, instead of eq. (24) at its end: with the structure's mean ``D``
(``StructureModal.exchange``) the converged exchange conserves the total momentum exactly
(docs/cosim.md, "Exchanging step means"). At initialisation it is eq. (24) at ``t0``.

Coupling data (``J``, ``delta``, modal frequencies) comes from
:func:`components.structure.coupling.modal_model`, computed once per parameter
set (cached), never typed in. ``coupling = 'rigid'`` keeps ``J`` but sets
``delta = 0`` (a rigid antenna); ``'hub_only'`` uses the hub alone
(``J = hub_inertia``, ``delta = 0``): the rigid-body limit used in the tests.
In both a system refuses a connection into ``D`` (:meth:`Attitude.unused_inputs`):
the structure's flexible torque has no deformation to come from on a rigid
antenna, and applied anyway it changes the momentum of a free body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .attitude_ext import angular_acceleration_ext
from .base import Choice, Component, Predicate, Range, input_port, output_port, parameter, substep_count
from .errors import ParameterError, StepError
from .kinematics import quat_from_rotation_vector, quat_multiply, quat_to_euler
from .spacecraft import HUB, STEEL, TRUSS, TUBE

__all__ = [
    "Attitude",
    "CouplingData",
    "InertiaCheck",
    "coupling_data",
    "inertia_problem",
    "effective_inertia",
    "angular_acceleration",
    "body_momentum",
    "rk4_attitude_step",
    "rk4_attitude_step_tv",
    "held_acceleration",
    "linear_acceleration",
    "DEFAULT_SUN_INERTIAL",
    "TRUSS_DEFAULTS",
]

def _paper_sun(beta0_deg: float = 60.0) -> tuple[float, float, float]:
    # the paper's lighting of bay 1 (Section 3.2): in that bay's face plane, beta0
    # from the ring axis z towards the chord from node 1 to node 2 (the same
    # direction as the thermal component's default sun_dir)
    from .structure.geometry import hoop_truss

    nodes = hoop_truss(TRUSS.n_bays, TRUSS.bay_width, TRUSS.height).nodes
    c = nodes[1] - nodes[0]
    c = c / np.linalg.norm(c)
    b = math.radians(beta0_deg)
    s = math.cos(b) * np.array([0.0, 0.0, 1.0]) + math.sin(b) * c
    return tuple(float(v) for v in s / np.linalg.norm(s))


#: Default sun direction in the inertial frame (= antenna frame at q = identity):
#: the paper's beta0 = 60 deg lighting (Section 3.2, Table 4): 60 deg from the
#: ring axis z towards the chord of bay 1 (node 1 to node 2), in that bay's
#: face plane, so bay 1's horizontal beams see beta = 60 deg, its vertical
#: 30 deg and its diagonals 75 and 15 deg.
DEFAULT_SUN_INERTIAL = _paper_sun(60.0)

#: Truss and material parameters passed to ``modal_model`` (from :mod:`components.spacecraft`).
TRUSS_DEFAULTS: dict[str, Any] = {
    "bay_width": TRUSS.bay_width,
    "height": TRUSS.height,
    "r_outer": TUBE.r_outer,
    "r_inner": TUBE.r_inner,
    "E": STEEL.E,
    "nu": STEEL.nu,
    "rho": STEEL.rho,
    "elements_per_beam": TRUSS.elements_per_beam,
}


# --------------------------------------------------------------------------- validation
def inertia_problem(value: Any, rigid: bool = True) -> str | None:
    """What is wrong with an inertia matrix, or ``None`` if it is physical.

    Parameters
    ----------
    value : array-like of 9 (row-major) or (3, 3)
        Inertia (kg m^2).
    rigid : bool
        A rigid body's inertia (the triangle inequality holds); ``False`` for
        an effective inertia such as ``J - delta^T delta``, which need only be
        symmetric positive definite.

    Returns
    -------
    str or None
        A one-line reason: not 9 finite values, not symmetric, not positive
        definite, or principal moments violating the triangle inequality
        ``I1 + I2 >= I3`` (true of every real mass distribution).
    """
    try:
        a = np.asarray(value, dtype=float).reshape(3, 3)
    except (TypeError, ValueError):
        return "9 values (row-major 3x3) are needed"
    if not np.all(np.isfinite(a)):
        return "not all finite"
    scale = max(np.abs(a).max(), 1e-300)
    asym = np.abs(a - a.T).max()
    if asym > 1e-9 * scale:
        return f"not symmetric (max |J - J^T| = {asym:.3g})"
    lam = np.linalg.eigvalsh(0.5 * (a + a.T))
    if lam[0] <= 0.0:
        return f"not positive definite (smallest principal moment {lam[0]:.6g})"
    if rigid and lam[0] + lam[1] < lam[2] * (1.0 - 1e-12):
        return (f"principal moments {lam[0]:.6g}, {lam[1]:.6g}, {lam[2]:.6g} violate the "
                f"triangle inequality I1 + I2 >= I3")
    return None


class InertiaCheck:
    """Port validator for a 3x3 inertia given as 9 row-major values.

    Behaves like :class:`components.base.Predicate` but its description says
    which requirement failed (symmetry, positive definiteness, triangle
    inequality). Create one per port (it remembers the last failure).
    """

    def __init__(self, rigid: bool = True) -> None:
        self._why: str | None = None
        self.rigid = rigid
        self._base = ("a symmetric positive-definite inertia (9 values, row-major, kg.m2)"
                      + (" whose principal moments satisfy the triangle inequality" if rigid else ""))

    def ok(self, value: Any) -> bool:
        """Whether ``value`` is a valid inertia matrix (see :func:`inertia_problem`)."""
        self._why = inertia_problem(value, self.rigid)
        return self._why is None

    def describe(self) -> str:
        """What was wrong with the last value checked, for error messages."""
        return self._base + (f"; this one is {self._why}" if self._why else "")


# --------------------------------------------------------------------------- coupling data
@dataclass(frozen=True)
class CouplingData:
    """What the attitude dynamics needs from the structural model.

    Attributes
    ----------
    J : ndarray (3, 3)
        Whole-spacecraft rigid inertia about the system mass centre (kg m^2).
    delta : ndarray (n_modes, 3)
        Rigid-elastic coupling ``Phi^T M G`` (kg^1/2 m).
    omega : ndarray (n_modes,)
        Modal angular frequencies (rad/s).
    J_eff : ndarray (3, 3)
        ``J - delta^T delta`` (the effective inertia of eq. 24).
    """

    J: np.ndarray
    delta: np.ndarray
    omega: np.ndarray

    @property
    def J_eff(self) -> np.ndarray:
        return effective_inertia(self.J, self.delta)


def coupling_data(*, n_modes: int = 3, n_bays: int = TRUSS.n_bays, hub_mass: float = HUB.hub_mass,
                  hub_inertia: Sequence[float] | None = None, boom_length: float | None = None,
                  coupling: str = "flexible", recoil: bool = True, **truss: Any) -> CouplingData:
    """Coupling data of the spacecraft, from the structural FEM (cached).

    The same computation as the structure component's
    (:func:`components.structure.coupling.modal_model`, with the same
    defaults), so the two always describe one spacecraft.

    Parameters
    ----------
    n_modes, n_bays : int
        Kept modes (paper: 3) and bays (paper: 16).
    hub_mass : float
        kg (paper: 100).
    hub_inertia : sequence of 9 floats, optional
        Row-major, about the hub's mass centre (default :data:`components.spacecraft.HUB`).
    boom_length : float, optional
        m (default :data:`components.spacecraft.HUB`).
    coupling : {'flexible', 'rigid', 'hub_only'}
        ``'rigid'`` zeroes ``delta``; ``'hub_only'`` returns the hub alone.
    recoil : bool
        Recoil modes (hub free to translate, the default) or the paper's
        hub-pinned clamped modes (:func:`components.structure.reduction.coupled_modes`).
    **truss
        ``bay_width, height, r_outer, r_inner, E, nu, rho, elements_per_beam``
        (defaults :data:`TRUSS_DEFAULTS`).

    Returns
    -------
    CouplingData
    """
    hub_j = np.asarray(HUB.hub_inertia if hub_inertia is None else hub_inertia, dtype=float).reshape(3, 3)
    boom = HUB.boom_length if boom_length is None else float(boom_length)
    if coupling == "hub_only":
        return CouplingData(hub_j.copy(), np.zeros((int(n_modes), 3)), np.zeros(int(n_modes)))
    from .structure.coupling import modal_model  # late: the structure is not needed for 'hub_only'
    from .structure.reduction import coupled_modes

    kw = {**TRUSS_DEFAULTS, **truss}
    kw["elements_per_beam"] = int(kw["elements_per_beam"])
    mm = modal_model(n_bays=int(n_bays), n_modes=int(n_modes), hub_mass=float(hub_mass),
                     hub_inertia=hub_j.ravel(), boom_length=boom, **kw)
    m = coupled_modes(mm, bool(recoil), False)
    J = np.array(m.J, dtype=float).reshape(3, 3)
    delta = np.array(m.delta, dtype=float).reshape(-1, 3)
    omega = np.array(m.omega, dtype=float).ravel()
    if coupling == "rigid":
        delta = np.zeros_like(delta)
    return CouplingData(J, delta, omega)


# --------------------------------------------------------------------------- physics
def effective_inertia(J: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """``J - delta^T delta`` (eq. 24), checked positive definite.

    Raises
    ------
    ParameterError
        If the effective inertia is not positive definite (the modal coupling
        is larger than the structure can carry: inconsistent data).
    """
    J = np.asarray(J, dtype=float).reshape(3, 3)
    delta = np.asarray(delta, dtype=float).reshape(-1, 3)
    je = J - delta.T @ delta
    je = 0.5 * (je + je.T)
    lam = np.linalg.eigvalsh(je)
    if lam[0] <= 0.0:
        raise ParameterError(
            f"effective inertia J - delta^T delta is not positive definite (eigenvalues {lam}); "
            "the coupling data is inconsistent"
        )
    return je


# Plain Python floats on the hot path: numpy's per-call overhead on 3-vectors
# (about 1 us per operation, 15 us for np.cross) was most of the attitude's step. The
# formulas and their order are those of the numpy version; the sums of the 3x3 products
# round differently from numpy's ``@`` (which uses fused multiply-adds) in the last bit.
def _floats(x: Any) -> list:
    if type(x) is np.ndarray:
        if x.dtype == float and x.ndim == 1:
            return x.tolist()
        return x.astype(float).ravel().tolist()
    return [float(v) for v in np.ravel(x)]


def _rows(a: Any, n: int | None = 3) -> list:
    # a matrix as nested lists of floats (given as such: as it is)
    if type(a) is list:
        return a
    return np.asarray(a, dtype=float).reshape(-1 if n is None else n, 3).tolist()


def _modal_momentum(delta: Any, eta_dot: Any) -> tuple[float, float, float]:
    # delta^T eta' (N m s), plain floats, summed over the modes in order
    c0 = c1 = c2 = 0.0
    for (d0, d1, d2), e in zip(_rows(delta, None), _floats(eta_dot)):
        c0 += d0 * e
        c1 += d1 * e
        c2 += d2 * e
    return c0, c1, c2


def body_momentum(w: np.ndarray, eta_dot: np.ndarray, J: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Total angular momentum in body axes, ``h = J w + delta^T eta'`` (N m s)."""
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = np.asarray(J, dtype=float).reshape(3, 3).tolist()
    w0, w1, w2 = _floats(w)
    c0, c1, c2 = _modal_momentum(delta, eta_dot)
    return np.array([j00 * w0 + j01 * w1 + j02 * w2 + c0, j10 * w0 + j11 * w1 + j12 * w2 + c1,
                     j20 * w0 + j21 * w1 + j22 * w2 + c2])


def held_acceleration(Tc: Any, D: Any, eta_dot: Any, J: Any, delta: Any,
                      J_eff_inv: Any) -> Callable[[Sequence[float]], tuple[float, float, float]]:
    """The right-hand side ``w -> w'`` of eq. (24) with the inputs held, in plain floats.

    Parameters
    ----------
    Tc, D : array (3,)
        Control and flexible torques (N m), held.
    eta_dot : array (n_modes,)
        Modal rates, held (zeros for the paper's gyroscopic term ``w x (J w)``).
    J, delta, J_eff_inv : arrays (3, 3), (n_modes, 3), (3, 3)
        Rigid inertia, coupling and ``(J - delta^T delta)^-1`` (arrays, or nested lists
        of floats, row by row).

    Returns
    -------
    callable
        ``f(w)`` for a sequence of 3 floats, returning a tuple of 3 floats:
        ``(J - delta^T delta)^-1 (Tc + D - w x (J w + delta^T eta'))``. What
        :func:`rk4_attitude_step` integrates.
    """
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = _rows(J)
    (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = _rows(J_eff_inv)
    c0, c1, c2 = _modal_momentum(delta, eta_dot)
    a0, a1, a2 = _floats(Tc)
    b0, b1, b2 = _floats(D)
    t0, t1, t2 = a0 + b0, a1 + b1, a2 + b2

    def wdot(w: Sequence[float]) -> tuple[float, float, float]:
        w0, w1, w2 = w
        h0 = j00 * w0 + j01 * w1 + j02 * w2 + c0           # h = J w + delta^T eta'
        h1 = j10 * w0 + j11 * w1 + j12 * w2 + c1
        h2 = j20 * w0 + j21 * w1 + j22 * w2 + c2
        r0 = t0 - (w1 * h2 - w2 * h1)                      # Tc + D - w x h
        r1 = t1 - (w2 * h0 - w0 * h2)
        r2 = t2 - (w0 * h1 - w1 * h0)
        return (i00 * r0 + i01 * r1 + i02 * r2, i10 * r0 + i11 * r1 + i12 * r2,
                i20 * r0 + i21 * r1 + i22 * r2)
    return wdot


def linear_acceleration(Tc: Any, dTc: Any, D: Any, dD: Any, eta_dot: Any, deta_dot: Any, J: Any, delta: Any,
                        J_eff_inv: Any) -> Callable[[float, Sequence[float]], tuple[float, float, float]]:
    """The right-hand side ``(s, w) -> w'`` of eq. (24) with inputs linear in time, in plain floats.

    Parameters
    ----------
    Tc, dTc, D, dD : array (3,)
        Control and flexible torques (N m) at the start of the step and their rates (N m/s).
    eta_dot, deta_dot : array (n_modes,)
        Modal rates at the start of the step and their rates.
    J, delta, J_eff_inv : arrays (3, 3), (n_modes, 3), (3, 3)
        As :func:`held_acceleration`.

    Returns
    -------
    callable
        ``f(s, w)``, ``s`` the time since the start of the step:
        ``(J - delta^T delta)^-1 (Tc(s) + D(s) - w x (J w + delta^T eta'(s)))`` with
        ``u(s) = u + u' s``; what :func:`rk4_attitude_step_tv` integrates.
    """
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = _rows(J)
    (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = _rows(J_eff_inv)
    c0, c1, c2 = _modal_momentum(delta, eta_dot)
    e0, e1, e2 = _modal_momentum(delta, deta_dot)
    a0, a1, a2 = (x + y for x, y in zip(_floats(Tc), _floats(D)))
    b0, b1, b2 = (x + y for x, y in zip(_floats(dTc), _floats(dD)))

    def wdot(s: float, w: Sequence[float]) -> tuple[float, float, float]:
        w0, w1, w2 = w
        h0 = j00 * w0 + j01 * w1 + j02 * w2 + c0 + s * e0   # h = J w + delta^T eta'(s)
        h1 = j10 * w0 + j11 * w1 + j12 * w2 + c1 + s * e1
        h2 = j20 * w0 + j21 * w1 + j22 * w2 + c2 + s * e2
        r0 = a0 + s * b0 - (w1 * h2 - w2 * h1)             # Tc(s) + D(s) - w x h
        r1 = a1 + s * b1 - (w2 * h0 - w0 * h2)
        r2 = a2 + s * b2 - (w0 * h1 - w1 * h0)
        return (i00 * r0 + i01 * r1 + i02 * r2, i10 * r0 + i11 * r1 + i12 * r2,
                i20 * r0 + i21 * r1 + i22 * r2)
    return wdot


def angular_acceleration(w: np.ndarray, Tc: np.ndarray, D: np.ndarray, eta_dot: np.ndarray,
                         J: np.ndarray, delta: np.ndarray, J_eff_inv: np.ndarray) -> np.ndarray:
    """Body angular acceleration from eq. (24) (rad/s^2).

    ``w' = (J - delta^T delta)^-1 (-w x (J w + delta^T eta') + Tc + D)``.
    """
    return np.array(held_acceleration(Tc, D, eta_dot, J, delta, J_eff_inv)(_floats(w)))


def rk4_attitude_step(q: np.ndarray, w: np.ndarray, h: float, n_sub: int,
                      wdot: Callable[[Sequence[float]], Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``(q, w)`` by ``h`` with ``n_sub`` RK4 sub-steps, renormalising ``q``.

    Parameters
    ----------
    q, w : array-like
        Quaternion (4,) and body rate (3,).
    h : float
        Step (s).
    n_sub : int
        Number of equal sub-steps.
    wdot : callable
        ``w -> w'`` with the inputs held, called with a sequence of 3 floats and
        returning 3 numbers (:func:`held_acceleration`; a function of an ndarray
        such as :func:`angular_acceleration` works too).

    Returns
    -------
    q, w : ndarray (4,), (3,)

    See Also
    --------
    rk4_attitude_step_tv : the same integrator for a right-hand side ``w'(s, w)``.
    """
    return _rk4(q, w, h, n_sub, wdot, False)


def rk4_attitude_step_tv(q: np.ndarray, w: np.ndarray, h: float, n_sub: int,
                         wdot: Callable[[float, Sequence[float]], Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``(q, w)`` by ``h`` with ``n_sub`` RK4 sub-steps of ``w' = wdot(s, w)``, ``s`` from 0 to ``h``.

    The time-dependent form of :func:`rk4_attitude_step` (the orbit scenario's
    wheel momentum changes over the step, :mod:`components.attitude_ext`): the
    same integrator, with the stage times ``s``, ``s + dt/2``, ``s + dt`` of each
    sub-step given to ``wdot`` (called with the time and a sequence of 3 floats,
    returning 3 numbers). ``q`` is renormalised after every sub-step with
    ``numpy.linalg.norm`` (BLAS), as this form always was; the time-invariant
    form uses the plain-float norm, which differs from it in the last bit now
    and then, so each keeps its results bit for bit.
    """
    return _rk4(q, w, h, n_sub, wdot, True)


def _rk4(q: Any, w: Any, h: float, n_sub: int, wdot: Callable, timed: bool) -> tuple[np.ndarray, np.ndarray]:
    # The one RK4 of the attitude, in plain floats: q' = 1/2 q (x) [0, w] inline
    # (components.kinematics.quat_derivative), w' = wdot(w), or wdot(s, w) with ``timed``.
    # The time-invariant form (the paper's run) renormalises q with the plain-float norm,
    # the time-dependent one with numpy's: numpy's norm of 4 floats is BLAS ddot, whose
    # sum rounds differently in the last bit (fused multiply-adds) in about one case in
    # ten, and each form keeps the numbers it always gave, bit for bit.
    dt = h / n_sub
    hd, d6 = 0.5 * dt, dt / 6.0
    q0, q1, q2, q3 = _floats(q)
    w0, w1, w2 = _floats(w)
    for i in range(n_sub):
        if timed:
            s = i * dt
            a0, a1, a2 = wdot(s, (w0, w1, w2))
        else:
            a0, a1, a2 = wdot((w0, w1, w2))
        k10 = 0.5 * (-q1 * w0 - q2 * w1 - q3 * w2)
        k11 = 0.5 * (q0 * w0 + q2 * w2 - q3 * w1)
        k12 = 0.5 * (q0 * w1 + q3 * w0 - q1 * w2)
        k13 = 0.5 * (q0 * w2 + q1 * w1 - q2 * w0)
        u0, u1, u2 = w0 + hd * a0, w1 + hd * a1, w2 + hd * a2
        p0, p1, p2, p3 = q0 + hd * k10, q1 + hd * k11, q2 + hd * k12, q3 + hd * k13
        b0, b1, b2 = wdot(s + hd, (u0, u1, u2)) if timed else wdot((u0, u1, u2))
        k20 = 0.5 * (-p1 * u0 - p2 * u1 - p3 * u2)
        k21 = 0.5 * (p0 * u0 + p2 * u2 - p3 * u1)
        k22 = 0.5 * (p0 * u1 + p3 * u0 - p1 * u2)
        k23 = 0.5 * (p0 * u2 + p1 * u1 - p2 * u0)
        u0, u1, u2 = w0 + hd * b0, w1 + hd * b1, w2 + hd * b2
        p0, p1, p2, p3 = q0 + hd * k20, q1 + hd * k21, q2 + hd * k22, q3 + hd * k23
        c0, c1, c2 = wdot(s + hd, (u0, u1, u2)) if timed else wdot((u0, u1, u2))
        k30 = 0.5 * (-p1 * u0 - p2 * u1 - p3 * u2)
        k31 = 0.5 * (p0 * u0 + p2 * u2 - p3 * u1)
        k32 = 0.5 * (p0 * u1 + p3 * u0 - p1 * u2)
        k33 = 0.5 * (p0 * u2 + p1 * u1 - p2 * u0)
        u0, u1, u2 = w0 + dt * c0, w1 + dt * c1, w2 + dt * c2
        p0, p1, p2, p3 = q0 + dt * k30, q1 + dt * k31, q2 + dt * k32, q3 + dt * k33
        e0, e1, e2 = wdot(s + dt, (u0, u1, u2)) if timed else wdot((u0, u1, u2))
        k40 = 0.5 * (-p1 * u0 - p2 * u1 - p3 * u2)
        k41 = 0.5 * (p0 * u0 + p2 * u2 - p3 * u1)
        k42 = 0.5 * (p0 * u1 + p3 * u0 - p1 * u2)
        k43 = 0.5 * (p0 * u2 + p1 * u1 - p2 * u0)
        q0 += d6 * (k10 + 2 * k20 + 2 * k30 + k40)
        q1 += d6 * (k11 + 2 * k21 + 2 * k31 + k41)
        q2 += d6 * (k12 + 2 * k22 + 2 * k32 + k42)
        q3 += d6 * (k13 + 2 * k23 + 2 * k33 + k43)
        w0 += d6 * (a0 + 2 * b0 + 2 * c0 + e0)
        w1 += d6 * (a1 + 2 * b1 + 2 * c1 + e1)
        w2 += d6 * (a2 + 2 * b2 + 2 * c2 + e2)
        if timed:
            n = float(np.linalg.norm(np.array([q0, q1, q2, q3])))
        else:
            n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        q0, q1, q2, q3 = q0 / n, q1 / n, q2 / n, q3 / n
    return np.array([q0, q1, q2, q3]), np.array([w0, w1, w2])


def _nonzero_finite(v: Any) -> bool:
    a = np.asarray(v, dtype=float)
    return bool(np.all(np.isfinite(a)) and np.linalg.norm(a) > 0)


# --------------------------------------------------------------------------- component
class Attitude(Component):
    """Rigid-flexible coupled attitude dynamics, eq. (24), quaternion inside.

    Ports
    -----
    parameters
        ``hub_mass`` (kg), ``hub_inertia`` (9, kg.m2, row-major, about the hub
        mass centre), ``boom_length`` (m), ``n_modes`` and ``n_bays``
        (structural), truss/material data ``bay_width, height, r_outer,
        r_inner, E, nu, rho, elements_per_beam`` (passed to ``modal_model``),
        ``coupling`` ('flexible', 'rigid', 'hub_only'), ``eta_init`` ('given',
        'static': the structure's start, the initial ``w_dot`` rigid), ``q0`` (4, scalar
        first, body -> inertial), ``w0`` (3, rad/s), ``sun_inertial`` (3),
        ``max_substep`` (s).
    inputs
        ``Tc`` (3, N.m), ``D`` (3, N.m), ``eta_dot`` (n_modes, modal rates),
        ``theta_res`` (3, rad); orbit scenario (default 0, paper unchanged):
        ``T_ext`` (3, N.m), ``h_w`` and ``h_w_dot`` (3, wheel momentum and
        its rate, :mod:`components.attitude_ext`).
    outputs
        ``euler`` (3, rad; roll, pitch, yaw, 3-2-1), ``gimbal_lock`` (Boolean),
        ``w`` (3, rad/s), ``w_dot`` (3, rad/s2), ``q`` (4), ``sun_dir`` (3,
        body/antenna frame), ``H`` (3, N.m.s, inertial total angular momentum).
    """

    model_name = "Attitude"
    #: the hub attitude is turned by the structure's theta_res; w_dot is eq. (24) with the held
    #: torques, H the momentum with the modal and wheel terms
    initial_dependencies = {
        **{o: ("theta_res",) for o in ("euler", "gimbal_lock", "q", "sun_dir")},
        "w_dot": ("Tc", "D", "eta_dot", "T_ext", "h_w"),
        "H": ("eta_dot", "h_w"),
    }
    model_description = ("Rigid-flexible coupled attitude dynamics of a spacecraft with a hoop-truss "
                         "antenna (effective-inertia form of eq. 24, Liu et al. 2022), quaternion state")
    default_experiment = (0.0, 10.0, 1e-3)
    structural_defaults = {"n_modes": 3, "n_bays": TRUSS.n_bays}
    #: the RK4 stages see linear inputs (the module docstring)
    interpolates_inputs = True
    input_derivative_order = 1
    #: the inputs whose derivatives the step uses (h_w, h_w_dot carry their own profile)
    _LINEAR_INPUTS = ("Tc", "D", "eta_dot", "theta_res", "T_ext")

    def declare_ports(self):
        cfg = HUB
        n = int(self.structural["n_modes"])
        pos = Range(0.0, None, lo_open=True)
        t = TRUSS_DEFAULTS
        return [
            parameter("hub_mass", cfg.hub_mass, "kg", "hub (rigid main body) mass; paper Mb = 100 kg", check=pos),
            parameter("hub_inertia", np.asarray(cfg.hub_inertia).ravel().tolist(), "kg.m2",
                      "hub inertia about its mass centre, row-major 3x3 (not in the paper: SMAP-like box, "
                      "see components/spacecraft.py)", size=9, check=InertiaCheck()),
            parameter("boom_length", cfg.boom_length, "m",
                      "clamped post to hub mass centre (not in the paper; components/spacecraft.py)",
                      check=Range(0.0, None)),
            parameter("n_modes", 3, "", "kept antenna modes (paper: 3)", type="Integer",
                      check=Range(1, None), structural=True),
            parameter("n_bays", TRUSS.n_bays, "", "hoop-truss bays (paper: 16)", type="Integer",
                      check=Range(3, None), structural=True),
            parameter("bay_width", t["bay_width"], "m", "chord length L", check=pos),
            parameter("height", t["height"], "m", "ring separation", check=pos),
            parameter("r_outer", t["r_outer"], "m", "tube outer radius R", check=pos),
            parameter("r_inner", t["r_inner"], "m", "tube inner radius r", check=pos),
            parameter("E", t["E"], "Pa", "Young's modulus", check=pos),
            parameter("nu", t["nu"], "", "Poisson's ratio", check=Range(-1.0, 0.5, lo_open=True, hi_open=True)),
            parameter("rho", t["rho"], "kg/m3", "tube density", check=pos),
            parameter("elements_per_beam", TRUSS.elements_per_beam, "", "frame elements per beam", type="Integer", check=Range(1, None)),
            parameter("recoil", True, "", "recoil modes (hub free to translate); false: the paper's "
                      "hub-pinned clamped modes (must match the structure's)", type="Boolean"),
            parameter("torque_model", "physical", "", "'physical' (gyroscopic term of the total momentum) "
                      "or 'external_torque' (the paper's w x (J w), with the structure's torque_model = "
                      "'external_torque': D without eq. 24's modal restoring term)",
                      type="String", check=Choice(("physical", "external_torque"))),
            parameter("eta_init", "given", "", "the structure's initial modal state (must match the structure's "
                      "eta_init): 'static' (at rest in its quasi-static deformation) makes the initial w_dot the "
                      "rigid spacecraft's J^-1 (T - w x h), independent of D", type="String",
                      check=Choice(("given", "static"))),
            parameter("coupling", "flexible", "",
                      "'flexible' (FEM delta), 'rigid' (delta = 0, same J), 'hub_only' (J = hub_inertia)",
                      type="String", check=Choice(("flexible", "rigid", "hub_only"))),
            parameter("exchange", "end", "", "what the output w_dot is after a step: 'end' (eq. 24 at the end of "
                      "the step) or 'mean' (Delta w / h, its exact mean over the step: the momentum-conserving "
                      "exchange with a structure publishing its mean D)", type="String",
                      check=Choice(("end", "mean"))),
            parameter("q0", [1.0, 0.0, 0.0, 0.0], "", "initial quaternion, scalar first, body -> inertial",
                      size=4, check=Predicate(_nonzero_finite, "a non-zero finite quaternion (it is normalised)")),
            parameter("w0", [0.0, 0.0, 0.0], "rad/s", "initial body rate", size=3, check=Range()),
            parameter("sun_inertial", list(DEFAULT_SUN_INERTIAL), "",
                      "sun direction in the inertial frame (normalised); default the paper's beta0 = 60 deg "
                      "lighting of bay 1 (60 deg from the ring axis towards the chord node 1 -> 2)", size=3,
                      check=Predicate(_nonzero_finite, "a non-zero finite direction")),
            parameter("max_substep", 1e-2, "s", "largest RK4 sub-step inside one step", check=pos),
            input_port("Tc", "N.m", "control torque, body axes", size=3),
            input_port("D", "N.m", "flexible torque on the hub from the structure (eq. 24)", size=3),
            input_port("eta_dot", "", "modal rates from the structure (for J w + delta^T eta_dot)", size=n),
            input_port("theta_res", "rad", "hub rotation from the structure's static correction, added to the "
                       "integrated attitude", size=3),
            input_port("T_ext", "N.m", "external torque, body axes (gravity gradient from Orbit.T_gg)", size=3),
            input_port("h_w", "N.m.s", "reaction-wheel momentum, body axes, at the end of the step "
                       "(Wheels.h_w, wheels stepped first; gyroscopic term w x h_w)", size=3),
            input_port("h_w_dot", "N.m", "mean rate of h_w over the step (Wheels.h_w_dot)", size=3),
            output_port("euler", "rad", "roll, pitch, yaw (3-2-1 sequence; roll = 0 at gimbal lock)", size=3),
            output_port("gimbal_lock", "", "pitch at +-90 deg: roll/yaw not separable", type="Boolean",
                        start=False),
            output_port("w", "rad/s", "body angular rate", size=3),
            output_port("w_dot", "rad/s2", "body angular acceleration (eq. 24, latest inputs)", size=3),
            output_port("q", "", "attitude quaternion, scalar first, body -> inertial", size=4,
                        start=[1.0, 0.0, 0.0, 0.0]),
            output_port("sun_dir", "", "sun direction in the body (antenna) frame = R(q)^T sun_inertial",
                        size=3, start=list(DEFAULT_SUN_INERTIAL)),
            output_port("H", "N.m.s", "total angular momentum R(q) (J w + delta^T eta_dot + h_w), inertial frame",
                        size=3),
        ]

    def check_structural(self) -> None:
        """``n_bays`` within the truss bounds, ``1 <= n_modes <=`` the free DOFs of the finest truss."""
        from .structure.geometry import MAX_ELEMENTS_PER_BEAM, check_truss_size

        n = self.structural["n_bays"]
        check_truss_size(n, 1, self.instance_name)
        n_free = 6 * (2 * n + 4 * n * (MAX_ELEMENTS_PER_BEAM - 1)) - 12
        nm = self.structural["n_modes"]
        if not 1 <= nm <= n_free:
            raise ParameterError(f"{self.instance_name}.n_modes = {nm}: expected at least 1 and at most {n_free} "
                                 f"(the free DOFs of a truss of {n} bays)")

    @classmethod
    def unused_inputs(cls, parameters: Mapping[str, Any]) -> dict[str, str]:
        """``D`` with ``coupling`` 'rigid' or 'hub_only': a rigid antenna exerts no flexible torque.

        The structure's ``D`` (eq. 24) comes from the antenna's deformation; with ``delta = 0``
        applying it to a rigid body breaks the conservation of its angular momentum.
        """
        coupling = parameters.get("coupling", "flexible")
        if coupling in ("rigid", "hub_only"):
            return {"D": f"coupling = {coupling!r} models a rigid antenna (delta = 0), which exerts no flexible "
                         "torque; remove the connection into D or use coupling = 'flexible'"}
        return {}

    # ---------------------------------------------------------------- life cycle
    def coupling(self) -> CouplingData:
        """Coupling data for the current parameters (from the structural FEM, cached)."""
        truss = {k: self[k] for k in TRUSS_DEFAULTS}
        return coupling_data(n_modes=self.structural["n_modes"], n_bays=self.structural["n_bays"],
                             hub_mass=self["hub_mass"], hub_inertia=self["hub_inertia"],
                             boom_length=self["boom_length"], coupling=self["coupling"],
                             recoil=bool(self["recoil"]), **truss)

    def on_initialize(self, t0: float) -> None:
        if self["r_inner"] >= self["r_outer"]:
            raise ParameterError(f"{self.instance_name}.r_inner = {self['r_inner']!r}: expected < r_outer "
                                 f"= {self['r_outer']!r}")
        cd = self.coupling()
        J_eff = effective_inertia(cd.J, cd.delta)
        q = np.asarray(self["q0"], dtype=float)
        s = np.asarray(self["sun_inertial"], dtype=float)
        self.state = {
            "q": q / np.linalg.norm(q),
            "w": np.asarray(self["w0"], dtype=float).copy(),
            "J": cd.J, "delta": cd.delta, "J_eff_inv": np.linalg.inv(J_eff),
            "sun": s / np.linalg.norm(s),
        }
        self._outputs()
        if self["eta_init"] == "static":
            self.put("w_dot", self._rigid_acceleration())

    def _rigid_acceleration(self) -> np.ndarray:
        # the structure at rest in its quasi-static deformation (StructureModal.eta_init = 'static')
        # moves with the hub: eq. (22) with eta'' = 0, J w' = Tc + T_ext - w x (J w + h_w), and eq. (24)
        # agrees with it once the structure sees this w' (its D = -delta^T delta w' at rest). Not from
        # the input D: that loop's fixed-point iteration (the initialisation sweep) has the gain
        # (J - delta^T delta)^-1 delta^T delta, 17.9 for the paper's spacecraft, and diverges
        st = self.state
        torque = np.asarray(self["Tc"], dtype=float) + self["T_ext"]
        return angular_acceleration_ext(st["w"], torque, np.zeros(st["delta"].shape[0]),
                                        np.asarray(self["h_w"], dtype=float), st["J"], st["delta"],
                                        np.linalg.inv(st["J"]))

    def on_step(self, t: float, h: float) -> None:
        if self["exchange"] == "mean":
            # the mean of w' over the step: the w' the structure must see for the exchanged
            # momentum to balance (components/structure/component.py, "What D is after a step")
            w = self.state["w"]
            self._step(t, h)
            self.put("w_dot", (self.state["w"] - w) / h)
        else:
            self._step(t, h)

    def _step(self, t: float, h: float) -> None:
        if self.has_input_derivatives:
            self._step_linear_inputs(t, h)
            return
        st = self.state
        Tc = self["Tc"]
        D = self["D"]
        ed = self._gyro_eta_dot()
        J, delta, Jinv = self._coefficients()
        wdot = held_acceleration(Tc, D, ed, J, delta, Jinv)
        n_sub = substep_count(h, self["max_substep"], self.instance_name, "max_substep is too small")
        if self._environment():
            q, w = self._step_environment(h, n_sub, np.asarray(Tc, dtype=float) + D, np.asarray(ed, dtype=float))
        else:
            q, w = rk4_attitude_step(st["q"], st["w"], h, n_sub, wdot)
        if not math.isfinite(math.fsum(q.tolist()) + math.fsum(w.tolist())):
            raise StepError(f"{self.instance_name}: non-finite attitude state at t = {t + h:.9g} s")
        st["q"], st["w"] = q, w
        self._outputs(wdot)

    def _step_linear_inputs(self, t: float, h: float) -> None:
        # the RK4 of on_step in its time-dependent form, the inputs u(s) = u + u' s at the stage times
        st = self.state
        J, delta, Jinv = self._coefficients()
        d = {k: self.input_derivative(k) for k in self._LINEAR_INPUTS}
        ed = self._gyro_eta_dot()
        ded = d["eta_dot"] if self["torque_model"] != "external_torque" else np.zeros_like(d["eta_dot"])
        n_sub = substep_count(h, self["max_substep"], self.instance_name, "max_substep is too small")
        if self._environment():
            # components/attitude_ext.py, as _step_environment, with the torques and eta' linear
            torque = np.asarray(self["Tc"], dtype=float) + self["D"] + self["T_ext"]
            dtorque = d["Tc"] + d["D"] + d["T_ext"]
            edv, dedv = np.asarray(ed, dtype=float), np.asarray(ded, dtype=float)
            hwd = np.asarray(self["h_w_dot"], dtype=float)
            hw0 = np.asarray(self["h_w"], dtype=float) - h * hwd
            Ja, da, Ia = st["J"], st["delta"], st["J_eff_inv"]
            q, w = rk4_attitude_step_tv(st["q"], st["w"], h, n_sub,
                                        lambda s, w_: angular_acceleration_ext(
                                            np.asarray(w_, dtype=float), torque + s * dtorque, edv + s * dedv,
                                            hw0 + s * hwd, Ja, da, Ia).tolist())
        else:
            q, w = rk4_attitude_step_tv(st["q"], st["w"], h, n_sub,
                                        linear_acceleration(self["Tc"], d["Tc"], self["D"], d["D"], ed, ded,
                                                            J, delta, Jinv))
        if not math.isfinite(math.fsum(q.tolist()) + math.fsum(w.tolist())):
            raise StepError(f"{self.instance_name}: non-finite attitude state at t = {t + h:.9g} s")
        st["q"], st["w"] = q, w
        # the outputs at the end of the step see the inputs there, u + u' h: put for the outputs,
        # then the inputs the master set are put back
        kept = {k: self.values[k] for k in self._LINEAR_INPUTS}
        try:
            for k in self._LINEAR_INPUTS:
                self.put(k, np.asarray(kept[k], dtype=float) + h * d[k])
            self._outputs()
        finally:
            for k, v in kept.items():
                self.put(k, v)

    # ---------------------------------------------------------------- orbit scenario terms
    def _environment(self) -> bool:
        """Whether an external torque or wheel momentum is connected (else the paper's equations, untouched)."""
        return bool(self["T_ext"].any() or self["h_w"].any() or self["h_w_dot"].any())

    def _step_environment(self, h: float, n_sub: int, TcD: np.ndarray, ed: np.ndarray):
        # components/attitude_ext.py: T_ext and w x h_w(s), with h_w the wheel momentum at the END of
        # the step (Gauss-Seidel, wheels before attitude) and h_w(s) = h_w - (h - s) h_w_dot over it
        st = self.state
        J, delta, Jinv = st["J"], st["delta"], st["J_eff_inv"]
        torque = TcD + np.asarray(self["T_ext"], dtype=float)
        hwd = np.asarray(self["h_w_dot"], dtype=float)
        hw0 = np.asarray(self["h_w"], dtype=float) - h * hwd
        return rk4_attitude_step_tv(st["q"], st["w"], h, n_sub,
                                    lambda s, w_: angular_acceleration_ext(w_, torque, ed, hw0 + s * hwd,
                                                                           J, delta, Jinv).tolist())

    # ---------------------------------------------------------------- outputs
    def _gyro_eta_dot(self) -> np.ndarray:
        # 'external_torque' keeps the paper's gyroscopic term w x (J w): no modal momentum in it
        if self["torque_model"] == "external_torque":
            return np.zeros_like(self["eta_dot"], dtype=float)
        return self["eta_dot"]

    def _coefficients(self) -> tuple[list, list, list]:
        # J, delta, J_eff_inv of the state as nested lists of floats, converted once (again
        # when set_state or initialize puts other arrays in the state: the cache holds them)
        st = self.state
        c = getattr(self, "_coef", None)
        if c is None or c[0] is not st["J"] or c[1] is not st["delta"] or c[2] is not st["J_eff_inv"]:
            c = (st["J"], st["delta"], st["J_eff_inv"],
                 (st["J"].tolist(), st["delta"].tolist(), st["J_eff_inv"].tolist()))
            self._coef = c
        return c[3]

    def _rates(self, wdot: Callable[[Sequence[float]], tuple] | None = None) -> None:
        # w_dot: eq. (24) at the new state with the held inputs (``wdot``: the step's right-hand
        # side, built from the same inputs); H = R(q) (J w + delta^T eta_dot), plain floats
        st = self.state
        J, delta, Jinv = self._coefficients()
        if wdot is None:
            wdot = held_acceleration(self["Tc"], self["D"], self._gyro_eta_dot(), J, delta, Jinv)
        w = st["w"].tolist()
        self.put("w_dot", np.array(wdot(w)))
        (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = J
        c0, c1, c2 = _modal_momentum(delta, self["eta_dot"])
        w0, w1, w2 = w
        hb = (j00 * w0 + j01 * w1 + j02 * w2 + c0, j10 * w0 + j11 * w1 + j12 * w2 + c1,
              j20 * w0 + j21 * w1 + j22 * w2 + c2)
        self.put("H", np.array(_rotate(st["q"].tolist(), hb, False)))
        if self._environment():  # the orbit scenario's terms (components/attitude_ext.py)
            hw = np.asarray(self["h_w"], dtype=float)  # the wheel momentum at the time reached
            torque = np.asarray(self["Tc"], dtype=float) + self["D"] + self["T_ext"]
            self.put("w_dot", np.asarray(angular_acceleration_ext(st["w"], torque, np.asarray(self._gyro_eta_dot(), dtype=float),
                                                                   hw, st["J"], st["delta"], st["J_eff_inv"]), dtype=float))
            self.put("H", np.array(_rotate(st["q"].tolist(), (hb[0] + hw[0], hb[1] + hw[1], hb[2] + hw[2]), False)))

    def hub_quaternion(self) -> np.ndarray:
        """Attitude of the hub: the integrated ``q`` turned by the structure's ``theta_res`` (body axes)."""
        th = self["theta_res"]
        q = self.state["q"]
        if not any(th.tolist()) or self["coupling"] != "flexible":  # a rigid antenna does not deform
            return q
        return quat_multiply(q, quat_from_rotation_vector(th))

    def _outputs(self, wdot: Callable[[Sequence[float]], tuple] | None = None) -> None:
        st = self.state
        q = self.hub_quaternion()
        ql = q.tolist()
        euler, lock = quat_to_euler(ql)
        self.put("euler", euler)
        self.put("gimbal_lock", lock)
        self.put("w", st["w"].copy())
        self.put("q", np.array(ql))
        self.put("sun_dir", np.array(_rotate(ql, st["sun"].tolist(), True)))
        self._rates(wdot)


def _rotate(q: Sequence[float], v: Sequence[float], inverse: bool) -> tuple[float, float, float]:
    # R(q) v, or R(q)^T v with ``inverse``: the matrix of components.kinematics.quat_to_dcm
    # (from q / |q|) applied in plain floats
    q0, q1, q2, q3 = q
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0, q1, q2, q3 = q0 / n, q1 / n, q2 / n, q3 / n
    r00, r01, r02 = 1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)
    r10, r11, r12 = 2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)
    r20, r21, r22 = 2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)
    v0, v1, v2 = v
    if inverse:
        return (r00 * v0 + r10 * v1 + r20 * v2, r01 * v0 + r11 * v1 + r21 * v2,
                r02 * v0 + r12 * v1 + r22 * v2)
    return (r00 * v0 + r01 * v1 + r02 * v2, r10 * v0 + r11 * v1 + r12 * v2,
            r20 * v0 + r21 * v1 + r22 * v2)
