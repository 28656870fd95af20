"""The component numerics give the reference outputs of their numpy formulation (464965c).

``tests/data/component_reference.npz`` holds the outputs of every case of
:mod:`tests.component_cases` (each paper component alone, seeded random inputs,
every output after every step) and the table of the paper's 1 s controlled run,
all produced by 464965c; see that module for how
to regenerate them. What "same" means, per component (docs/components.md):

* thermal, PD controller: bit for bit (the same floating-point operations in the
  same order, in plain floats or fused numpy);
* attitude, sliding-mode controller, structure: within ``RTOL`` of each output
  port's largest magnitude over the run (plain-float sums and fused matrix
  products round differently from numpy's small ``@``/``einsum``, which use
  fused multiply-adds, in the last bit; measured: below 6e-16);
* the paper's 1 s run (in process, every recorded column): within 1e-12 of the
  column's largest magnitude.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.component_cases import cases, paper_run, run_case

REFERENCE = Path(__file__).resolve().parent / "data" / "component_reference.npz"

#: Relative tolerance (of a port's largest magnitude over the run) per case prefix; 0 = bit for bit.
RTOL = {"thermal": 0.0, "smc": 1e-14, "pd": 0.0, "attitude": 1e-14, "structure": 1e-14}


@pytest.fixture(scope="module")
def reference():
    # the reference was made with a one-thread BLAS (tests/component_cases.py), today's default
    # with threadpoolctl; without it the solve runs on every thread and its last bits differ
    pytest.importorskip("threadpoolctl", reason="the modal solve's BLAS threads cannot be limited")
    with np.load(REFERENCE) as d:
        return {k: d[k] for k in d.files}


def _port_slices(case):
    c = case[0]()
    out, i = [], 0
    for p in c.ports_of("output"):
        out.append((p.name, slice(i, i + p.n)))
        i += p.n
    return out


@pytest.mark.parametrize("name", list(cases()))
def test_component_matches_reference(name, reference):
    case = cases()[name]
    got = run_case(case)
    ref = reference[name]
    assert got.shape == ref.shape
    rtol = RTOL[name.split("_")[0]]
    for port, sl in _port_slices(case):
        scale = float(np.abs(ref[:, sl]).max())
        err = float(np.abs(got[:, sl] - ref[:, sl]).max())
        assert err <= rtol * scale, f"{name}: output {port} differs by {err:.3g} (scale {scale:.3g})"


def test_paper_run_matches_reference(reference):
    cols, rows = paper_run(1.0)
    assert cols == list(reference["paper_1s_columns"])
    ref = reference["paper_1s"]
    assert rows.shape == ref.shape
    scale = np.abs(ref).max(axis=0)
    err = np.abs(rows - ref).max(axis=0)
    bad = [(c, e, s) for c, e, s in zip(cols, err, scale) if e > 1e-12 * s]
    assert not bad, f"{len(bad)} columns differ, first: {bad[0]}"


# --------------------------------------------------------------------------- plain floats = numpy
# Property tests: the plain-float kernels against a direct numpy transcription of the same
# equations (independent implementations), for arbitrary states and inputs.
import os  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra.numpy import arrays  # noqa: E402

from components.attitude import held_acceleration, rk4_attitude_step  # noqa: E402

# as tests/test_properties.py: derandomised under CI, new examples locally
_PROPS = settings(max_examples=100, deadline=None, database=None,
                  derandomize=os.environ.get("CI") == "true" and not os.environ.get("HYPOTHESIS_RANDOM"))
_vec = lambda n, s=1.0: arrays(float, n, elements=st.floats(-s, s))  # noqa: E731


def _spd(a: np.ndarray) -> np.ndarray:
    return a @ a.T + 3.0 * np.eye(3)


@_PROPS
@given(_vec(3, 2.0), _vec(3), _vec(3), _vec(4), _vec((3, 3), 2.0), _vec((4, 3), 0.3))
def test_held_acceleration_is_eq_24(w, Tc, D, ed, a, delta):
    J = _spd(a)
    Jinv = np.linalg.inv(J - delta.T @ delta) if np.linalg.eigvalsh(J - delta.T @ delta)[0] > 0.1 else np.eye(3)
    ref = Jinv @ (Tc + D - np.cross(w, J @ w + delta.T @ ed))
    got = np.array(held_acceleration(Tc, D, ed, J, delta, Jinv)(w.tolist()))
    scale = np.abs(Jinv).max() * (np.abs(Tc).max() + np.abs(D).max() + 2.0 * np.abs(w).max()
                                 * (np.abs(J).max() * 3 * np.abs(w).max() + np.abs(delta).max() * 4) + 1e-300)
    assert np.abs(got - ref).max() <= 1e-14 * scale


def _rk4_numpy(q, w, h, n, f):
    # the classical RK4 of q' = 1/2 q (x) [0, w], w' = f(w), written with numpy
    def qdot(q, w):
        Om = np.array([[0.0, -w[0], -w[1], -w[2]], [w[0], 0.0, w[2], -w[1]],
                       [w[1], -w[2], 0.0, w[0]], [w[2], w[1], -w[0], 0.0]])
        return 0.5 * Om @ q
    dt = h / n
    for _ in range(n):
        k1q, k1w = qdot(q, w), f(w)
        k2q, k2w = qdot(q + dt / 2 * k1q, w + dt / 2 * k1w), f(w + dt / 2 * k1w)
        k3q, k3w = qdot(q + dt / 2 * k2q, w + dt / 2 * k2w), f(w + dt / 2 * k2w)
        k4q, k4w = qdot(q + dt * k3q, w + dt * k3w), f(w + dt * k3w)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w + dt / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        q = q / np.linalg.norm(q)
    return q, w


@_PROPS
@given(_vec(4), _vec(3), st.floats(1e-4, 0.1), st.integers(1, 5), _vec((3, 3)))
def test_rk4_attitude_step_is_classical_rk4(q, w, h, n, A):
    if np.linalg.norm(q) < 0.1:
        q = q + np.array([1.0, 0.0, 0.0, 0.0])
    q = q / np.linalg.norm(q)
    f = lambda v: A @ np.asarray(v) - 0.1 * np.asarray(v)  # noqa: E731 - any smooth field
    q1, w1 = rk4_attitude_step(q, w, h, n, lambda v: tuple(f(v)))
    q2, w2 = _rk4_numpy(q, w, h, n, f)
    assert np.abs(q1 - q2).max() <= 1e-14
    assert np.abs(w1 - w2).max() <= 1e-14 * (1.0 + np.abs(w2).max())
