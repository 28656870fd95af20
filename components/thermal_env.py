"""Orbit environment of the thermal component: eclipse, Earth infrared and albedo, periodic start.

In geometric mode the thermal component (:mod:`components.thermal`) takes,
besides ``sun_dir``, the outputs of :class:`components.orbit.Orbit`:

* ``shadow`` (lit fraction of the solar disc) multiplies the direct solar
  forcing (and ``S_normal``);
* ``nadir_dir``, ``q_ir`` and ``q_albedo`` (fluxes on a plate facing nadir)
  add an Earth forcing per beam.

**View-factor approximation of the Earth loads.** The Earth's diffuse
radiation is treated as a collimated flux from the nadir direction ``n`` of
the magnitude a nadir-facing plate receives: a beam of axis ``e`` then
absorbs, per unit outer area, the mean ``q |n_perp| / pi`` and the first
harmonic ``q n_perp / 2`` along the projection ``n_perp = (n.ey, n.ez)`` of
``n`` on its cross-section, exactly as for the sun in eq. (18), with
``q = eps q_ir + alpha_s q_albedo`` (grey surface: the infrared
absorptivity is the emissivity). Exact for a flat plate facing nadir; for a
cylinder it ignores that the Earth fills 130 deg of the sky at 685 km, which
spreads the load more evenly around the tube (the mean over the cylinder of a
diffuse hemisphere is larger and its first harmonic smaller than this
approximation gives). No shadowing of the Earth by the truss.

With ``shadow = 1`` and ``q_ir = q_albedo = 0`` (the defaults) the thermal
component does not call anything here: paper runs are unchanged bit for bit.

**Orbit-periodic start** (:func:`periodic_state`): the state that repeats
after one orbit, found by relaxation: the thermal component is driven over
whole orbits by an :class:`~components.orbit.Orbit` (fixed attitude) until
the state changes by less than ``tol`` over one orbit. The slowest time
constant (the mean temperature in eclipse, ``C / (4 sigma eps T^3)``, about
1 h at 200 K) is shorter than an orbit, so the fixed-point iteration contracts
by about ``exp(-T_orbit / tau)`` per orbit. The state is passed to the
component with ``T_init = 'given'`` and the ``T_mean0``, ``T_y0``, ``T_z0``
parameters (so the FMU takes it too).
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np


__all__ = ["earth_forcing", "rk4_env", "heun_env", "periodic_state"]


def earth_forcing(frames: np.ndarray, nadir: np.ndarray, q_ir: float, q_albedo: float, eps: float,
                  alpha_s: float, C: float) -> np.ndarray:
    """Earth forcing rows (mean, T_y, T_z) per beam (K/s), collimated from nadir (module docstring).

    Parameters
    ----------
    frames : ndarray (n_beams, 2, 3)
        Rows ``ey``, ``ez`` of every beam.
    nadir : array (3,)
        Direction to the Earth's centre, antenna frame (normalised here; zero: no Earth load).
    q_ir, q_albedo : float
        Fluxes on a nadir-facing plate (W/m2).
    eps, alpha_s : float
        Infrared emissivity (= absorptivity) and solar absorptivity.
    C : float
        Heat capacity per unit outer area (J/(m2 K)).
    """
    n = np.asarray(nadir, dtype=float)
    nrm = math.sqrt(float(n @ n))
    E = np.zeros((3, frames.shape[0]))
    q = eps * q_ir + alpha_s * q_albedo
    if not (nrm > 0.0) or q == 0.0:
        return E
    g = frames @ (n / nrm)
    E[0] = (q / C / math.pi) * np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2)
    E[1] = (0.5 * q / C) * g[:, 0]
    E[2] = (0.5 * q / C) * g[:, 1]
    return E


def rk4_env(x: np.ndarray, dt: float, f0: float, fm: float, f1: float, A: np.ndarray, E: np.ndarray,
            b: float, kc: float, tube_rhs: Callable[..., np.ndarray]) -> np.ndarray:
    """One RK4 step of eq. (18) with the solar forcing ``f A`` and the constant Earth forcing ``E``.

    ``tube_rhs`` is :func:`components.thermal.tube_rhs` (passed in: the thermal module imports this one).
    """
    def rhs(y: np.ndarray, f: float) -> np.ndarray:
        return tube_rhs(y, f, A, b, kc) + E

    k1 = rhs(x, f0)
    k2 = rhs(x + (0.5 * dt) * k1, fm)
    k3 = rhs(x + (0.5 * dt) * k2, fm)
    k4 = rhs(x + dt * k3, f1)
    return x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def heun_env(x: np.ndarray, dt: float, f0: float, f1: float, A: np.ndarray, E: np.ndarray, b: float,
             kc: float, tube_rhs: Callable[..., np.ndarray]) -> np.ndarray:
    """One Heun step of eq. (18) with the solar forcing ``f A`` and the Earth forcing ``E`` (see :func:`rk4_env`)."""
    k1 = tube_rhs(x, f0, A, b, kc) + E
    k2 = tube_rhs(x + dt * k1, f1, A, b, kc) + E
    return x + (0.5 * dt) * (k1 + k2)


def periodic_state(thermal: Any, orbit: Any, macro_step: float = 10.0, tol: float = 1e-6,
                   max_orbits: int = 40, x0: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Orbit-periodic thermal state by relaxation over whole orbits.

    Parameters
    ----------
    thermal : components.thermal.Thermal
        A geometric-mode thermal component (its parameters are used; it is
        re-initialised here and left at the periodic state, time ``t0``).
    orbit : components.orbit.Orbit
        The orbit, its ``q`` input set to the (fixed) attitude; re-initialised.
    macro_step : float
        Step (s) of the relaxation run; the period is split into a whole
        number of steps of at most this.
    tol : float
        Largest change of any temperature over one orbit (K) to stop at.
    max_orbits : int
    x0 : ndarray (3, n_beams), optional
        Start of the iteration (default: the component's initial state).

    Returns
    -------
    x : ndarray (3, n_beams)
        Rows ``T_mean``, ``T_y``, ``T_z`` at the orbit's start time.
    n_orbits : int
        Orbits simulated.

    Raises
    ------
    RuntimeError
        If the change over one orbit is still above ``tol`` after ``max_orbits``.
    """
    orbit.initialize(0.0)
    thermal.initialize(0.0)
    if x0 is not None:
        thermal.state["x"] = np.array(x0, dtype=float)
    period = orbit.period()
    n_steps = max(1, math.ceil(period / macro_step))
    h = period / n_steps
    x = thermal.state["x"].copy()
    change = math.inf
    for k in range(1, max_orbits + 1):
        orbit.initialize(0.0)
        thermal.state["x"] = x.copy()
        for i in range(n_steps):
            for a, b in (("sun_dir", "sun_dir"), ("shadow", "shadow"), ("nadir", "nadir_dir"),
                         ("q_ir", "q_ir"), ("q_albedo", "q_albedo")):
                thermal.set(b, orbit.get(a))
            t = i * h
            thermal.step(t, h)
            orbit.step(t, h)
        new = thermal.state["x"].copy()
        change = float(np.max(np.abs(new - x)))
        x = new
        if change < tol:
            thermal.initialize(0.0)
            thermal.state["x"] = x.copy()
            return x, k
    raise RuntimeError(f"periodic_state: still changing by {change:.3g} K per orbit after {max_orbits} orbits")
