"""The orbit report's thermal figures (hooptruss/orbit_thermal.py).

* ``beam_extremes`` (pure function, hypothesis): against a plain loop over rows and beams.
* ``exit_convergence`` (slow, orbit + thermal runs): the eclipse-exit temperature converges at
  second order with the input ramps and to 0.05 K at the scenario's 1 s step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hooptruss.orbit_thermal import THERMAL_STEP, beam_extremes

temps = arrays(float, (6, 5), elements=st.floats(150.0, 500.0))
perts = arrays(float, (6, 5), elements=st.floats(-20.0, 20.0))


@settings(max_examples=50, deadline=None)
@given(temps, perts, perts)
def test_beam_extremes_are_the_coldest_and_hottest_beam_and_surface_point(T, Ty, Tz):
    t = np.arange(6) * 10.0
    r = beam_extremes(t, T, Ty, Tz)
    best = {"min_mean": (math.inf,), "max_mean": (-math.inf,), "min_surf": (math.inf,), "max_surf": (-math.inf,)}
    for i in range(6):
        for j in range(5):
            a = math.hypot(Ty[i, j], Tz[i, j])
            for key, v, better in (("min_mean", T[i, j], v_lt), ("max_mean", T[i, j], v_gt),
                                   ("min_surf", T[i, j] - a, v_lt), ("max_surf", T[i, j] + a, v_gt)):
                if better(v, best[key][0]):
                    best[key] = (v, j + 1, t[i])
    for key, (kind, which) in {"min_mean": ("T_beam_min_K", "mean"), "max_mean": ("T_beam_max_K", "mean"),
                               "min_surf": ("T_beam_min_K", "surface"),
                               "max_surf": ("T_beam_max_K", "surface")}.items():
        got = r[kind][which]
        assert got["K"] == pytest.approx(best[key][0], rel=1e-15)
        assert (got["beam"], got["t_s"]) == best[key][1:]
    assert r["T_beam_min_K"]["surface"]["K"] <= r["T_beam_min_K"]["mean"]["K"]
    assert r["T_beam_max_K"]["surface"]["K"] >= r["T_beam_max_K"]["mean"]["K"]


def v_lt(a: float, b: float) -> bool:
    return a < b


def v_gt(a: float, b: float) -> bool:
    return a > b


@pytest.mark.slow
def test_eclipse_exit_temperature_converges_with_the_thermal_step():
    """Steps 4, 2, 1, 0.5 s with ramps (~1 min): second order, the default within 0.05 K of the finest."""
    from components.orbit import Orbit
    from hooptruss.orbit_scenario import scenario_parameters, shadow_transitions
    from hooptruss.orbit_thermal import exit_convergence

    params = scenario_parameters()
    tr = shadow_transitions(Orbit(**{k: v for k, v in params["orbit"].items() if k != "q"}))
    cv = exit_convergence(params, tr["pen_exit"], steps=(4.0, 2.0, 1.0, 0.5), held=False)
    d = [cv["ramps"][k]["max_beam_diff_from_finest_K"] for k in ("4", "2", "1")]
    # differences from the finest, C (h^2 - 0.25) at second order: ratios 15.75 / 3.75 = 4.2 and 3.75 / 0.75 = 5
    assert d[0] / d[1] == pytest.approx(4.2, rel=0.3) and d[1] / d[2] == pytest.approx(5.0, rel=0.3)
    assert cv["finest_two_max_beam_diff_K"] < 0.05
    assert cv["ramps"][f"{THERMAL_STEP:g}"]["max_beam_diff_from_finest_K"] < 0.05
