"""Finite-volume reference of eq. (17) and the error of the two-harmonic reduction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.errors import ParameterError
from components.thermal import SIGMA, TubeThermal
from hooptruss.thermal_fd import circumferential_fd, compare_with_harmonic, lit_fraction_cells

TUBE = TubeThermal()


@pytest.mark.parametrize("n", [8, 30, 64, 128])
def test_exact_lit_fraction(n):
    phi, q = lit_fraction_cells(n)
    assert q.mean() == pytest.approx(1 / math.pi, rel=1e-13)     # mean of zeta cos(phi)
    assert np.all(q >= 0) and np.all(q <= 1)
    np.testing.assert_allclose(q, q[(-np.arange(n)) % n], atol=1e-15)   # symmetric about the sun
    shaded = np.cos(phi) < -math.sin(math.pi / n)                 # cells wholly in the shade
    np.testing.assert_array_equal(q[shaded], 0.0)
    sinc = math.sin(math.pi / n) / (math.pi / n)
    a1 = 2 / n * (q @ np.cos(phi)) / sinc
    assert a1 == pytest.approx(0.5, rel=1e-12)                     # first harmonic of zeta cos(phi): 1/2


def test_dark_cooling_matches_exact_solution():
    t = np.linspace(0.0, 500.0, 11)
    r = circumferential_fd(t, [0.0], TUBE, T0=350.0, n_points=16)
    b = SIGMA * TUBE.eps / TUBE.C
    np.testing.assert_allclose(r.mean[0], 350.0 * (1 + 3 * b * 350.0 ** 3 * t) ** (-1 / 3), rtol=1e-7)
    np.testing.assert_allclose(r.pert[0], 0.0, atol=1e-9)


def test_fd_converges_at_second_order():
    t = np.array([0.0, 50.0, 200.0])
    S = [1350 * math.cos(math.radians(30))]
    a = [circumferential_fd(t, S, TUBE, n_points=n).pert[0, -1] for n in (32, 64, 128, 256)]
    d = np.abs(np.diff(a))
    order = np.log2(d[:-1] / d[1:])
    np.testing.assert_allclose(order, 2.0, atol=0.1)
    r = circumferential_fd(t, S, TUBE, n_points=64)
    np.testing.assert_allclose(r.pert_sin, 0.0, atol=1e-9)        # no sin(phi) part by symmetry


@pytest.mark.parametrize("kw", [{}, {"t_eclipse_exit": 20.0, "penumbra_s": 30.0}])
def test_two_harmonic_model_against_fd_whole_transient(kw):
    r = compare_with_harmonic(3600.0, 2.0, n_points=256, **kw)
    # acceptance: mean within 0.5 %, perturbation within 5 %; measured (docs/thermal.md)
    # 0.044 % and 0.015 %
    assert np.all(r["err_mean_rel"] < 5e-3)
    assert np.all(r["err_pert_over_final"] < 5e-2)
    assert np.all(r["err_pert_rel_lit"] < 5e-2)
    # and they are as small as the neglected terms predict: mean low by about (3/4)(Tm/T)^2
    assert np.all(r["err_mean_rel"] < 6e-4) and np.all(r["err_pert_over_final"] < 3e-4)
    predicted = 0.75 * (TUBE.steady_pert(r["beta_deg"]) / TUBE.steady_mean(r["beta_deg"])) ** 2
    np.testing.assert_allclose(1 - r["mean_fd"][:, -1] / r["mean_h"][:, -1], predicted, rtol=0.05)


def test_fd_bad_input():
    with pytest.raises(ParameterError, match=r"S_normal = .*expected values >= 0"):
        circumferential_fd([0.0, 1.0], [-5.0])
    with pytest.raises(ParameterError, match=r"n_points = 7: expected an even integer >= 8"):
        circumferential_fd([0.0, 1.0], [1.0], n_points=7)
    with pytest.raises(ParameterError, match=r"T0 = 0.0: expected a temperature > 0"):
        circumferential_fd([0.0, 1.0], [1.0], T0=0.0)
    with pytest.raises(ParameterError, match=r"t_eval: expected increasing times"):
        circumferential_fd([1.0, 0.0], [1.0])
