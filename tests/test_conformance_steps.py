"""Step-size caches tolerate the jitter of t(n+1) - t(n) (fmpy, libcosim)."""

from __future__ import annotations

import numpy as np

from components.base import same_step
from components.oscillator import CoupledMass


def _jittered_steps(h: float, n: int, t0: float = 0.0) -> np.ndarray:
    t = t0 + h * np.arange(n + 1)
    return np.diff(t)  # what fmpy and libcosim pass: differs from h in the last digits


def test_same_step():
    assert same_step(1e-3, 1e-3 * (1 + 1e-13)) and not same_step(1e-3, 1.001e-3)


def test_oscillator_caches_one_transition_under_jittered_steps(monkeypatch):
    hs = _jittered_steps(1e-3, 2000, t0=3.0)
    assert len(set(hs.tolist())) > 2  # the jitter is real
    calls = []
    orig = CoupledMass._transition
    monkeypatch.setattr(CoupledMass, "_transition", lambda self, h: calls.append(h) or orig(self, h))
    a, b = CoupledMass(x0=0.1), CoupledMass(x0=0.1)
    a.initialize(3.0), b.initialize(3.0)
    t = 3.0
    for h in hs:
        a.step(t, float(h))
        b.step(t, float(hs[0]))
        t += float(h)
    assert len(calls) == 2  # one per component: the jitter reuses the cached step
    assert a["x"] == b["x"] and a["v"] == b["v"]  # bit for bit a constant-step run


def test_structure_transition_cache_tolerates_jitter():
    from components.structure.component import StructureModal as Structure

    s = Structure()
    s.initialize(0.0)
    for h in _jittered_steps(1e-2, 300, t0=5.0):
        s._transition(float(h))
    assert len(s._disc) == 1
    s._transition(2e-2)  # a genuinely different step is a new entry
    assert len(s._disc) == 2
