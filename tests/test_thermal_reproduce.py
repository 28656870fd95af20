"""`cosim reproduce --only thermal`: the JSON object and the report of Figures 8-9."""

from __future__ import annotations

import json

import numpy as np
import pytest

from components.thermal import TubeThermal
from hooptruss.reproduce import SECTIONS
from hooptruss.reproduce import thermal as section


@pytest.fixture(scope="module")
def result():
    # (its wall time is a benchmark figure: benchmarks/bench_thermal.py, not a test)
    return section.run("thermal")


def test_registered():
    assert SECTIONS["thermal"] == "hooptruss.reproduce.thermal"


def test_json_contract(result):
    r = result
    json.dumps(r)   # plain JSON types only
    assert r["T0_K"] == 330.0
    names = [c["name"] for c in r["classes"]]
    assert names == ["horizontal", "vertical", "diagonal_rising", "diagonal_falling"]
    for c in r["classes"]:
        for key in ("name", "beta_deg", "T_mean_final_K", "T_pert_final_K", "t_settle_pert_s",
                    "t_settle_mean_s"):
            assert key in c


def test_finals_are_the_closed_form_steady_states(result):
    tube = TubeThermal()
    for c in result["classes"]:
        assert c["T_mean_final_K"] == pytest.approx(float(tube.steady_mean(c["beta_deg"])), rel=1e-6)
        assert c["T_pert_final_K"] == pytest.approx(float(tube.steady_pert(c["beta_deg"])), rel=1e-6)
    assert result["class_spread_K"] < 1e-9
    assert [c["beta_deg"] for c in result["classes"]] == [60.0, 30.0, 75.0, 15.0]


def test_paper_statements(result):
    ck = result["checks"]
    assert ck["pert_reaches_2pct_within_100s"]
    assert ck["mean_much_slower_than_pert"]
    assert ck["lower_beta_higher_T"]
    assert ck["beta75_cools_others_warm"]
    # strictly, the warming classes' perturbation drifts after 100 s (its damping grows with Tbar^3)
    assert not ck["pert_stays_within_2pct_after_100s"]
    cl = {c["beta_deg"]: c for c in result["classes"]}
    assert 60 < cl[60.0]["t_settle_pert_s"] < 100 and 60 < cl[75.0]["t_settle_pert_s"] < 100
    assert cl[75.0]["t_settle_mean_s"] > cl[60.0]["t_settle_mean_s"] > cl[15.0]["t_settle_mean_s"]
    assert cl[15.0]["pert_overshoot_pct"] > 2.0 and cl[75.0]["pert_overshoot_pct"] == 0.0
    fd = result["fd_reference"]
    assert fd["max_rel_err_mean"] < 5e-3 and fd["max_err_pert_over_final"] < 5e-2


def test_report_lines(result):
    lines = section.report("thermal", result)
    text = "\n".join(lines)
    assert "stable within about 100 s" in text and "| 15 | 428.73 | 428.73 |" in text
    assert "DOES NOT HOLD" not in text
    assert all(isinstance(s, str) for s in lines)


def test_settling_time_definitions():
    t = np.linspace(0, 100, 1001)
    y = 1 - np.exp(-t / 10)
    assert section.settling_time(t, y) == pytest.approx(-10 * np.log(0.02 + np.exp(-10)), abs=0.01)
    assert section.reaching_time(t, y) == pytest.approx(section.settling_time(t, y), abs=1e-9)
    over = np.minimum(t / 10, 1.05) - 0.05 * np.clip((t - 20) / 60, 0, 1)   # overshoot then drift
    assert section.reaching_time(t, over) == pytest.approx(9.8, abs=0.01)
    assert section.settling_time(t, over) == pytest.approx(20 + 60 * 0.03 / 0.05, abs=0.01)
