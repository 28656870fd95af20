"""Sliding-mode and comparison controllers: the law, its discretisation, margins, bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from components.attitude import coupling_data
from cosim.registry import registry
from components.controller import (PDController, SlidingModeController, SMCState, design_pid_lqr,
                                   linearized_plant, loop_margins, pid_continuous, smc_linear,
                                   smc_sample, wrap_angle)
from components.errors import ParameterError
from components.kinematics import euler_rate_inverse, euler_rate_matrix


def _gains(**kw):
    return SlidingModeController(**kw).gains()


# --------------------------------------------------------------------------- the law
def test_smc_sample_is_eq_28_to_36():
    """An independent evaluation of eq. (28)-(36) at a generic (large-angle) state."""
    g = _gains(switching="sat", phi=0.05)
    rng = np.random.default_rng(3)
    euler, w, cmd = rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.1
    st = SMCState(rng.normal(size=3) * 1e-3, rng.normal(size=3) * 1e-4, np.zeros(3), True)
    dt = 1e-3
    out, new = smc_sample(euler, w, cmd, st, dt, g)
    th_e = cmd - euler
    I1 = st.I1 + dt * th_e
    s_w = th_e + 10.0 * I1
    w_c = np.linalg.solve(euler_rate_matrix(euler), 10.0 * th_e + 3.0 * s_w)
    w_e = w_c - w
    s_n = w_e + 100.0 * (st.I2 + dt * w_e)
    Tc = (np.cross(w, g.J @ w) + g.J @ (out["w_cmd_dot"] + 100.0 * w_e)
          + 3.0 * np.clip(s_n / 0.05, -1, 1) + 300.0 * s_n)
    assert_allclose(out["w_cmd"], w_c, rtol=1e-12)
    assert_allclose(out["s_w"], s_w, rtol=1e-12)
    assert_allclose(out["s_n"], s_n, rtol=1e-12)
    assert_allclose(out["Tc_unsat"], Tc, rtol=1e-12)
    assert_allclose(out["Tc"], np.clip(Tc, -0.03, 0.03))
    assert_allclose(new.I1, I1, rtol=1e-12)
    assert_allclose(new.I2, st.I2 + dt * w_e, rtol=1e-12)


def test_analytic_rate_command_derivative_matches_finite_difference():
    """w_c' along a smooth trajectory with continuous integrals (eq. 31 differentiated)."""
    g = _gains()

    def theta(t):
        return np.array([0.2 * np.sin(t), -0.3 + 0.1 * t * t, 0.5 * np.cos(2 * t)])

    def theta_dot(t):
        return np.array([0.2 * np.cos(t), 0.2 * t, -np.sin(2 * t)])

    def I1(t):  # int_0^t theta_e with theta_c = 0
        return -np.array([0.2 * (1 - np.cos(t)), -0.3 * t + 0.1 * t**3 / 3, 0.25 * np.sin(2 * t)])

    def w_c(t):
        th = theta(t)
        th_e = -th
        return euler_rate_inverse(th) @ (10.0 * th_e + 3.0 * (th_e + 10.0 * I1(t)))

    t, h = 0.7, 1e-5
    fd = (w_c(t + h) - w_c(t - h)) / (2 * h)
    w = euler_rate_inverse(theta(t)) @ theta_dot(t)
    st = SMCState(I1(t), np.zeros(3), np.zeros(3), True)
    out, _ = smc_sample(theta(t), w, np.zeros(3), st, 0.0, g)
    assert_allclose(out["w_cmd"], w_c(t), rtol=1e-12)
    assert_allclose(out["w_cmd_dot"], fd, rtol=1e-7, atol=1e-9)


def test_backward_derivative_is_the_sample_difference():
    g = _gains(derivative="backward")
    st = SMCState.zero()
    o1, st = smc_sample([1e-3, 0, 0], np.zeros(3), np.zeros(3), st, 0.0, g)
    assert_allclose(o1["w_cmd_dot"], 0.0)
    o2, st = smc_sample([1.1e-3, 0, 0], np.zeros(3), np.zeros(3), st, 1e-3, g)
    assert_allclose(o2["w_cmd_dot"], (o2["w_cmd"] - o1["w_cmd"]) / 1e-3, rtol=1e-12)


def test_sign_switching_saturates_and_sat_is_linear_in_the_layer():
    sign = _gains(switching="sign")
    sat = _gains(switching="sat", phi=1e-4)
    st = SMCState.zero()
    # a tiny rate error: sign puts rho2 = 3 N m (clipped to 0.03) on it, sat stays proportional
    o_sign, _ = smc_sample(np.zeros(3), [1e-12, -1e-12, 0.0], np.zeros(3), st, 0.0, sign)
    o_sat, _ = smc_sample(np.zeros(3), [1e-12, -1e-12, 0.0], np.zeros(3), st, 0.0, sat)
    assert_allclose(np.abs(o_sign["Tc"][:2]), 0.03)
    assert np.abs(o_sat["Tc"]).max() < 1e-6


def test_linearised_smc_matches_the_law_at_small_signals():
    g = _gains()
    lin = smc_linear(g)
    rng = np.random.default_rng(0)
    th, w, I1, I2 = (rng.normal(size=3) * 1e-10 for _ in range(4))
    out, _ = smc_sample(th, w, np.zeros(3), SMCState(I1, I2, np.zeros(3), True), 0.0, g)
    x = np.concatenate([I1, I2])
    u = np.concatenate([th, w])
    assert_allclose(out["Tc_unsat"], lin.C @ x + lin.D @ u, rtol=1e-9)


def test_wrap_angle():
    assert_allclose(wrap_angle([np.pi + 0.1, -np.pi - 0.1, 0.2]), [-np.pi + 0.1, np.pi - 0.1, 0.2])


# --------------------------------------------------------------------------- discrete component
def test_component_updates_once_per_sample_and_holds():
    c = SlidingModeController(sample_time=1e-3)
    c.initialize(0.0)
    c.set("euler", [1e-6, 0.0, 0.0])
    h = 2.5e-4
    seen = []
    for k in range(8):
        if k == 2:
            c.set("euler", [2e-6, 0.0, 0.0])  # changes between samples are not seen until the next one
        c.step(k * h, h)
        seen.append(c["s_w"][0])
    assert seen[0] == seen[1] == seen[2] == seen[3]
    assert seen[4] == seen[5] == seen[6] == seen[7] != seen[0]
    # stepping at h > sample_time: one update per step
    c2 = SlidingModeController(sample_time=1e-3)
    c2.initialize(0.0)
    c2.set("euler", [1e-6, 0.0, 0.0])
    vals = []
    for k in range(3):
        c2.step(k * 5e-3, 5e-3)
        vals.append(c2["s_w"][0])
    assert len(set(vals)) == 3


def test_component_output_equals_pure_function_and_state_roundtrip():
    c = SlidingModeController()
    c.initialize(0.0)
    st = SMCState.zero()
    g = c.gains()
    rng = np.random.default_rng(5)
    snap = None
    for k in range(20):
        e, w = rng.normal(size=3) * 1e-4, rng.normal(size=3) * 1e-5
        c.set("euler", e)
        c.set("w", w)
        c.step(k * 1e-3, 1e-3)
        out, st = smc_sample(e, w, np.zeros(3), st, 1e-3, g)
        assert np.array_equal(c["Tc"], out["Tc"])
        if k == 10:
            snap = c.get_state()
            ref = c["Tc"]
    c.set_state(snap)
    assert np.array_equal(c["Tc"], ref)


def test_default_inertia_is_the_effective_inertia_of_eq_24():
    cd = coupling_data()
    assert_allclose(np.reshape(SlidingModeController()["J"], (3, 3)), cd.J_eff, rtol=1e-12)


def test_catalog_registers_both_controllers():
    assert registry.component_class("SlidingModeController") is SlidingModeController
    assert registry.component_class("Controller") is SlidingModeController  # the older name, an alias
    assert registry.component_class("PDController") is PDController
    assert PDController.model_name == "PDController"


# --------------------------------------------------------------------------- comparison controller
@pytest.fixture(scope="module")
def plant():
    cd = coupling_data()
    return linearized_plant(cd.J, cd.delta, cd.omega)


def test_pd_margins_on_the_rigid_flexible_plant(plant):
    """The default PD (LQR at 1 rad/s) keeps > 30 dB / > 40 deg with a half-sample delay.

    Measured: 65 / 46 / 40 dB and 72 / 53 / 44 deg (roll, pitch, yaw) on the plant with recoil;
    the hub-pinned plant gave 65 / 50 / 47 dB (docs/attitude.md)."""
    C = pid_continuous(PDController().gains())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for axis in range(3):
            m = loop_margins(plant, C, axis, delay=0.5e-3)
            assert m["closed_loop_stable"]
            assert m["gain_margin_dB"] > 30.0
            assert m["phase_margin_deg"] > 40.0
            assert 0.3 < m["w_gain_crossover"] < 3.0


def test_integral_lqr_design_is_unstable_at_1_rad_s_on_the_flexible_plant(plant):
    """Why the comparison default is a PD: the PID that works on the rigid body does not here."""
    cd = coupling_data()
    bad = pid_continuous(design_pid_lqr(cd.J, 1.0, integral=True))
    ok = pid_continuous(design_pid_lqr(cd.J, 0.3, integral=True))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert not loop_margins(plant, bad, 0)["closed_loop_stable"]
        assert loop_margins(plant, ok, 0)["closed_loop_stable"]


def test_linearised_smc_is_stable_with_margins(plant):
    C = smc_linear(_gains())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for axis in range(3):
            m = loop_margins(plant, C, axis, delay=0.5e-3)
            # requirement: 10 dB / 60 deg (13.5 dB, 81-89 deg with the recoil plant; 15.6 dB without)
            assert m["gain_margin_dB"] > 10.0 and m["phase_margin_deg"] > 60.0
            # undamped antenna modes stay at |Re| ~ 1e-6 1/s (the accuracy of the eigenvalues here)
            assert m["max_real_pole"] < 1e-5


def test_pd_component_saturates_and_does_not_wind_up():
    c = PDController(Ki=[1.0, 1.0, 1.0])
    c.initialize(0.0)
    c.set("euler", [0.1, -0.1, 0.0])
    for k in range(100):
        c.step(k * 1e-3, 1e-3)
    assert_allclose(c["Tc"][:2], [-0.03, 0.03])
    assert np.all(c.state["integ"] == 0.0)  # frozen while saturated


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("name, value", [
    ("rho1", -3.0), ("rho1", 0.0), ("K1", [10.0, -10.0, 10.0]), ("rho2", -1.0),
    ("K2", [-100.0] * 3), ("k", [300.0, 300.0, -1.0]), ("phi", 0.0), ("sample_time", 0.0),
])
def test_negative_or_zero_gains_are_rejected(name, value):
    with pytest.raises(ParameterError, match=rf"Controller\.{name} = .*expected a finite number in"):
        SlidingModeController(**{name: value})


def test_zero_torque_limit_is_rejected():
    with pytest.raises(ParameterError, match=r"Controller\.torque_limit = 0.0: expected a finite number in \(0"):
        SlidingModeController(torque_limit=0.0)
    with pytest.raises(ParameterError, match=r"PDController\.torque_limit"):
        PDController(torque_limit=0.0)
    with pytest.raises(ParameterError, match=r"PDController\.Kp"):
        PDController(Kp=[-1.0, 1.0, 1.0])


@pytest.mark.parametrize("J, why", [
    ([100, 1, 0, 0, 100, 0, 0, 0, 100], "not symmetric"),
    ([100, 0, 0, 0, -100, 0, 0, 0, 100], "not positive definite"),
])
def test_bad_controller_inertia_is_rejected(J, why):
    c = SlidingModeController()
    with pytest.raises(ParameterError, match=r"Controller\.J = .*" + why):
        c.set("J", J)


def test_controller_takes_an_effective_inertia_the_hub_could_not_have():
    """The law's J is J - delta^T delta (eq. 24), which need not satisfy a rigid body's triangle
    inequality (with recoil the default spacecraft's does not); a hub inertia must."""
    from components.attitude import Attitude

    J = [100, 0, 0, 0, 100, 0, 0, 0, 250]
    SlidingModeController().set("J", J)
    with pytest.raises(ParameterError, match=r"hub_inertia = .*triangle inequality"):
        Attitude().set("hub_inertia", J)
    je = coupling_data().J_eff
    lam = np.linalg.eigvalsh(je)
    assert lam[0] + lam[1] < lam[2]  # the default effective inertia is such a matrix
    assert_allclose(SlidingModeController()["J"], je.ravel(), rtol=1e-12)


def test_unknown_switching_is_rejected():
    with pytest.raises(ParameterError, match=r"Controller\.switching.*'sign', 'sat'"):
        SlidingModeController(switching="tanh")


def test_anti_windup_freezes_integrals_on_saturated_axes_only():
    """Roll saturated, pitch and yaw in the linear range: only roll's integrals freeze.

    A 5 urad roll error already asks for ~3 N m (rho2 sat(s_n/phi) alone is 3 N m), far above
    0.03; pitch and yaw see only a few-nrad error and the J_xz cross-coupling (~0.3 % of the roll
    demand), so they stay below the limit. Without anti-windup every axis integrates.
    """
    import dataclasses

    plain_g = _gains()
    g = dataclasses.replace(plain_g, anti_windup=True)
    assert not plain_g.anti_windup
    st = SMCState(np.array([2e-7, 1e-8, -1e-8]), np.array([1e-7, 1e-9, -2e-9]), np.zeros(3), True)
    euler, dt = np.array([5e-6, 2e-9, -1e-9]), 1e-3
    out, new = smc_sample(euler, np.zeros(3), np.zeros(3), st, dt, g)
    plain, new_plain = smc_sample(euler, np.zeros(3), np.zeros(3), st, dt, plain_g)
    # the scenario really is "roll saturated, pitch and yaw not" (same law, the flag only gates the state)
    assert_allclose(out["Tc_unsat"], plain["Tc_unsat"], rtol=0, atol=0)
    assert abs(out["Tc_unsat"][0]) > 10 * 0.03
    assert np.all(np.abs(out["Tc_unsat"][1:]) < 0.03)
    th_e = -euler
    I1_free = st.I1 + dt * th_e
    # without anti-windup: every axis integrates (the roll integral moves by dt * theta_e)
    assert_allclose(new_plain.I1, I1_free, rtol=1e-12)
    assert new_plain.I1[0] != st.I1[0] and new_plain.I2[0] != st.I2[0]
    # with it: roll keeps the previous integrals exactly, pitch and yaw integrate as without
    assert new.I1[0] == st.I1[0] and new.I2[0] == st.I2[0]
    np.testing.assert_array_equal(new.I1[1:], new_plain.I1[1:])
    np.testing.assert_array_equal(new.I2[1:], new_plain.I2[1:])
    assert np.all(new.I1[1:] != st.I1[1:]) and np.all(new.I2[1:] != st.I2[1:])


def test_anti_windup_holds_the_integrals_through_a_long_saturation():
    """50 samples of a held 0.1 rad roll error: frozen with anti-windup, wound up without."""
    import dataclasses

    plain_g = _gains()
    g = dataclasses.replace(plain_g, anti_windup=True)
    st_aw = st_plain = SMCState.zero()
    euler, dt, n = np.array([0.1, 0.0, 0.0]), 1e-3, 50
    for _ in range(n):
        out, st_aw = smc_sample(euler, np.zeros(3), np.zeros(3), st_aw, dt, g)
        assert abs(out["Tc_unsat"][0]) > 0.03           # saturated at every sample
        _, st_plain = smc_sample(euler, np.zeros(3), np.zeros(3), st_plain, dt, plain_g)
    assert st_aw.I1[0] == 0.0 and st_aw.I2[0] == 0.0
    # the first sample has dt = 0 (not started), then n - 1 samples integrate -0.1 rad
    assert_allclose(st_plain.I1[0], -(n - 1) * dt * 0.1, rtol=1e-12)
    assert st_plain.I2[0] != 0.0


def test_pd_defaults_closed_form_equal_python_control_lqr():
    """The component's default PD gains (no python-control on an FMU host) are control.lqr's."""
    from components.controller import default_controller_inertia, design_pid_lqr, pd_lqr_closed_form

    J = np.asarray(default_controller_inertia("total"))
    for bw in (0.3, 1.0, 2.0):
        g = design_pid_lqr(J, bw, integral=False)
        kp, kd = pd_lqr_closed_form(J, bw)
        np.testing.assert_allclose(kp, g.Kp, rtol=1e-9)
        np.testing.assert_allclose(kd, g.Kd, rtol=1e-9)
