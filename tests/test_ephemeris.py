"""Solar ephemeris (components/ephemeris.py) and the Orbit's moving sun.

Validation against published values: Meeus, Astronomical Algorithms (2nd ed.),
example 25.a (1992 October 13.0 TD: true longitude 199.90988 deg, apparent
longitude 199.90895 deg, R = 0.99766 AU, apparent right ascension 198.38083 deg,
declination -7.78507 deg; the full VSOP87 theory, example 25.b, gives the apparent
longitude 199.90601 deg and R = 0.99760775 AU), the Julian dates of Meeus
example 7.a, and the mean motion of the sun (360 deg per tropical year,
365.2422 days).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.ephemeris import EPS_J2000_DEG, J2000_JD, julian_date, sun_direction, sun_position
from components.errors import ParameterError
from components.orbit import AU, Orbit, earth_fluxes, orbit_position, shadow_factor


def test_julian_dates() -> None:
    assert julian_date(2000, 1, 1.5) == J2000_JD
    assert julian_date(1957, 10, 4.81) == pytest.approx(2436116.31, abs=1e-9)   # Meeus example 7.a
    assert julian_date(1992, 10, 13.0) == 2448908.5


def test_meeus_example_25a() -> None:
    p = sun_position(julian_date(1992, 10, 13.0))
    assert p.true_longitude == pytest.approx(199.90988, abs=2e-5)    # the worked example, same method
    assert p.apparent_longitude == pytest.approx(199.90895, abs=2e-5)
    assert p.distance_au == pytest.approx(0.99766, abs=1e-5)
    assert p.right_ascension == pytest.approx(198.38083, abs=2e-5)
    assert p.declination == pytest.approx(-7.78507, abs=2e-5)
    # against the full theory (example 25.b): within the model's stated 0.01 deg
    assert abs(p.apparent_longitude - 199.90601) < 0.01
    assert abs(p.distance_au - 0.99760775) < 1e-4


def test_direction_is_unit_and_in_the_ecliptic_of_j2000() -> None:
    for jd in np.linspace(J2000_JD - 3000.0, J2000_JD + 9000.0, 17):
        s, R = sun_direction(float(jd))
        assert np.linalg.norm(s) == pytest.approx(1.0, abs=1e-15)
        e = math.radians(EPS_J2000_DEG)
        pole = np.array([0.0, -math.sin(e), math.cos(e)])   # the ecliptic pole in equatorial axes
        assert abs(float(s @ pole)) < 1e-15
        assert 0.983 < R < 1.017


def test_equinox_and_solstice_2000() -> None:
    # the March equinox of 2000 (2000 March 20, 7:35 UT) and the June solstice (June 21, 1:48 UT)
    s, _ = sun_direction(julian_date(2000, 3, 20 + (7 + 35 / 60) / 24))
    assert math.degrees(math.atan2(s[1], s[0])) == pytest.approx(0.0, abs=0.01)
    s, _ = sun_direction(julian_date(2000, 6, 21 + (1 + 48 / 60) / 24))
    assert math.degrees(math.asin(s[2])) == pytest.approx(EPS_J2000_DEG, abs=0.01)


@settings(max_examples=40, deadline=None)
@given(jd=st.floats(J2000_JD - 20000.0, J2000_JD + 20000.0))
def test_daily_motion(jd: float) -> None:
    a, _ = sun_direction(jd)
    b, _ = sun_direction(jd + 1.0)
    step = math.degrees(math.acos(min(1.0, float(a @ b))))
    # Kepler: the daily motion is n (1 + e cos nu)^2 / (1 - e^2)^1.5, between n (1 -+ 2e) to first order
    n = 360.0 / 365.2422
    assert n * (1 - 2.2 * 0.0167) < step < n * (1 + 2.2 * 0.0167)


def test_mean_motion_over_a_year() -> None:
    # in the fixed J2000 axes the sun returns after a sidereal year (365.25636 days, 0.98561 deg/day);
    # its longitude of date (moving equinox) after a tropical year (365.24219 days, 0.98565 deg/day)
    jd = J2000_JD + np.linspace(0.0, 365.25636, 366)
    d = [sun_direction(float(t))[0] for t in jd]
    total = sum(math.degrees(math.acos(min(1.0, float(a @ b)))) for a, b in zip(d[:-1], d[1:]))
    assert total == pytest.approx(360.0, abs=2e-3)
    lon = sun_position(J2000_JD + 365.24219).true_longitude - sun_position(J2000_JD).true_longitude
    assert (lon + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=2e-3)


@pytest.mark.parametrize("jd", [math.nan, math.inf, 1e306, -1e6])
def test_hostile_dates(jd: float) -> None:
    with pytest.raises(ParameterError, match="expected a finite Julian date"):
        sun_position(jd)


# --------------------------------------------------------------------------- the Orbit's sun
def test_fixed_sun_is_unchanged_bit_for_bit() -> None:
    # the outputs are the functions of the fixed sun as before: AU distance, unscaled S0
    for spec in ({"orbit_spec": "beta", "beta_deg": 30.0}, {"orbit_spec": "elements", "sun_inertial": [1, 2, 3]}):
        o = Orbit(**spec, u0_deg=170.0)
        o.initialize(0.0)
        s = o.sun_inertial()
        for k in range(40):
            o.step(20.0 * k, 20.0)
            r = o.position(20.0 * (k + 1))
            assert np.array_equal(o["r_inertial"], r)
            assert o["shadow"] == shadow_factor(r, s, "conical")
            assert (o["q_ir"], o["q_albedo"]) == earth_fluxes(r, s, o["earth_ir"], o["albedo"], o["S0"])
            assert np.array_equal(o["sun_dir"], s)


def test_ephemeris_sun_moves_and_drives_every_output() -> None:
    jd0 = julian_date(1992, 10, 13.0)
    o = Orbit(orbit_spec="elements", sun_model="ephemeris", epoch_jd=jd0, inclination_deg=98.0, raan_deg=20.0)
    o.initialize(0.0)
    s0, d0 = o.sun_at(0.0)
    s1, d1 = o.sun_at(86400.0)
    assert np.array_equal(s0, sun_direction(jd0)[0]) and d0 == sun_direction(jd0)[1] * AU
    assert math.degrees(math.acos(float(s0 @ s1))) == pytest.approx(0.99, abs=0.01)   # October
    t = 3 * 86400.0 + 1234.0
    o.step(0.0, t)
    s, d = sun_direction(jd0 + t / 86400.0)
    r = orbit_position(o.argument_of_latitude(t), o.radius(), math.radians(98.0), math.radians(20.0))
    assert np.allclose(o["sun_dir"], s, rtol=0, atol=1e-15)       # identity attitude: body = inertial
    assert o["shadow"] == shadow_factor(r, s, "conical", d * AU)
    q_ir, q_alb = earth_fluxes(r, s, o["earth_ir"], o["albedo"], o["S0"] * (1.0 / d) ** 2)
    assert o["q_albedo"] == pytest.approx(q_alb, rel=1e-14) and o["q_ir"] == q_ir


def test_ephemeris_scales_the_srp_torque_with_distance() -> None:
    jd = julian_date(2001, 1, 3.0)   # near perihelion: (1 AU / R)^2 = 1.034
    o = Orbit(orbit_spec="elements", sun_model="ephemeris", epoch_jd=jd, srp=True, shadow_model="none",
              q=[0.9, 0.1, 0.3, 0.3], gravity_gradient=False)
    o.initialize(0.0)
    f = Orbit(orbit_spec="elements", sun_inertial=o.sun_at(0.0)[0].tolist(), srp=True, shadow_model="none",
              q=[0.9, 0.1, 0.3, 0.3], gravity_gradient=False)
    f.initialize(0.0)
    R = sun_direction(jd)[1]
    assert R < 0.984
    assert np.allclose(o["T_srp"], f["T_srp"] / R ** 2, rtol=1e-12, atol=0)
    assert np.array_equal(o["T_env"], o["T_srp"])


@pytest.mark.parametrize("params,where", [
    ({"sun_model": "ephemeris"}, "Orbit.sun_model"),                                  # 'beta' frame
    ({"orbit_spec": "elements", "sun_model": "ephemeris", "epoch_jd": math.nan}, "Orbit.epoch_jd"),
    ({"orbit_spec": "elements", "sun_model": "ephemeris", "epoch_jd": 1e306}, "Orbit.epoch_jd"),
    ({"sun_model": "moving"}, "Orbit.sun_model"),
    ({"epoch_jd": "J2000"}, "Orbit.epoch_jd"),
])
def test_orbit_sun_hostile(params: dict, where: str) -> None:
    with pytest.raises(ParameterError) as e:
        o = Orbit(**params)
        o.initialize(0.0)
    assert "\n" not in str(e.value) and where in str(e.value)
