"""Same numbers after the issue-12 rewrite of the component numerics.

``tests/data/component_reference.npz`` holds the outputs of every case of
:mod:`tests.component_cases` (each paper component alone, seeded random inputs,
every output after every step) and the table of the paper's 1 s controlled run,
all produced by the commit before the rewrite (464965c); see that module for how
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
