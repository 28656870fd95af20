"""Thermal component in the orbit environment: eclipse, Earth IR and albedo, orbit-periodic start.

The reference here is eq. (18) written out again per beam (not the component's vectorised code)
and integrated with scipy's solve_ivp at tight tolerance::

    C Tbar' = alpha_s S0 f |s_perp| / pi + q_e |n_perp| / pi - sigma eps Tbar^4
    C T_y'  = alpha_s S0 f s_y / 2     + q_e n_y / 2       - (G + 4 sigma eps Tbar^3) T_y   (T_z alike)

with ``f`` the shadow factor, ``s_perp = (s.ey, s.ez)`` and ``n_perp`` the projections of the sun
and nadir directions on each beam's cross-section, ``q_e = eps q_ir + alpha_s q_albedo``
(components/thermal_env.py, ``earth_model = 'collimated'``: the Earth's flux taken as collimated
from nadir). The diffuse model and the input ramps: tests/test_thermal_diffuse.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from components.orbit import Orbit
from components.structure.geometry import hoop_truss
from components.thermal import SIGMA, Thermal, TubeThermal
from components.thermal_env import periodic_state

SUN = np.array([0.3, 0.2, 0.93])
NADIR = np.array([0.55, -0.35, -0.76])
Q_IR, Q_ALB = 193.3, 120.0


def _geometry():
    fr = hoop_truss(16, 2.0, 2.0).frames[:, 1:, :]
    s = fr @ (SUN / np.linalg.norm(SUN))
    n = fr @ (NADIR / np.linalg.norm(NADIR))
    return s, n


def _reference(x0: np.ndarray, f: float, q_ir: float, q_alb: float, t_end: float) -> np.ndarray:
    tube = TubeThermal()
    s, n = _geometry()
    qe = tube.eps * q_ir + tube.alpha_s * q_alb
    aS = tube.alpha_s * tube.S0 * f
    nb = s.shape[0]

    def rhs(t, y):
        out = np.empty_like(y)
        for k in range(nb):  # one beam at a time, as written in the module docstring
            tb, ty, tz = y[k], y[nb + k], y[2 * nb + k]
            lin = tube.G + 4.0 * SIGMA * tube.eps * tb ** 3
            out[k] = (aS * math.hypot(*s[k]) / math.pi + qe * math.hypot(*n[k]) / math.pi
                      - SIGMA * tube.eps * tb ** 4) / tube.C
            out[nb + k] = (0.5 * aS * s[k, 0] + 0.5 * qe * n[k, 0] - lin * ty) / tube.C
            out[2 * nb + k] = (0.5 * aS * s[k, 1] + 0.5 * qe * n[k, 1] - lin * tz) / tube.C
        return out

    sol = solve_ivp(rhs, (0.0, t_end), x0.ravel(), method="DOP853", rtol=1e-11, atol=1e-9)
    return sol.y[:, -1].reshape(3, nb)


def _run(x0: np.ndarray | None, shadow: float, q_ir: float, q_alb: float, t_end: float, h: float) -> Thermal:
    kw = {"mode": "geometric", "earth_model": "collimated"}
    if x0 is not None:
        kw.update(T_init="given", T_mean0=x0[0], T_y0=x0[1], T_z0=x0[2])
    th = Thermal(**kw)
    th.initialize(0.0)
    for name, v in (("sun_dir", SUN), ("shadow", shadow), ("nadir_dir", NADIR), ("q_ir", q_ir),
                    ("q_albedo", q_alb)):
        th.set(name, v)
    n = round(t_end / h)
    for k in range(n):
        th.step(k * h, h)
    return th


def _sunlit_steady_state(q_ir: float, q_alb: float) -> np.ndarray:
    tube = TubeThermal()
    s, n = _geometry()
    qe = tube.eps * q_ir + tube.alpha_s * q_alb
    absorbed = (tube.alpha_s * tube.S0 * np.hypot(s[:, 0], s[:, 1]) + qe * np.hypot(n[:, 0], n[:, 1])) / math.pi
    tb = (absorbed / (SIGMA * tube.eps)) ** 0.25
    lin = tube.G + 4.0 * SIGMA * tube.eps * tb ** 3
    forcing = 0.5 * tube.alpha_s * tube.S0 * s + 0.5 * qe * n
    return np.array([tb, forcing[:, 0] / lin, forcing[:, 1] / lin])


def test_in_shadow_the_tubes_cool_towards_the_earth_ir_equilibrium():
    _, n = _geometry()
    n_perp = np.hypot(n[:, 0], n[:, 1])
    T_eq = (Q_IR * n_perp / (math.pi * SIGMA)) ** 0.25   # eps q_ir |n_perp| / pi = sigma eps T^4
    th = _run(None, 0.0, Q_IR, 0.0, 120000.0, 200.0)
    # a beam nearly along nadir sees little Earth and cools slowly (T^4 radiation, tau ~ T^-3): checked
    # on the beams that see the Earth at more than 17 deg from their axis
    seen = n_perp > 0.3
    assert seen.sum() >= 56
    assert np.allclose(th["T_mean"][seen], T_eq[seen], rtol=1e-7, atol=0)
    assert np.all(th["T_mean"] > T_eq)  # approached from above, never overshot
    assert np.all(th["S_normal"] == 0.0)


def test_after_a_35_minute_eclipse_from_the_sunlit_steady_state_the_temperatures_match_an_independent_integration():
    x0 = _sunlit_steady_state(Q_IR, Q_ALB)
    # the component stays at the steady state while lit (a check of the closed form and of T_init = 'given')
    lit = _run(x0, 1.0, Q_IR, Q_ALB, 600.0, 10.0)
    assert np.allclose(lit["T_mean"], x0[0], rtol=1e-10, atol=0)
    eclipse = 35 * 60.0
    ref = _reference(x0, 0.0, Q_IR, 0.0, eclipse)
    th = _run(x0, 0.0, Q_IR, 0.0, eclipse, 10.0)
    assert np.allclose(th["T_mean"], ref[0], rtol=1e-8, atol=0)
    assert np.allclose(th["T_y"], ref[1], rtol=0, atol=1e-6) and np.allclose(th["T_z"], ref[2], rtol=0, atol=1e-6)
    drop = x0[0] - th["T_mean"]
    assert np.all(drop > 50.0)  # the eclipse cools every beam by tens of kelvin
    # penumbra-like partial shadow, with albedo: same independent integration
    ref = _reference(x0, 0.4, Q_IR, Q_ALB, 900.0)
    th = _run(x0, 0.4, Q_IR, Q_ALB, 900.0, 10.0)
    assert np.allclose(th["T_mean"], ref[0], rtol=1e-8, atol=0)


def test_shadow_scales_the_solar_flux_like_S0_and_albedo_is_absorbed_with_alpha_s():
    a = _run(None, 0.5, 0.0, 0.0, 500.0, 10.0)
    th = Thermal(mode="geometric", earth_model="collimated", S0=675.0)
    th.initialize(0.0)
    th.set("sun_dir", SUN)
    for k in range(50):
        th.step(k * 10.0, 10.0)
    assert np.allclose(a["T_mean"], th["T_mean"], rtol=1e-13, atol=0)
    assert np.allclose(a["S_normal"], th["S_normal"], rtol=1e-13, atol=0)
    tube = TubeThermal()
    b = _run(None, 1.0, Q_ALB * tube.alpha_s / tube.eps, 0.0, 500.0, 10.0)
    c = _run(None, 1.0, 0.0, Q_ALB, 500.0, 10.0)
    assert np.allclose(b["T_mean"], c["T_mean"], rtol=1e-13, atol=0)


def test_orbit_periodic_state_repeats_after_one_orbit():
    orbit = Orbit(beta_deg=0.0)
    orbit.set("q", [1.0, 0.0, 0.0, 0.0])
    th = Thermal(mode="geometric", earth_model="collimated")
    x, n_orbits = periodic_state(th, orbit, macro_step=20.0, tol=1e-6, ramp=False)
    assert 2 <= n_orbits < 40
    # one more orbit from it, stepped independently of periodic_state
    th2 = Thermal(mode="geometric", earth_model="collimated", T_init="given", T_mean0=x[0], T_y0=x[1],
                  T_z0=x[2])
    th2.initialize(0.0)
    orbit.initialize(0.0)
    n = math.ceil(orbit.period() / 20.0)
    h = orbit.period() / n
    means = []
    for i in range(n):
        for a, b in (("sun_dir", "sun_dir"), ("shadow", "shadow"), ("nadir", "nadir_dir"), ("q_ir", "q_ir"),
                     ("q_albedo", "q_albedo")):
            th2.set(b, orbit.get(a))
        th2.step(i * h, h)
        orbit.step(i * h, h)
        means.append(th2["T_mean"].mean())
    assert np.max(np.abs(th2.state["x"] - x)) < 1e-6
    assert max(means) - min(means) > 30.0  # a genuine orbital cycle


def test_bad_shadow_input_is_a_one_line_step_error():
    from components.errors import StepError

    th = Thermal(mode="geometric")
    th.initialize(0.0)
    th.set("shadow", 1.5)
    with pytest.raises(StepError, match=r"Thermal.shadow = 1.5: expected a lit fraction in \[0, 1\]"):
        th.step(0.0, 1.0)
