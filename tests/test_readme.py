"""The README's Python example (section "Systems") runs as printed and gives the oscillator's answer.

The snippet is read from README.md itself, so the test fails when the README's code breaks.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from components.oscillator import two_mass_exact
from cosim.core.result import RunResult

README = Path(__file__).resolve().parent.parent / "README.md"


def readme_snippet(section: str = "Systems") -> str:
    """The single ```python block of the README section ``## section``."""
    text = README.read_text()
    m = re.search(rf"^## {re.escape(section)}\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, f"README.md has no '## {section}' section"
    blocks = re.findall(r"^```python\n(.*?)^```", m.group(1), re.S | re.M)
    assert len(blocks) == 1, f"expected one ```python block in '## {section}', found {len(blocks)}"
    return blocks[0]


@pytest.fixture(scope="module")
def result():
    ns: dict = {"__name__": "readme_snippet"}
    exec(compile(readme_snippet(), str(README) + ":Systems", "exec"), ns)
    assert "result" in ns, "the README snippet no longer defines `result`"
    return ns["result"]


def test_snippet_returns_a_run_result_on_a_1_ms_grid_to_10_s(result):
    assert isinstance(result, RunResult)
    assert len(result.time) == 10001
    np.testing.assert_allclose(result.time, 1e-3 * np.arange(10001), rtol=0, atol=1e-12)
    assert result.time[0] == 0.0 and result.time[-1] == pytest.approx(10.0, abs=1e-12)
    for col in ("mass1.x", "mass1.v", "mass2.x", "mass2.v"):
        assert col in result.columns


def test_snippet_matches_the_closed_form_oscillator(result):
    """mass1.x against two_mass_exact with the catalogue defaults (m = k = kc = 1, c = 0).

    Tolerance: the split oscillator is exact within each slave (exact step, inputs held), so the
    only error is the coupling's zero-order hold, first order in the macro step: with mass2 at
    2 ms the measured max |x1 - exact| over 10 s is 1.2e-4 m (0.12 % of the 0.1 m amplitude, i.e.
    ~0.06 m/s times the 2 ms step). The run is deterministic (matrix-exponential steps, no
    adaptive solver), so round-off is ~1e-15 m and 2e-4 m is a safe bound that still fails on a
    change of the example's algorithm, steps or connections (Jacobi: 2.6e-4 m; mass2 at 4 ms:
    3.7e-4 m; a wrong or missing connection: ~0.1 m).
    """
    t = result.time
    exact = two_mass_exact(t, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, [0.1, 0.0, 0.0, 0.0])
    x1, x2 = result.column("mass1.x"), result.column("mass2.x")
    assert x1[0] == 0.1 and x2[0] == 0.0
    assert np.abs(exact[:, 2]).max() > 0.05          # the coupling really moves mass2
    err1 = np.abs(x1 - exact[:, 0]).max()
    assert err1 < 2e-4, err1
    assert np.abs(x2 - exact[:, 2]).max() < 4e-4    # measured 2.4e-4 m
    # and at the end (10 s): the phase error has not grown past the same bound
    assert abs(x1[-1] - exact[-1, 0]) < 2e-4
