"""BLAS thread control of the structural solves (components.blas_threads)."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

from components.blas_threads import ENV, blas_thread_limit, blas_threads
from components.errors import ParameterError


@pytest.mark.parametrize("raw, expected", [(None, 1), ("", 1), ("1", 1), (" 3 ", 3), ("0", None)])
def test_limit_from_the_environment(monkeypatch, raw, expected):
    if raw is None:
        monkeypatch.delenv(ENV, raising=False)
    else:
        monkeypatch.setenv(ENV, raw)
    assert blas_thread_limit() == expected


@pytest.mark.parametrize("raw", ["-1", "two", "1.5"])
def test_bad_setting_is_a_one_line_error_naming_the_variable(monkeypatch, raw):
    monkeypatch.setenv(ENV, raw)
    with pytest.raises(ParameterError, match=rf"^{ENV} = '{raw}': expected a non-negative integer") as e:
        blas_thread_limit()
    assert "\n" not in str(e.value)


def _blas_threads_now() -> list[int]:
    from threadpoolctl import threadpool_info

    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_limit_holds_inside_the_structural_solve_and_is_restored(monkeypatch):
    pytest.importorskip("threadpoolctl")
    import scipy.linalg

    from components.structure import fem
    from components.structure.geometry import hoop_truss

    monkeypatch.setenv(ENV, "1")
    before = _blas_threads_now()
    seen = []
    eigh = scipy.linalg.eigh

    def spy(*a, **k):
        seen.append(_blas_threads_now())
        return eigh(*a, **k)

    monkeypatch.setattr(fem.sla, "eigh", spy)
    env = dict(os.environ)
    fem.modal_analysis(fem.build_model(hoop_truss(4)), 3, method="dense")
    assert seen and all(n == [1] * len(n) for n in seen)
    assert _blas_threads_now() == before
    assert dict(os.environ) == env  # no environment variable written


def test_nested_blocks_keep_the_outer_limit():
    pytest.importorskip("threadpoolctl")
    with blas_threads(1):
        with blas_threads(2):
            assert set(_blas_threads_now()) == {1}
        assert set(_blas_threads_now()) == {1}


def test_without_threadpoolctl_nothing_changes(monkeypatch):
    # a host with only numpy and scipy: the block is a no-op, the solve gives the same modes
    from components.structure import fem
    from components.structure.geometry import hoop_truss

    model = fem.build_model(hoop_truss(4))
    ref = fem.modal_analysis(model, 3, method="dense")
    monkeypatch.setitem(sys.modules, "threadpoolctl", None)  # import raises ImportError
    with blas_threads(1):
        got = fem.modal_analysis(model, 3, method="dense")
    np.testing.assert_allclose(got.omega, ref.omega, rtol=1e-12)
