"""Monolithic reference: conservation, rigid limit, closed loop, agreement with the components."""

from __future__ import annotations

import numpy as np
import pytest

from components.errors import ParameterError
from hooptruss.reference import MonolithicReference, run_reference

W0 = [1e-3, -2e-3, 1.5e-3]


def test_momentum_conserved_without_control_to_1e_9():
    """Tc = 0, thermal shock on: R(q) (J w + delta^T eta') constant over 100 s."""
    r = run_reference(100.0, controller=None, attitude={"w0": W0})
    dH, rel = r.momentum_drift()
    assert np.linalg.norm(r.H[0]) > 1.0
    assert rel < 1e-9
    # the thermal load really acts: the antenna moves and exchanges momentum with the hub
    assert np.abs(r.eta).max() > 1e-7 and np.abs(r.D).max() > 1e-7


def test_momentum_conserved_from_rest_paper_initial_condition():
    """theta(0) = 0, w(0) = 0: H stays 0 to 1e-9 of the momentum hub and antenna exchange."""
    r = run_reference(100.0, controller=None)
    dH, rel = r.momentum_drift()
    exchanged = np.linalg.norm(r.w @ r.extra["J"].T, axis=1).max()
    assert exchanged > 1e-9
    assert rel < 1e-9
    # bounded excursion, no divergence: the attitude is far below a degree
    assert np.degrees(np.abs(r.euler)).max() < 1e-3


def test_rigid_antenna_attitude_stays_zero_under_thermal_shock():
    """delta = 0 (the paper's 'single rigid body'): thermal loads cannot move the hub."""
    r = run_reference(20.0, controller=None, attitude={"coupling": "rigid"})
    assert np.abs(r.euler).max() == 0.0
    assert np.abs(r.w).max() == 0.0


@pytest.mark.parametrize("switching, alpha_T", [("sat", 1e-8), ("sign", 1e-8), ("sat", 1e-5)])
def test_paper_gains_with_thermal_shock_meet_torque_and_accuracy(switching, alpha_T):
    """The applied torque is the law's clipped to 0.03 N m; attitude error < 1e-3 deg after 1 s.

    (``|Tc| <= 0.03`` alone would hold for any law: the clip guarantees it. What can fail is
    that the reference applies exactly ``clip(Tc_unsat)`` at every sample, that the sign law
    really drives the demand beyond the limit, and that the sat law never needs the clip.)
    """
    r = run_reference(2.0, controller="smc", structure={"alpha_T": alpha_T},
                      controller_params={"switching": switching})
    np.testing.assert_array_equal(r.Tc, np.clip(r.Tc_unsat, -0.03, 0.03))
    after = r.t >= 1.0
    assert np.degrees(np.abs(r.euler[after])).max() < 1e-3
    if switching == "sign":   # rho2 = 3 N m: the wheel torque chatters at its limit
        assert np.abs(r.Tc_unsat).max() > 1.0                 # the demand is far beyond the limit
        assert (np.abs(r.Tc_unsat) > 0.03).mean() > 0.5        # saturated most of the time
        assert np.abs(r.Tc).max() == 0.03
    else:                     # boundary layer: the torque follows the disturbance, unclipped
        assert np.abs(r.Tc_unsat).max() < 0.5 * 0.03
        assert np.abs(r.Tc[-1] + r.D[-1]).max() < 0.05 * np.abs(r.D[-1]).max()


def _cosim(t_end: float, h: float, control: bool, w0=(0.0, 0.0, 0.0)):
    """The paper's system (one definition, hooptruss.paper) in process, every component at ``h``."""
    from hooptruss.paper import paper_system

    s = paper_system(macro_step=h, stop_time=t_end, thermal_multiple=1,
                     controller="SlidingModeController" if control else None,
                     attitude={"w0": list(w0)}, record=["attitude.euler", "attitude.H"])
    with s.build(master="inprocess") as ex:
        r = ex.run()
    E = np.column_stack([r.column(f"attitude.euler[{i}]") for i in (1, 2, 3)])
    H = np.column_stack([r.column(f"attitude.H[{i}]") for i in (1, 2, 3)])
    return E[1:], H[1:]


def test_reference_agrees_with_inprocess_components_controlled():
    E, _ = _cosim(2.0, 1e-3, True)
    r = run_reference(2.0, "smc")
    err = np.abs(E - r.euler[1:]).max(0) / np.abs(r.euler).max(0)
    assert err.max() < 0.05


def test_cosim_momentum_error_is_first_order_coupling_error():
    drifts = []
    for h in (1e-2, 5e-3):
        E, H = _cosim(20.0, h, False, W0)
        drifts.append(np.abs(H - H[0]).max() / np.linalg.norm(H[0]))
    r = run_reference(20.0, None, attitude={"w0": W0}, t_segment=1e-2)
    assert r.momentum_drift()[1] < 1e-9
    assert 1e-8 < drifts[0] < 1e-4
    assert 1.7 < drifts[0] / drifts[1] < 2.3   # halves with the macro step


def test_reference_rejects_inconsistent_spacecraft():
    with pytest.raises(ParameterError, match="different spacecraft"):
        MonolithicReference(attitude={"boom_length": 2.5}, structure={"boom_length": 3.0})
    with pytest.raises(ParameterError, match="controller"):
        MonolithicReference(controller="lqg")
