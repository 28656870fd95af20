"""Orbit and environment component: closed-form propagation, eclipse geometry, gravity gradient.

The closed forms used here are derived independently of the component's
shadow function (docs/orbit.md, section "Eclipse closed forms"): with the sun
at infinity, a spacecraft at unit position ``rhat = (cos u, sin u, 0)`` in the
orbit frame sees the Earth's centre at ``-rhat`` and the sun at
``s = (cos beta, 0, sin beta)``, so their angular separation ``theta`` obeys
``cos theta = -cos(beta) cos(u)``. The solar disc (apparent radius
``theta_s``) starts to be hidden when ``theta = theta_E + theta_s`` and is
hidden entirely when ``theta = theta_E - theta_s`` (``theta_E`` the Earth's
apparent radius), so the half-arcs about orbit midnight are
``Delta_pen = acos(cos(theta_E + theta_s) / cos beta)`` and
``Delta_umbra = acos(cos(theta_E - theta_s) / cos beta)``, and the durations
``2 Delta_umbra / n`` (umbra) and ``(Delta_pen - Delta_umbra) / n`` (one
penumbra transit). No eclipse at all when ``|beta| > theta_E + theta_s``.
The component instead uses the finite sun distance and the overlap area of the
two discs; the parallax of the finite distance moves the transitions by at
most a few hundredths of a second per transition at beta = 0 (0.08 s at beta = 50 deg).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from components.errors import ParameterError
from components.orbit import (AU, MU_EARTH, R_EARTH, R_SUN, Orbit, disc_overlap, lit_fraction,
                              shadow_factor)


def closed_form_eclipse(altitude: float, beta_deg: float) -> tuple[float, float]:
    """(umbra duration, one penumbra transit) in s from the sun-at-infinity geometry (module doc)."""
    a = R_EARTH + altitude
    n = math.sqrt(MU_EARTH / a ** 3)
    te, ts = math.asin(R_EARTH / a), R_SUN / AU
    cb = math.cos(math.radians(beta_deg))
    d_pen = math.acos(min(1.0, math.cos(te + ts) / cb))
    d_umb = math.acos(min(1.0, math.cos(te - ts) / cb))
    return 2.0 * d_umb / n, (d_pen - d_umb) / n


def _transitions(orbit: Orbit, h: float = 10.0, tol: float = 1e-4) -> dict[str, float]:
    """Times at which the shadow output changes regime, found by stepping and bisection.

    Steps the component over one orbit from noon; when a step changes the
    regime (lit: shadow = 1, penumbra, umbra: shadow = 0) the crossing is
    bisected by restoring the state at the step's start and stepping a shorter time.
    """
    def regime(f: float) -> int:
        return 2 if f == 1.0 else (0 if f == 0.0 else 1)

    out: dict[str, float] = {}
    names = {(2, 1): "pen_entry", (1, 0): "umbra_entry", (0, 1): "umbra_exit", (1, 2): "pen_exit"}
    orbit.initialize(0.0)
    n_steps = int(orbit.period() / h) + 1
    for k in range(n_steps):
        t = k * h
        before = orbit.get_state()
        r0 = regime(orbit["shadow"])
        orbit.step(t, h)
        r1 = regime(orbit["shadow"])
        if r1 != r0:
            assert abs(r1 - r0) == 1, "a step jumped over the penumbra: take a shorter step"
            lo, hi = 0.0, h
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                orbit.set_state(before)
                orbit.step(t, mid)
                if regime(orbit["shadow"]) == r0:
                    lo = mid
                else:
                    hi = mid
            out[names[(r0, r1)]] = t + 0.5 * (lo + hi)
            orbit.set_state(before)
            orbit.step(t, h)
    return out


# --------------------------------------------------------------------------- propagation
@pytest.mark.parametrize("spec", ["beta", "elements"])
def test_position_after_100_orbits_equals_the_closed_form(spec):
    o = Orbit(orbit_spec=spec, inclination_deg=51.6, raan_deg=30.0, u0_deg=17.0, altitude=685e3)
    o.initialize(0.0)
    a = R_EARTH + 685e3
    n = math.sqrt(MU_EARTH / a ** 3)
    T = 2.0 * math.pi / n
    n_steps = 20000
    h = 100.0 * T / n_steps
    for k in range(n_steps):
        o.step(k * h, h)
    t = n_steps * h
    # closed form written independently: rotate (a, 0, 0) by u about z, i about x, RAAN about z
    i, O = (0.0, 0.0) if spec == "beta" else (math.radians(51.6), math.radians(30.0))
    u = math.radians(17.0) + n * t
    R = Rotation.from_euler("ZXZ", [O, i, u]).as_matrix()
    r_expected = R @ np.array([a, 0.0, 0.0])
    assert np.linalg.norm(o["r_inertial"] - r_expected) < 1e-9 * a
    assert abs(t - 100 * T) < 1e-6


# --------------------------------------------------------------------------- eclipse
@pytest.mark.parametrize("beta_deg", [0.0, 50.0])
def test_eclipse_and_penumbra_durations_match_the_closed_forms(beta_deg):
    umbra_cf, pen_cf = closed_form_eclipse(685e3, beta_deg)
    tr = _transitions(Orbit(altitude=685e3, beta_deg=beta_deg))
    assert set(tr) == {"pen_entry", "umbra_entry", "umbra_exit", "pen_exit"}
    umbra = tr["umbra_exit"] - tr["umbra_entry"]
    pen_in = tr["umbra_entry"] - tr["pen_entry"]
    pen_out = tr["pen_exit"] - tr["umbra_exit"]
    # acceptance: within 1 s. The finite sun distance (parallax up to a / AU = 4.7e-5 rad) moves the
    # transitions by 0.04 s at beta = 0 and by 0.08 s each at beta = 50 deg, where the separation
    # angle changes more slowly
    assert abs(umbra - umbra_cf) < 0.5
    assert abs(pen_in - pen_cf) < 0.5 and abs(pen_out - pen_cf) < 0.5
    if beta_deg:
        assert umbra < closed_form_eclipse(685e3, 0.0)[0] - 300.0  # a genuinely shorter eclipse


def test_no_eclipse_above_the_critical_beta_and_penumbra_only_just_below():
    a = R_EARTH + 685e3
    crit = math.degrees(math.asin(R_EARTH / a) + R_SUN / AU)
    above = Orbit(beta_deg=crit + 0.05)
    above.initialize(0.0)
    f = [above["shadow"]]
    T = above.period()
    for k in range(5907):
        above.step(k * T / 5907, T / 5907)
        f.append(above["shadow"])
    assert min(f) == 1.0
    # at orbit midnight (the deepest point) between theta_E - theta_s and theta_E + theta_s: penumbra only
    for beta in (crit - 0.05, crit - 0.4):
        o = Orbit(beta_deg=beta, u0_deg=180.0)
        o.initialize(0.0)
        assert 0.0 < o["shadow"] < 1.0
    assert not _transitions(Orbit(beta_deg=crit + 0.05), h=20.0)


def test_cylindrical_and_no_shadow_models():
    o = Orbit(shadow_model="cylindrical", u0_deg=180.0)
    o.initialize(0.0)
    assert o["shadow"] == 0.0
    o = Orbit(shadow_model="none", u0_deg=180.0)
    o.initialize(0.0)
    assert o["shadow"] == 1.0


# --------------------------------------------------------------------------- shadow function properties
radius = st.floats(1e-4, 1.5)


@given(a=radius, b=radius, c=st.floats(0.0, 3.0))
def test_disc_overlap_is_symmetric_bounded_and_matches_a_quadrature(a, b, c):
    A = disc_overlap(a, b, c)
    assert A == pytest.approx(disc_overlap(b, a, c), rel=1e-9, abs=1e-15)
    assert 0.0 <= A <= math.pi * min(a, b) ** 2 * (1 + 1e-12)

    # independent: integrate the length of the intersection of vertical chords
    def chord(x: float) -> float:
        ha = math.sqrt(max(0.0, a * a - x * x))
        hb = math.sqrt(max(0.0, b * b - (x - c) ** 2))
        return 2.0 * min(ha, hb)

    lo, hi = max(-a, c - b), min(a, c + b)
    ref = 0.0
    if hi > lo:
        xs = (c * c + a * a - b * b) / (2.0 * c) if c > 0 else lo  # where the circles cross: a kink
        cuts = [lo] + ([xs] if lo < xs < hi else []) + [hi]
        ref = sum(quad(chord, x0, x1, limit=200, epsabs=1e-16, epsrel=1e-11)[0]
                  for x0, x1 in zip(cuts[:-1], cuts[1:]))
    assert A == pytest.approx(ref, rel=1e-6, abs=1e-10 * min(a, b) ** 2)


@settings(max_examples=200)
@given(ts=st.floats(1e-3, 0.02), te=st.floats(0.1, 1.5), s1=st.floats(0.0, math.pi),
       s2=st.floats(0.0, math.pi))
def test_lit_fraction_is_in_0_1_and_monotone_through_the_penumbra(ts, te, s1, s2):
    f1, f2 = lit_fraction(ts, te, s1), lit_fraction(ts, te, s2)
    assert 0.0 <= f1 <= 1.0 and 0.0 <= f2 <= 1.0
    lo, hi = sorted((s1, s2))
    assert lit_fraction(ts, te, lo) <= lit_fraction(ts, te, hi) + 1e-12
    if s1 >= te + ts:
        assert f1 == 1.0
    if s1 <= te - ts:
        assert f1 == 0.0


def test_shadow_factor_is_half_when_the_limb_crosses_the_sun_centre():
    # at separation theta_E the Earth's limb (a straight line to first order) halves the sun's disc
    a = R_EARTH + 685e3
    te, ts = math.asin(R_EARTH / a), R_SUN / AU
    f = lit_fraction(ts, te, te)
    # the convex limb curves away from the sun's centre and hides slightly less than half: the sliver
    # between the tangent line and the limb, int_{-ts}^{ts} y^2 / (2 te) dy = ts^3 / (3 te), to first order
    assert f == pytest.approx(0.5 + ts / (3.0 * math.pi * te), abs=1e-6)


# --------------------------------------------------------------------------- gravity gradient
def test_gravity_gradient_torque_matches_the_formula_on_random_attitudes():
    rng = np.random.default_rng(15)
    for _ in range(50):
        M = rng.normal(size=(3, 3))
        J = M @ M.T + 50.0 * np.eye(3)
        o = Orbit(J=J.ravel(), u0_deg=float(rng.uniform(0, 360)), beta_deg=float(rng.uniform(-80, 80)))
        qv = rng.normal(size=4)
        qv /= np.linalg.norm(qv)
        o.set("q", qv)
        o.initialize(0.0)
        # independent: scipy's rotation (scalar-last quaternion), body components R^T r
        Rm = Rotation.from_quat([qv[1], qv[2], qv[3], qv[0]]).as_matrix()
        r_b = Rm.T @ o["r_inertial"]
        r = np.linalg.norm(r_b)
        e = r_b / r
        T = 3.0 * MU_EARTH / r ** 3 * np.cross(e, J @ e)
        assert np.linalg.norm(o["T_gg"] - T) <= 1e-12 * np.linalg.norm(T)
        assert np.allclose(o["nadir"], -e, rtol=0, atol=1e-14)
        s = Rm.T @ o.sun_inertial()
        assert np.allclose(o["sun_dir"], s, rtol=0, atol=1e-14)


def test_gravity_gradient_switch_and_default_inertia():
    from components.attitude import coupling_data

    o = Orbit()
    assert np.array_equal(np.asarray(o["J"]).reshape(3, 3), coupling_data().J)
    o = Orbit(gravity_gradient=False, q=[0.9, 0.1, 0.3, 0.2])
    o.initialize(0.0)
    assert not o["T_gg"].any()


def test_earth_fluxes_follow_the_view_factor_and_the_cosine_albedo():
    a = R_EARTH + 685e3
    vf = (R_EARTH / a) ** 2
    noon, midnight = Orbit(u0_deg=0.0, beta_deg=30.0), Orbit(u0_deg=180.0, beta_deg=30.0)
    noon.initialize(0.0)
    midnight.initialize(0.0)
    assert noon["q_ir"] == pytest.approx(237.0 * vf, rel=1e-14)
    assert noon["q_albedo"] == pytest.approx(0.3 * 1350.0 * vf * math.cos(math.radians(30.0)), rel=1e-13)
    assert midnight["q_albedo"] == 0.0


def test_state_round_trip_on_a_fresh_instance():
    o = Orbit(beta_deg=10.0)
    o.set("q", [0.5, 0.5, 0.5, 0.5])
    o.initialize(0.0)
    for k in range(5):
        o.step(k * 7.0, 7.0)
    snap = o.get_state()
    o.step(35.0, 7.0)
    expected = {k: o.get(k) for k in ("r_body", "T_gg", "shadow", "sun_dir")}
    p = Orbit(beta_deg=10.0)
    p.set_state(snap)
    p.step(35.0, 7.0)
    for k, v in expected.items():
        assert np.array_equal(p.get(k), v)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("param,value,needle", [
    ("altitude", 0.0, "Orbit.altitude"),
    ("altitude", -5.0, "Orbit.altitude"),
    ("altitude", 120e3, ">= 200000 m"),
    ("inclination_deg", 181.0, "Orbit.inclination_deg"),
    ("inclination_deg", -1.0, "[0, 180]"),
    ("shadow_model", "umbra-only", "'conical', 'cylindrical', 'none'"),
])
def test_bad_parameters_get_one_line_errors(param, value, needle):
    with pytest.raises(ParameterError) as exc:
        Orbit(**{param: value})
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg


def test_shadow_function_rejects_an_unknown_model():
    with pytest.raises(ParameterError, match="shadow model 'x'"):
        shadow_factor(np.array([7e6, 0, 0]), np.array([1.0, 0, 0]), "x")


@pytest.mark.parametrize("params,needle", [
    ('altitude = -5.0', "orbit.altitude = -5.0: expected an altitude >= 200000 m"),
    ('inclination_deg = 200.0', "orbit.inclination_deg = 200.0: expected a finite number in [0, 180]"),
    ('shadow_model = "umbral"', "orbit.shadow_model = 'umbral': expected one of 'conical'"),
])
def test_the_cli_reports_bad_orbit_parameters_in_one_line_with_exit_2(tmp_path, params, needle):
    import subprocess
    import sys

    p = tmp_path / "orbit.toml"
    p.write_text(f'[system]\nstop_time = 10.0\nmacro_step = 1.0\n\n[components.orbit]\nmodel = "Orbit"\n'
                 f'parameters = {{ {params} }}\n')
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(p), "--master", "inprocess"],
                          capture_output=True, text=True, timeout=120)
    err = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(err) == 1 and needle in err[0], err
