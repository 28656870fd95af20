"""`cosim reproduce` sections 'uncontrolled' and 'controlled' (monolithic reference)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hooptruss.reproduce import SECTIONS
from hooptruss.reproduce import attitude as rep


def test_sections_are_registered():
    assert SECTIONS["uncontrolled"] == SECTIONS["controlled"] == "hooptruss.reproduce.attitude"


def test_paper_tables_are_reordered_to_roll_pitch_yaw():
    # printed columns: Rolling, Yawing, Pitching
    assert rep.PAPER["angle_bias_deg"]["1"] == [1.313e-3, 4.055e-4, 6.569e-4]
    assert rep.PAPER["rate_bias_deg_s"]["0.5"] == [3.840e-3, 5.570e-3, 3.959e-3]
    assert set(rep.PAPER["angle_bias_deg"]) == set(rep.TABLE5_TIMES)
    assert set(rep.PAPER["rate_bias_deg_s"]) == set(rep.TABLE6_TIMES)


def test_uncontrolled_section():
    r = rep.run("uncontrolled")
    json.dumps(r)
    assert r["angular_momentum_drift_rel"] < 1e-9
    assert r["angular_momentum_drift_rel_spinning"] < 1e-9
    assert len(r["peak_attitude_deg"]) == 3
    assert 0 < max(r["peak_attitude_deg"]) < 1e-3          # bounded: no Figure-14 divergence
    assert r["rigid_peak_attitude_deg"] == [0.0, 0.0, 0.0]
    lines = rep.report("uncontrolled", r)
    assert any("Figure 14" in s for s in lines)


@pytest.mark.slow
def test_controlled_section():
    r = rep.run("controlled")
    json.dumps(r)
    # (<= 0.03 would hold for any law: the per-axis clip guarantees it.) The boundary-layer law
    # never reaches the limit; the sign law sits on it.
    assert r["torque_max_Nm"] < 0.5 * 0.03
    assert r["sign"]["torque_max_Nm"] == 0.03
    assert r["max_error_after_1s_deg"] < 1e-3
    assert set(r["angle_bias_deg"]) == set(rep.TABLE5_TIMES)
    assert set(r["rate_bias_deg_s"]) == set(rep.TABLE6_TIMES)
    assert all(len(v) == 3 for v in r["angle_bias_deg"].values())
    assert np.isfinite(r["settling_time_s"])
    lines = rep.report("controlled", r)
    assert any("Table 5" in s for s in lines) and any("Table 6" in s for s in lines)


def test_reference_records_nodes_without_changing_the_run():
    """Asking for node histories changes no other output, bit for bit; at t = 0 (T = T_ref, eta = 0) they are 0."""
    import numpy as np

    from hooptruss.reference import run_reference

    a = run_reference(4.0, None, t_segment=1.0)
    b = run_reference(4.0, None, t_segment=1.0, nodes=(9, 25))
    assert a.nodes == {} and set(b.nodes) == {9, 25}
    for key in ("euler", "w", "eta", "eta_dot", "H"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    u, rot = b.nodes[25]
    assert u.shape == rot.shape == (5, 3)
    assert not u[0].any() and not rot[0].any() and np.abs(u[-1]).max() > 0
