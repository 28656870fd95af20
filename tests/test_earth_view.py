"""Diffuse Earth view factors of the tubes (components/earth_view.py) against a brute-force integral.

Validation: the reference here is an independent implementation. It integrates
``M(P) cos(theta_e) cos(theta_P) / (pi d^2) dA`` over a latitude-longitude grid of the
whole sphere (midpoint rule, poles along a fixed axis unrelated to nadir or the sun), keeping
the points the spacecraft sees (``P.z > R / r``) and, per surface element of the tube, the
points in front of it (``cos(theta_e) > 0``); ``M`` is 1 (infrared view factor) or
``max(0, s.P)`` (albedo per unit ``a S0``). The per-beam mean and first harmonics are then a
trapezoid sum over the element's angle ``phi`` around the tube. The component computes the
same numbers from the closed-form plate-to-sphere factor and from its lit-cap quadrature with
the circumference integral done first (a different order of integration).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.earth_view import plate_sphere_view_factor, tube_albedo_factors, tube_ir_factors
from components.orbit import R_EARTH

N_PHI = 48


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _sphere_grid(n_theta: int, cap_cos: float, zenith: np.ndarray):
    """Midpoint grid over the sphere (poles along (1, 2, 3)/|.|): unit points P and areas dA of the visible cap."""
    pole = _unit([1.0, 2.0, 3.0])
    a = _unit(np.cross(pole, [0.0, 0.0, 1.0]))
    b = np.cross(pole, a)
    th = (np.arange(n_theta) + 0.5) * math.pi / n_theta
    ph = (np.arange(2 * n_theta) + 0.5) * math.pi / n_theta
    T, Ph = np.meshgrid(th, ph, indexing="ij")
    P = (np.cos(T)[..., None] * pole + (np.sin(T) * np.cos(Ph))[..., None] * a
         + (np.sin(T) * np.sin(Ph))[..., None] * b).reshape(-1, 3)
    dA = (np.sin(T) * (math.pi / n_theta) ** 2).ravel()
    keep = P @ zenith > cap_cos
    return P[keep], dA[keep]


def _brute(normals: np.ndarray, H: float, zenith: np.ndarray, sun: np.ndarray | None,
           n_theta: int = 500) -> np.ndarray:
    """Flux factor on elements of unit normals ``normals`` (k, 3) at ``H`` Earth radii (independent)."""
    P, dA = _sphere_grid(n_theta, 1.0 / H, zenith)
    D = P - H * zenith                    # spacecraft -> point, Earth radii
    d = np.linalg.norm(D, axis=1)
    dh = D / d[:, None]
    cos_p = np.einsum("ij,ij->i", -dh, P)
    M = np.ones(len(P)) if sun is None else np.maximum(0.0, P @ sun)
    w = M * cos_p * dA / (math.pi * d * d)
    cos_e = np.maximum(0.0, normals @ dh.T)
    return cos_e @ w


def _brute_tube(frame: np.ndarray, H: float, zenith: np.ndarray, sun: np.ndarray | None):
    phi = np.arange(N_PHI) * 2.0 * math.pi / N_PHI
    normals = np.cos(phi)[:, None] * frame[0] + np.sin(phi)[:, None] * frame[1]
    q = _brute(normals, H, zenith, sun)
    return q.mean(), np.array([2.0 * (q * np.cos(phi)).mean(), 2.0 * (q * np.sin(phi)).mean()])


def _frame(axis: np.ndarray) -> np.ndarray:
    e = _unit(axis)
    a = _unit(np.cross(e, [0.3, -0.5, 0.8]))
    return np.array([a, np.cross(e, a)])


unit3 = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: np.linalg.norm(v) > 0.2)
altitude = st.floats(300e3, 20000e3)


@settings(max_examples=25, deadline=None)
@given(st.floats(-1.0, 1.0), altitude)
def test_plate_view_factor_matches_the_integral_over_the_visible_cap(c, alt):
    H = (R_EARTH + alt) / R_EARTH
    rho = math.asin(1.0 / H)
    zen = _unit([0.2, -0.4, 0.9])
    side = _unit(np.cross(zen, [1.0, 0.0, 0.0]))
    m = -c * zen + math.sqrt(1.0 - c * c) * side          # normal at cos(gamma) = c from nadir
    ref = _brute(m[None, :], H, zen, None)[0]
    F = float(plate_sphere_view_factor(c, rho))
    assert abs(F - ref) <= 0.01 * math.sin(rho) ** 2 + 1e-12 * 0, (F, ref)
    if ref > 0.05 * math.sin(rho) ** 2:
        assert F == pytest.approx(ref, rel=0.01)


def test_plate_view_factor_limits():
    rho = 0.9
    assert plate_sphere_view_factor(1.0, rho) == pytest.approx(math.sin(rho) ** 2, rel=1e-15)
    assert plate_sphere_view_factor(0.0, rho) == pytest.approx((rho - math.sin(rho) * math.cos(rho)) / math.pi)
    assert plate_sphere_view_factor(-1.0, rho) == 0.0
    # continuous at the full-view and no-view boundaries
    s = math.sin(rho)
    for c in (s, -s):
        lo, hi = plate_sphere_view_factor(np.array([c - 1e-9, c + 1e-9]), rho)
        assert abs(hi - lo) < 1e-8


@settings(max_examples=12, deadline=None)
@given(unit3, altitude)
def test_tube_infrared_mean_and_harmonic_match_the_brute_force_integral(axis, alt):
    H = (R_EARTH + alt) / R_EARTH
    rho = math.asin(1.0 / H)
    zen = _unit([0.1, 0.3, -0.95])
    fr = _frame(np.array(axis))
    g = fr @ (-zen)
    gabs = float(np.hypot(*g))
    mean, first = tube_ir_factors(np.array([gabs]), rho)
    ref_mean, ref_first = _brute_tube(fr, H, zen, None)
    assert mean[0] == pytest.approx(ref_mean, rel=0.01)
    harm = first[0] * (g / gabs if gabs > 0 else np.zeros(2))
    assert np.abs(harm - ref_first).max() <= 0.01 * ref_mean
    # the first harmonic of a uniform sphere is that of a collimated flux from its centre
    assert first[0] == pytest.approx(0.5 * math.sin(rho) ** 2 * gabs, rel=1e-12, abs=1e-15)


@settings(max_examples=12, deadline=None)
@given(unit3, unit3, altitude)
def test_tube_albedo_mean_and_harmonics_match_the_brute_force_integral_over_the_lit_cap(axis, sun, alt):
    H = (R_EARTH + alt) / R_EARTH
    rho = math.asin(1.0 / H)
    zen = _unit([0.1, 0.3, -0.95])
    s = _unit(sun)
    fr = _frame(np.array(axis))
    mean, first = tube_albedo_factors(fr[None], -zen, s, rho)
    ref_mean, ref_first = _brute_tube(fr, H, zen, s)
    scale = math.sin(rho) ** 2 / math.pi       # the sub-solar mean flux factor is of this order
    assert abs(mean[0] - ref_mean) <= 0.01 * max(ref_mean, 0.05 * scale)
    assert np.abs(first[0] - ref_first).max() <= 0.01 * max(ref_mean, 0.05 * scale)


def test_albedo_of_a_dark_cap_is_zero_and_of_a_full_sun_cap_exceeds_the_cosine_model_at_the_terminator():
    rho = math.asin(R_EARTH / (R_EARTH + 685e3))
    fr = _frame(np.array([1.0, 0.0, 0.0]))[None]
    nadir = np.array([0.0, 0.0, -1.0])
    mean, first = tube_albedo_factors(fr, nadir, np.array([0.0, 0.0, -1.0]), rho)   # sun behind the Earth
    assert mean[0] == 0.0 and not first.any()
    # sun on the local horizon: the cosine model gives 0, the lit half of the cap does not
    mean, _ = tube_albedo_factors(fr, nadir, np.array([1.0, 0.0, 0.0]), rho)
    assert mean[0] > 0.01 * math.sin(rho) ** 2
