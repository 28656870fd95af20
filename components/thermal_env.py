"""Orbit environment of the thermal component: eclipse, Earth infrared and albedo, periodic start.

In geometric mode the thermal component (:mod:`components.thermal`) takes,
besides ``sun_dir``, the outputs of :class:`components.orbit.Orbit`:

* ``shadow`` (lit fraction of the solar disc) multiplies the direct solar
  forcing (and ``S_normal``);
* ``nadir_dir``, ``q_ir`` and ``q_albedo`` (fluxes on a plate facing nadir)
  add an Earth forcing per beam.

**Earth loads** (``earth_model``). ``'diffuse'`` (default): each tube's
mean and first-harmonic absorbed Earth IR and albedo from the view factors of
its surface elements to a spherical Lambertian Earth of angular radius
``rho`` (the ``earth_radius_angle`` input): :mod:`components.earth_view`.
The IR exitance is ``q_ir / sin(rho)^2``; the albedo is computed from the
component's own ``albedo`` and ``S0`` over the lit part of the visible cap
(the ``q_albedo`` input, the orbit's cosine model on a nadir plate, is then
only checked against them: it must equal ``albedo S0 sin(rho)^2 cos(psi)``
to 1 % wherever the sun is more than 6 deg above the sub-satellite horizon,
else the step fails with one line; this catches an orbit and a thermal that
disagree on the albedo). ``'collimated'`` (kept for comparison: the model
before the diffuse one, and the figures' "before"): the Earth's flux as a
collimated beam from nadir of the nadir-plate magnitude, mean
``q |n_perp| / pi`` and first harmonic ``q n_perp / 2`` with
``q = eps q_ir + alpha_s q_albedo``; a beam whose axis points at nadir then
receives nothing, and near the terminator the albedo is lost.

**Inputs over a step** (:func:`step_environment`). The component takes the
first time derivatives of its inputs (``interpolates_inputs``): over a step
from ``t`` it integrates the lit fraction ``clip(shadow + shadow' s, 0, 1)``
and the solar and Earth forcings linear in ``s`` between their values from
the inputs at ``t`` and at ``t + h`` (inputs plus ``h`` times their
derivatives), so a penumbra inside a step is seen (to second order) instead of
the shadow held at the step's start. Without derivatives (zero-order hold, an
FMU given held means) the inputs are constant over the step as before.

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

from .earth_view import diffuse_earth_forcing
from .errors import StepError


__all__ = ["earth_forcing", "rk4_env", "heun_env", "step_environment", "periodic_state", "ENV_INPUTS"]

#: The orbit outputs the thermal takes (thermal input, orbit output), in the scenario's connections.
ENV_INPUTS = (("sun_dir", "sun_dir"), ("shadow", "shadow"), ("nadir_dir", "nadir"), ("q_ir", "q_ir"),
              ("q_albedo", "q_albedo"), ("earth_radius_angle", "earth_radius_angle"))
_VECTOR = ("sun_dir", "nadir_dir")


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


def _unit(v: np.ndarray, what: str, comp: Any, t: float) -> np.ndarray:
    n = math.sqrt(float(v @ v))
    if not (n > 0.0 and math.isfinite(n)):
        raise StepError(f"{comp.instance_name}.{what} = {np.array2string(v)}: expected a finite non-zero vector "
                        f"at t = {t:g} s")
    return v / n


def _earth(comp: Any, tube: Any, sun: np.ndarray, nadir: np.ndarray, q_ir: float, q_alb: float, rho: float,
           t: float, check: bool) -> np.ndarray:
    """Earth forcing rows (K/s) of the component's ``earth_model`` for one set of inputs (the last one remembered:
    the end of a step is the next step's start to rounding)."""
    if check and comp["earth_model"] == "diffuse" and (q_ir != 0.0 or q_alb != 0.0):
        _check_albedo(comp, sun, nadir, q_alb, rho, t)
    key = np.concatenate((sun, nadir, (q_ir, q_alb, rho)))
    memo = comp.state.get("earth_memo")
    if memo is not None and np.allclose(memo[0], key, rtol=1e-13, atol=0.0):
        return memo[1]
    E = _earth_forcing_of(comp, tube, sun, nadir, q_ir, q_alb, rho, t)
    comp.state["earth_memo"] = (key, E)
    return E


def _check_rho(comp: Any, rho: float, t: float) -> None:
    if not (0.0 < rho < 0.5 * math.pi):
        raise StepError(f"{comp.instance_name}.earth_radius_angle = {rho!r}: expected the Earth's angular radius "
                        f"asin(R_E / r) in (0, pi/2) rad at t = {t:g} s (connect Orbit.earth_radius_angle, or "
                        f"earth_model = 'collimated')")


def _check_albedo(comp: Any, sun: np.ndarray, nadir: np.ndarray, q_alb: float, rho: float, t: float) -> None:
    """The ``q_albedo`` input against the component's albedo and S0 (module docstring), one line if not."""
    _check_rho(comp, rho, t)
    n = _unit(np.asarray(nadir, dtype=float), "nadir_dir", comp, t)
    s = _unit(np.asarray(sun, dtype=float), "sun_dir", comp, t)
    cpsi = -float(s @ n)
    expected = float(comp["albedo"]) * float(comp["S0"]) * math.sin(rho) ** 2 * cpsi
    if cpsi > 0.1 and not abs(q_alb - expected) <= 0.01 * expected:
        raise StepError(f"{comp.instance_name}: q_albedo = {q_alb:.6g} W/m2 is not albedo S0 sin(rho)^2 cos(psi) = "
                        f"{expected:.6g} W/m2 of its albedo = {comp['albedo']:g}, S0 = {comp['S0']:g} at t = {t:g} s "
                        f"(give the thermal the orbit's albedo and S0, or earth_model = 'collimated')")


def _earth_forcing_of(comp: Any, tube: Any, sun: np.ndarray, nadir: np.ndarray, q_ir: float, q_alb: float,
                      rho: float, t: float) -> np.ndarray:
    frames = comp.state["frames"]
    if comp["earth_model"] == "collimated":
        return earth_forcing(frames, nadir, q_ir, q_alb, tube.eps, tube.alpha_s, tube.C)
    if q_ir == 0.0 and q_alb == 0.0:
        return np.zeros((3, frames.shape[0]))
    _check_rho(comp, rho, t)
    n = _unit(np.asarray(nadir, dtype=float), "nadir_dir", comp, t)
    s = _unit(np.asarray(sun, dtype=float), "sun_dir", comp, t)
    aS0 = float(comp["albedo"]) * float(comp["S0"])
    return diffuse_earth_forcing(frames, n, s, rho, q_ir, aS0, tube.eps, tube.alpha_s, tube.C)


def _inputs_at(comp: Any, h: float) -> dict[str, Any]:
    """The environment inputs at the step's start plus ``h`` times their first derivatives."""
    out = {}
    for name, _ in ENV_INPUTS:
        v = comp[name]
        out[name] = (np.asarray(v, dtype=float) if name in _VECTOR else float(v)) \
            + h * comp.input_derivative(name)
    return out


def step_environment(comp: Any, t: float, h: float, A: np.ndarray, scheme: Any) -> None:
    """One step of a geometric-mode thermal component in the orbit environment (module docstring).

    Parameters
    ----------
    comp : components.thermal.Thermal
        The component (its state ``x`` is advanced from ``t`` to ``t + h``).
    t, h : float
        Step start and size (s).
    A : ndarray (3, n_beams)
        Solar forcing rows per unit lit fraction from ``sun_dir`` at ``t`` (eq. 18).
    scheme : type
        The integrator's constants and functions of :mod:`components.thermal` (``dt_tau``,
        ``dt_tau_heun``, ``hint``, ``pieces``, ``rhs``, ``lighting``).
    """
    from .base import substep_count

    st = comp.state
    name = comp.instance_name
    f0 = float(comp["shadow"])
    if not (0.0 <= f0 <= 1.0):
        raise StepError(f"{name}.shadow = {f0!r}: expected a lit fraction in [0, 1] at t = {t:g} s")
    tube = comp.tube()
    u0 = _inputs_at(comp, 0.0)
    ramp = comp.has_input_derivatives
    E0 = _earth(comp, tube, u0["sun_dir"], u0["nadir_dir"], u0["q_ir"], u0["q_albedo"], u0["earth_radius_angle"],
                t, True)
    if ramp:
        u1 = _inputs_at(comp, h)
        df = float(comp.input_derivative("shadow"))
        s1 = _unit(u1["sun_dir"], "sun_dir", comp, t + h)
        A1 = scheme.lighting(st["frames"] @ s1, st["aS"])[0]
        E1 = _earth(comp, tube, u1["sun_dir"], u1["nadir_dir"], u1["q_ir"], u1["q_albedo"],
                    u1["earth_radius_angle"], t + h, False)
    else:
        df, A1, E1 = 0.0, A, E0
    dA, dE = (A1 - A) / h, (E1 - E0) / h
    b, kc = st["b"], st["kc"]
    x = st["x"]
    tmax = float(x[0].max())
    lam = kc + 4.0 * b * tmax * tmax * tmax
    dt_max = min(comp["max_substep"], scheme.dt_tau / lam) if lam > 0.0 else comp["max_substep"]
    rhs = scheme.rhs

    def forcing(tau: float, ff: float) -> np.ndarray:
        # eclipse-exit factor x lit fraction x sun forcing + Earth forcing at t + tau (eq. 18)
        lit = min(1.0, max(0.0, f0 + df * tau))
        return (ff * lit) * (A + dA * tau) + (E0 + dE * tau)

    for lo, hi, ff0, dff in scheme.pieces(t, t + h, comp["t_eclipse_exit"], comp["penumbra_s"]):
        span = hi - lo
        n = substep_count(span, dt_max, name, scheme.hint)
        dt = span / n
        heun = lam * dt <= scheme.dt_tau_heun
        for i in range(n):
            ta = lo - t + i * dt
            fa = ff0 + dff * (i * dt)
            Fa, Fb = forcing(ta, fa), forcing(ta + dt, fa + dff * dt)
            k1 = rhs(x, 1.0, Fa, b, kc)
            if heun:
                x = x + (0.5 * dt) * (k1 + rhs(x + dt * k1, 1.0, Fb, b, kc))
                continue
            Fm = forcing(ta + 0.5 * dt, fa + 0.5 * dff * dt)
            k2 = rhs(x + (0.5 * dt) * k1, 1.0, Fm, b, kc)
            k3 = rhs(x + (0.5 * dt) * k2, 1.0, Fm, b, kc)
            k4 = rhs(x + dt * k3, 1.0, Fb, b, kc)
            x = x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        if not (math.isfinite(float(x.sum())) and float(x[0].min()) > 0.0):
            raise StepError(f"{name}: non-finite or non-positive temperature at t = {hi:g} s "
                            f"(macro step {h:g} s); check the parameters")
    st["x"] = x
    st["shadow_end"] = min(1.0, max(0.0, f0 + df * h))


def periodic_state(thermal: Any, orbit: Any, macro_step: float = 10.0, tol: float = 1e-6,
                   max_orbits: int = 40, x0: np.ndarray | None = None, ramp: bool = True) -> tuple[np.ndarray, int]:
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
    ramp : bool
        Give the thermal the inputs' slopes over each step (the orbit's outputs at both ends,
        :func:`step_environment`); False: held at the step's start.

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
        start = [np.asarray(orbit.get(b), dtype=float) for _, b in ENV_INPUTS]
        for i in range(n_steps):
            t = i * h
            orbit.step(t, h)   # the inputs at both ends of the step: the thermal integrates them as ramps
            end = [np.asarray(orbit.get(b), dtype=float) for _, b in ENV_INPUTS]
            for (a, _), v0, v1 in zip(ENV_INPUTS, start, end):
                thermal.set(a, v0 if v0.ndim else float(v0))
                if ramp:
                    thermal.set_input_derivative(a, 1, (v1 - v0) / h if v0.ndim else float(v1 - v0) / h)
            thermal.step(t, h)
            start = end
        new = thermal.state["x"].copy()
        change = float(np.max(np.abs(new - x)))
        x = new
        if change < tol:
            thermal.initialize(0.0)
            thermal.state["x"] = x.copy()
            return x, k
    raise RuntimeError(f"periodic_state: still changing by {change:.3g} K per orbit after {max_orbits} orbits")
