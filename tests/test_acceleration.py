"""Property-based tests of the fixed-point accelerations (cosim/algorithms/acceleration.py).

On affine fixed-point problems ``x = A x + b`` the theory is exact: IQN-ILS is
GMRES in disguise and reaches the fixed point once its columns span the space
(at most ``n + 1`` updates for dimension ``n``); Aitken's factor is the secant
through two iterates, so on a scalar affine map its second update is the fixed
point, also where the plain iteration diverges (``|a| > 1``).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cosim.algorithms.acceleration import IQNILS, Aitken, Relaxation, make_acceleration, qr_filter

_CI = os.environ.get("CI") == "true" and not os.environ.get("HYPOTHESIS_RANDOM")
FAST = settings(max_examples=120, deadline=None, database=None, derandomize=_CI)
FEWER = settings(max_examples=30, deadline=None, database=None, derandomize=_CI)

SEED = st.integers(min_value=0, max_value=2**32 - 1)


def _affine(seed: int, n: int, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random ``A`` (spectral radius ``radius``), ``b`` and the fixed point ``x*``, or none when ill-posed."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    rho = max(abs(np.linalg.eigvals(A)))
    A *= radius / rho
    b = rng.standard_normal(n)
    M = np.eye(n) - A
    assume(np.linalg.cond(M) < 1e4)
    return A, b, np.linalg.solve(M, b)


def _iterate(acc, H, x0: np.ndarray, updates: int) -> list[np.ndarray]:
    """The inputs ``x_0 .. x_updates`` of an accelerated iteration on ``H`` (one window)."""
    acc.start_window()
    xs = [np.asarray(x0, dtype=float)]
    for _ in range(updates):
        x = xs[-1]
        xs.append(acc.next(x, H(x)))
    return xs


# --------------------------------------------------------------------------- IQN-ILS
@FAST
@given(seed=SEED, n=st.integers(1, 6), radius=st.floats(0.1, 4.0))
def test_iqn_ils_reaches_the_fixed_point_of_a_linear_map_in_n_plus_1_updates(seed, n, radius):
    """Contractive or not (spectral radius up to 4, where the plain iteration diverges): the
    ``n + 1``-th update is the fixed point, to rounding times the conditioning."""
    A, b, xs = _affine(seed, n, radius)
    acc = IQNILS(reuse=0, filter_eps=0.0)
    x = _iterate(acc, lambda v: A @ v + b, np.zeros(n), n + 1)[-1]
    assert np.linalg.norm(x - xs) <= 1e-8 * (1.0 + np.linalg.norm(xs))


@FAST
@given(seed=SEED, n=st.integers(2, 6))
def test_plain_fixed_point_diverges_where_iqn_ils_converges(seed, n):
    """Spectral radius 2: the plain iteration's error grows, IQN-ILS's vanishes (same problem)."""
    A, b, xs = _affine(seed, n, 2.0)
    H = lambda v: A @ v + b  # noqa: E731
    plain = _iterate(Relaxation(1.0), H, np.zeros(n), 40)
    assert np.linalg.norm(plain[-1] - xs) > 100 * np.linalg.norm(plain[0] - xs)
    quasi = _iterate(IQNILS(reuse=0, filter_eps=0.0), H, np.zeros(n), n + 1)
    assert np.linalg.norm(quasi[-1] - xs) <= 1e-8 * (1.0 + np.linalg.norm(xs))


@FAST
@given(seed=SEED, n=st.integers(1, 5), radius=st.floats(0.1, 3.0),
       scales=st.lists(st.floats(1e-3, 1e3), min_size=5, max_size=5))
def test_iqn_ils_weights_make_it_independent_of_the_units(seed, n, radius, scales):
    """Measuring element ``i`` in units ``1/s_i`` (``x' = S x``) with weights ``1/s_i`` gives the
    same iterates, scaled: the weighted least squares sees the same numbers."""
    A, b, _ = _affine(seed, n, radius)
    S = np.array(scales[:n])
    H = lambda v: A @ v + b  # noqa: E731
    Hs = lambda v: S * H(v / S)  # noqa: E731
    a, c = IQNILS(reuse=0, filter_eps=1e-8), IQNILS(reuse=0, filter_eps=1e-8)
    a.start_window()
    c.start_window(1.0 / S)
    x, y = np.ones(n), S * np.ones(n)
    for _ in range(n + 1):
        x, y = a.next(x, H(x)), c.next(y, Hs(y))
        np.testing.assert_allclose(y / S, x, rtol=1e-6, atol=1e-9 * (1 + np.abs(x).max()))


def test_the_first_update_without_columns_is_the_initial_relaxation():
    acc = IQNILS(initial_omega=0.25)
    acc.start_window()
    np.testing.assert_array_equal(acc.next(np.array([1.0, 2.0]), np.array([3.0, 6.0])), [1.5, 3.0])


# --------------------------------------------------------------------------- filtering
@FAST
@given(seed=SEED, n=st.integers(3, 8), k=st.integers(1, 3), factor=st.floats(-5.0, 5.0).filter(lambda f: abs(f) > 1e-3))
def test_qr_filter_drops_a_duplicated_column(seed, n, k, factor):
    """A column equal to a multiple of a newer one (or to a sum of newer ones) is dropped; the kept
    columns factor as ``Q R`` with orthonormal ``Q``."""
    rng = np.random.default_rng(seed)
    V = rng.standard_normal((n, k))
    dup = np.column_stack([V, factor * V[:, -1], V.sum(axis=1)])
    keep, Q, R = qr_filter(dup, 1e-8)
    assert keep == list(range(k))
    assert Q is not None and R is not None
    np.testing.assert_allclose(Q.T @ Q, np.eye(k), atol=1e-12)
    np.testing.assert_allclose(Q @ R, dup[:, keep], atol=1e-12 * np.abs(dup).max())
    assert np.allclose(R, np.triu(R))


@FAST
@given(seed=SEED, n=st.integers(3, 8), eps=st.floats(1e-6, 0.1))
def test_qr_filter_drops_columns_nearly_in_the_span_of_the_newer(seed, n, eps):
    """A column whose part orthogonal to the newer ones is below ``eps`` of its length is dropped,
    one well above it is kept."""
    rng = np.random.default_rng(seed)
    q = np.linalg.qr(rng.standard_normal((n, 2)))[0]
    a, b = 3.0 * q[:, 0], 2.0 * q[:, 1] + q[:, 0]  # well apart: neither is filtered
    orth = rng.standard_normal(n)
    orth -= q @ (q.T @ orth)
    orth /= np.linalg.norm(orth)
    inside = a + b
    near = inside + 0.5 * eps * np.linalg.norm(inside) * orth
    far = inside + 4.0 * eps * np.linalg.norm(inside) * orth
    assert qr_filter(np.column_stack([a, b, near]), eps)[0] == [0, 1]
    assert qr_filter(np.column_stack([a, b, far]), eps)[0] == [0, 1, 2]


@FAST
@given(seed=SEED, n=st.integers(2, 5), radius=st.floats(0.2, 3.0))
def test_reused_columns_of_a_repeated_window_are_filtered(seed, n, radius):
    """The same problem solved in two windows: the second window's new columns repeat the first's,
    the filter keeps at most ``n`` of them (the dimension) and the second window needs fewer updates."""
    A, b, xs = _affine(seed, n, radius)
    H = lambda v: A @ v + b  # noqa: E731
    acc = IQNILS(reuse=4, filter_eps=1e-8)
    first = _iterate(acc, H, np.zeros(n), n + 1)
    assert np.linalg.norm(first[-1] - xs) <= 1e-8 * (1 + np.linalg.norm(xs))
    acc.start_window()
    x = np.zeros(n)
    x = acc.next(x, H(x))  # the reused columns alone: already the fixed point
    assert np.linalg.norm(x - xs) <= 1e-6 * (1 + np.linalg.norm(xs))
    x = acc.next(x, H(x))
    assert acc.columns()[0].shape[1] > n and acc.columns_used <= n and acc.columns_dropped >= 1


# --------------------------------------------------------------------------- reuse
def _iterations_to(acc, problems, tol: float, most: int = 60) -> int:
    total = 0
    x = np.zeros(problems[0][0].shape[0])
    for A, b in problems:
        acc.start_window()
        for k in range(1, most + 1):
            xt = A @ x + b
            if np.linalg.norm(xt - x) <= tol * max(1.0, np.linalg.norm(xt)):
                break
            x = acc.next(x, xt)
        total += k
    return total


@FEWER
@given(seed=SEED, n=st.integers(4, 10), drift=st.floats(1e-4, 1e-2))
def test_reuse_of_past_windows_lowers_the_iterations_on_related_problems(seed, n, drift):
    """Ten windows of slowly changing affine maps (as the time windows of a smooth run): with the
    columns of past windows the sum of iterations is lower than starting each window afresh."""
    rng = np.random.default_rng(seed)
    A0 = rng.standard_normal((n, n))
    A0 *= 1.5 / max(abs(np.linalg.eigvals(A0)))
    assume(np.linalg.cond(np.eye(n) - A0) < 1e3)
    b0 = rng.standard_normal(n)
    problems = [(A0 + drift * k * np.sin(np.arange(n * n).reshape(n, n) + k), b0 + 0.1 * k) for k in range(10)]
    fresh = _iterations_to(IQNILS(reuse=0, filter_eps=1e-6), problems, 1e-10)
    reused = _iterations_to(IQNILS(reuse=8, filter_eps=1e-6), problems, 1e-10)
    assert reused < fresh


# --------------------------------------------------------------------------- Aitken
A_SCALAR = st.floats(-10.0, 10.0).filter(lambda a: abs(a - 1.0) > 0.05)


@FAST
@given(a=A_SCALAR, b=st.floats(-10.0, 10.0), x0=st.floats(-10.0, 10.0), omega=st.floats(0.05, 1.0))
def test_aitken_solves_a_scalar_affine_map_in_two_updates(a, b, x0, omega):
    """The second update is the secant's root, the fixed point ``b / (1 - a)``: contractive or not."""
    xs = b / (1.0 - a)
    assume(abs(x0 - xs) > 1e-6)
    x = _iterate(Aitken(omega), lambda v: a * v + b, np.array([x0]), 2)[-1]
    assert abs(x[0] - xs) <= 1e-9 * (1.0 + abs(xs) + abs(x0)) / min(1.0, abs(1.0 - a))


@FAST
@given(a=st.floats(1.2, 6.0), sign=st.sampled_from([-1.0, 1.0]), eps=st.floats(0.0, 0.1),
       b=st.floats(-2.0, 2.0))
def test_aitken_converges_on_non_contractive_scalar_maps_where_plain_iteration_diverges(a, sign, eps, b):
    """``g(x) = s a x + eps sin x + b`` with ``|g'| > 1`` near the fixed point: the plain iteration
    moves away from it, Aitken converges to a fixed point (residual below 1e-12)."""
    g = lambda v: sign * a * v + eps * np.sin(v) + b  # noqa: E731
    x = np.array([0.0])
    xs = _iterate(Aitken(0.5), g, x, 40)
    res = [abs(g(v)[0] - v[0]) for v in xs]
    assert min(res) <= 1e-12 * (1 + abs(b))
    plain = _iterate(Relaxation(1.0), g, x, 30)
    r_plain = [abs(g(v)[0] - v[0]) for v in plain]
    assume(r_plain[0] > 1e-6)
    assert r_plain[-1] > 10 * r_plain[0]


@FAST
@given(c=st.floats(-0.95, 0.95), b=st.floats(-3.0, 3.0), x0=st.floats(-5.0, 5.0))
def test_aitken_converges_on_contractive_scalar_maps(c, b, x0):
    """``g(x) = c tanh(x) + b`` (Lipschitz ``|c| < 1``): residual below 1e-12 within 30 updates."""
    g = lambda v: c * np.tanh(v) + b  # noqa: E731
    xs = _iterate(Aitken(0.5), g, np.array([x0]), 30)
    assert min(abs(g(v)[0] - v[0]) for v in xs) <= 1e-12


def test_aitken_first_factor_of_a_window_is_the_bounded_last_one():
    """preCICE's rule: ``sign(w) min(w0, |w|)`` of the last factor at a window's first iteration."""
    acc = Aitken(0.5)
    _iterate(acc, lambda v: -3.0 * v + 1.0, np.array([0.0]), 2)
    assert acc.omega == pytest.approx(0.25)  # 1 / (1 - a)
    acc.start_window()
    x = acc.next(np.array([0.0]), np.array([1.0]))
    assert acc.omega == pytest.approx(0.25) and x[0] == pytest.approx(0.25)


# --------------------------------------------------------------------------- options
@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, math.nan, True, "0.5"])
def test_relaxation_factors_out_of_range_are_refused(bad):
    for make in (lambda: Relaxation(bad), lambda: Aitken(bad), lambda: IQNILS(initial_omega=bad)):
        with pytest.raises(ValueError, match="must be a number in \\(0, 1\\]"):
            make()


def test_make_acceleration_names():
    assert isinstance(make_acceleration("none"), Relaxation) and make_acceleration("none").omega == 1.0
    assert make_acceleration("constant", initial_omega=0.3).omega == 0.3
    assert isinstance(make_acceleration("aitken"), Aitken)
    q = make_acceleration("iqn-ils", reuse=3, filter_eps=1e-4)
    assert isinstance(q, IQNILS) and (q.reuse, q.filter_eps) == (3, 1e-4)
    with pytest.raises(ValueError, match="acceleration must be one of none, constant, aitken, iqn-ils"):
        make_acceleration("broyden")
