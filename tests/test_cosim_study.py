"""Co-simulation of the paper's system against the monolithic reference: accuracy and order."""

from __future__ import annotations

import numpy as np
import pytest

from hooptruss.reproduce import cosim_study as cs


@pytest.fixture(scope="module")
def references():
    return {}


@pytest.mark.parametrize("w0", [None, cs.W0_PERTURBED], ids=["paper", "perturbed"])
def test_default_step_within_1e_6_rad_of_the_reference(references, w0):
    ref, _ = cs._reference(1e-3, w0, references)
    r, _ = cs._cosim(1e-3, "gauss-seidel", "fmu", w0)
    assert r.error is None
    err = cs._errors(r, ref)
    assert err["euler"] < 1e-6
    # and the signal is resolved: the error is a small share of the excursion. In the paper case
    # (controlled, from rest) the attitude is the static correction's quasi-static hub rotation
    # (theta_res, ~3e-10 rad at 1 s) minus what the controller removes; the co-simulation holds
    # theta_res over each 10 ms thermal step, which gives 17 % of the ~2e-11 rad excursion at
    # 1 s (first order in the thermal step; 0.0 % with the thermal every macro step).
    assert err["euler"] < 0.25 * np.abs(ref.euler).max()


@pytest.mark.parametrize("algorithm, steps", [
    # with hub recoil the effective inertia is lower (eigenvalues 56-205 kg m^2 against 125-205
    # pinned) and the 1 ms Gauss-Seidel and <= 0.25 ms Jacobi errors are not yet asymptotic
    # (docs/cosim.md, "coupling error"); the order is measured where they are
    ("gauss-seidel", [5e-4, 2.5e-4, 1.25e-4]),
    ("jacobi", [1.25e-4, 6.25e-5, 3.125e-5]),
])
def test_coupling_error_is_first_order(references, algorithm, steps):
    ref, _ = cs._reference(1e-3, cs.W0_PERTURBED, references)
    errs = []
    for h in steps:
        r, _ = cs._cosim(h, algorithm, "inprocess", cs.W0_PERTURBED)
        errs.append(cs._errors(r, ref)["euler"])
    slope = cs._order(steps, errs)
    assert 0.9 < slope < 1.1, (slope, errs)


def test_gauss_seidel_more_accurate_than_jacobi_on_the_paper_system(references):
    ref, _ = cs._reference(1e-3, cs.W0_PERTURBED, references)
    e = {a: cs._errors(cs._cosim(1e-3, a, "inprocess", cs.W0_PERTURBED)[0], ref)["euler"]
         for a in ("gauss-seidel", "jacobi")}
    assert e["gauss-seidel"] < 0.5 * e["jacobi"]
