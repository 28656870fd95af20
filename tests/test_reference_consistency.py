"""The monolithic reference's fused projections equal the structure component's own (were run-time self-checks)."""

from __future__ import annotations

import numpy as np
import pytest

from hooptruss.reference import MonolithicReference


@pytest.fixture(scope="module")
def ref():
    return MonolithicReference(controller=None)


def test_stacked_thermal_projection_equals_the_structure(ref):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, ref.nb)) * 20.0 + ref.T_ref
    want = ref.mm.modal_thermal_force(x[0], x[1], x[2], ref.T_ref, ref.alpha_T)
    np.testing.assert_allclose(ref.modal_load(x, np.zeros(3)), want, rtol=1e-12, atol=1e-30)


def test_centrifugal_projection_equals_the_structure(ref):
    assert ref.centrifugal  # the structure's default
    x = np.vstack([np.full(ref.nb, ref.T_ref), np.zeros((2, ref.nb))])  # no thermal load
    for w in ([0.3, -0.2, 0.7], [1e-3, 0.0, 0.0], [0.0, 2.0, -1.0]):
        w = np.asarray(w)
        np.testing.assert_allclose(ref.modal_load(x, w), ref.mm.modal_centrifugal_force(w), rtol=1e-12, atol=0.0)
