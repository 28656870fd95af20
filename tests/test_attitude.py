"""Attitude component and kinematics: closed forms, invariants, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm

from components.attitude import (Attitude, angular_acceleration, coupling_data, effective_inertia,
                                 inertia_problem, rk4_attitude_step, rk4_attitude_step_tv)
from components.errors import ParameterError
from components.kinematics import (GIMBAL_LOCK_COS, euler_rate_inverse, euler_rate_matrix,
                                   quat_derivative, quat_from_euler, quat_to_dcm, quat_to_euler, skew)

AXI = [10.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 16.0]   # A = B = 10, C = 16 kg m2


def _run(att: Attitude, t_end: float, h: float, Tc=(0.0, 0.0, 0.0)) -> None:
    att.set("Tc", list(Tc))
    n = int(round(t_end / h))
    for k in range(n):
        att.step(k * h, h)


# --------------------------------------------------------------------------- rigid limit
def test_torque_free_axisymmetric_matches_closed_form():
    """delta = 0, no load: R(t) = exp(mu t [n]x) R0 exp(-lambda t [e3]x) (to 1e-8)."""
    w0 = np.array([0.05, -0.03, 0.4])
    q0 = quat_from_euler([0.2, -0.4, 0.7])
    att = Attitude(coupling="hub_only", hub_inertia=AXI, w0=w0, q0=q0, max_substep=5e-3)
    att.initialize(0.0)
    A, C = 10.0, 16.0
    lam = (C - A) / A * w0[2]
    R0 = quat_to_dcm(q0)
    h_in = R0 @ (np.diag([A, A, C]) @ w0)
    mu = np.linalg.norm(h_in) / A
    n_in = h_in / np.linalg.norm(h_in)
    e3 = np.array([0.0, 0.0, 1.0])
    t = 0.0
    for _ in range(4):
        _run(att, 5.0, 0.05)
        t += 5.0
        # body rate: w12 rotates at -lambda... w1 + i w2 = (w1 + i w2)(0) exp(i lambda t)
        c = (w0[0] + 1j * w0[1]) * np.exp(1j * lam * t)
        assert_allclose(att["w"], [c.real, c.imag, w0[2]], atol=1e-10)
        R = expm(mu * t * skew(n_in)) @ R0 @ expm(-lam * t * skew(e3))
        assert np.abs(quat_to_dcm(att["q"]) - R).max() < 1e-8
        assert_allclose(att["H"], h_in, rtol=1e-10)


def test_constant_principal_torque_gives_closed_form_angle():
    """From rest, T about the principal z axis: yaw = T t^2 / (2 C)."""
    att = Attitude(coupling="hub_only", hub_inertia=AXI)
    att.initialize(0.0)
    T = 0.03
    _run(att, 10.0, 0.01, Tc=(0.0, 0.0, T))
    t = 10.0
    yaw = T * t * t / (2 * 16.0)
    assert abs(att["euler"][2] - yaw) < 1e-10
    assert_allclose(att["euler"][:2], 0.0, atol=1e-14)
    assert_allclose(att["w"], [0.0, 0.0, T * t / 16.0], rtol=1e-12)
    assert_allclose(att["w_dot"], [0.0, 0.0, T / 16.0], rtol=1e-12)


def test_time_dependent_rk4_gives_the_stage_times_and_agrees_with_the_held_form():
    """One RK4, two forms: a rate depending on time alone is integrated exactly up to cubics
    (Simpson per sub-step), and a rate ignoring time gives the held form's step (the
    normalisations, numpy's and the plain-float one, may differ in the last bit)."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    w = np.array([0.1, -0.2, 0.3])
    h = 0.3
    seen = []
    q1, w1 = rk4_attitude_step_tv(q, w, h, 3, lambda s, w_: seen.append(s) or (s * s, s ** 3, 1.0))
    assert_allclose(seen, [0.0, 0.05, 0.05, 0.1, 0.1, 0.15, 0.15, 0.2, 0.2, 0.25, 0.25, 0.3], rtol=0, atol=1e-15)
    assert_allclose(w1, w + [h ** 3 / 3, h ** 4 / 4, h], rtol=0, atol=1e-15)
    assert q1.shape == (4,) and abs(np.linalg.norm(q1) - 1.0) < 1e-15
    f = lambda w_: (-0.5 * w_[1], 0.5 * w_[0], -0.1 * w_[2])  # noqa: E731
    qa, wa = rk4_attitude_step(q, w, h, 4, f)
    qb, wb = rk4_attitude_step_tv(q, w, h, 4, lambda s, w_: f(w_))
    assert_allclose(qb, qa, rtol=0, atol=1e-15)
    assert_allclose(wb, wa, rtol=0, atol=1e-15)


def test_rigid_coupling_uses_fem_inertia_with_zero_delta():
    att = Attitude(coupling="rigid")
    att.initialize(0.0)
    cd = coupling_data()
    assert_allclose(att.state["J"], cd.J)
    assert np.all(att.state["delta"] == 0)
    att.set("Tc", [0.0, 0.03, 0.0])
    att.step(0.0, 1e-6)  # w_dot follows the held torque after the step (w ~ 3e-11 rad/s: no gyroscopic term)
    assert_allclose(att["w_dot"], np.linalg.solve(cd.J, [0.0, 0.03, 0.0]), rtol=1e-9)


# --------------------------------------------------------------------------- flexible coupling
@pytest.mark.parametrize("recoil", [False, True])
def test_coupling_data_from_fem_is_consistent(recoil):
    cd = coupling_data(recoil=recoil)
    assert cd.delta.shape == (3, 3) and cd.omega.shape == (3,)
    assert inertia_problem(cd.J) is None                       # a rigid body's inertia
    je = cd.J_eff
    # an effective inertia: positive definite and below J (the antenna's modal mass moves with
    # the hub only in part); it need not satisfy a rigid body's triangle inequality
    assert inertia_problem(je, rigid=False) is None
    assert np.linalg.eigvalsh(cd.J - je).min() >= -1e-12 * np.abs(cd.J).max()
    if not recoil:  # the clamped modes: the paper's Table 2, 0.0956, 0.1450, 0.2656 Hz, within 2 %
        assert_allclose(cd.omega / (2 * np.pi), [0.0956, 0.1450, 0.2656], rtol=0.02)
    else:           # recoil modes are stiffer, mode by mode (a lighter effective modal mass)
        assert np.all(cd.omega > coupling_data(recoil=False).omega)


def test_effective_inertia_form_equals_hybrid_equations():
    """w' of eq. (24) solves the coupled eq. (22)-(23) (synthetic valid delta)."""
    rng = np.random.default_rng(1)
    J = np.diag([300.0, 400.0, 500.0]) + 5.0 * (lambda a: a + a.T)(rng.normal(size=(3, 3)))
    delta = 4.0 * rng.normal(size=(3, 3))
    je = effective_inertia(J, delta)
    omega = np.array([0.6, 0.9, 1.7])
    w, eta, eta_dot, Tc, F = (rng.normal(size=3) * s for s in (1e-2, 1e-3, 1e-3, 1e-2, 1e-3))
    D = -delta.T @ (F - omega**2 * eta)
    wd = angular_acceleration(w, Tc, D, eta_dot, J, delta, np.linalg.inv(je))
    edd = F - omega**2 * eta - delta @ wd
    h = J @ w + delta.T @ eta_dot
    assert_allclose(J @ wd + delta.T @ edd + np.cross(w, h), Tc, atol=1e-15)


def test_effective_inertia_rejects_inconsistent_delta():
    with pytest.raises(ParameterError, match="effective inertia.*not positive definite"):
        effective_inertia(np.eye(3), 2.0 * np.eye(3))


def test_w_dot_follows_the_inputs_held_over_the_step():
    """Outputs change only in step (no direct feedthrough, as the FMU declares)."""
    att = Attitude(coupling="hub_only", hub_inertia=AXI, w0=[0.0, 0.1, 0.2])
    att.initialize(0.0)
    w_dot0 = att.get("w_dot")
    att.set("D", [0.1, 0.0, 0.0])
    assert_allclose(att["w_dot"], w_dot0, rtol=0, atol=0)  # setting an input changes no output
    att.step(0.0, 0.01)
    w = att["w"]
    expected = np.linalg.solve(np.diag([10.0, 10.0, 16.0]),
                               np.array([0.1, 0, 0]) - np.cross(w, np.diag([10.0, 10.0, 16.0]) @ w))
    assert_allclose(att["w_dot"], expected, rtol=1e-14)


def test_momentum_output_includes_antenna_rates():
    att = Attitude()
    att.initialize(0.0)
    att.set("eta_dot", [1e-3, -2e-3, 5e-4])
    att.step(0.0, 1e-9)  # at rest, no torque: w stays 0 to round-off
    cd = coupling_data()
    assert_allclose(att["H"], cd.delta.T @ np.array([1e-3, -2e-3, 5e-4]), rtol=1e-6)


def test_quaternion_stays_normalised_and_sun_rotates():
    att = Attitude(coupling="hub_only", hub_inertia=AXI, w0=[0.3, -0.2, 0.5])
    att.initialize(0.0)
    _run(att, 20.0, 0.1)
    assert abs(np.linalg.norm(att["q"]) - 1.0) < 1e-14
    R = quat_to_dcm(att["q"])
    s = np.asarray(att["sun_inertial"]) / np.linalg.norm(att["sun_inertial"])
    assert_allclose(att["sun_dir"], R.T @ s, atol=1e-15)


def test_state_roundtrip_reproduces_the_run():
    att = Attitude(coupling="hub_only", hub_inertia=AXI, w0=[0.3, -0.2, 0.5])
    att.initialize(0.0)
    _run(att, 1.0, 0.1)
    snap = att.get_state()
    _run(att, 1.0, 0.1)
    q1 = att["q"]
    att.set_state(snap)
    _run(att, 1.0, 0.1)
    assert np.array_equal(att["q"], q1)


# --------------------------------------------------------------------------- kinematics
def test_euler_kinematics_agree_with_quaternion_away_from_singularity():
    """Integrate theta' = R(theta) w and q' = q (x) w / 2 side by side: 1e-10."""
    from scipy.integrate import solve_ivp

    def w_of_t(t):
        return np.array([0.2 * np.sin(0.7 * t), 0.15 * np.cos(0.3 * t), -0.1 + 0.05 * t])

    e0 = np.array([0.3, -0.5, 1.0])

    def rhs(t, y):
        w = w_of_t(t)
        return np.concatenate([euler_rate_matrix(y[:3]) @ w, quat_derivative(y[3:], w)])

    sol = solve_ivp(rhs, (0, 6), np.concatenate([e0, quat_from_euler(e0)]), method="DOP853",
                    rtol=1e-13, atol=1e-14, dense_output=True)
    for t in np.linspace(0, 6, 25):
        y = sol.sol(t)
        pitch = y[1]
        assert abs(np.cos(pitch)) > 0.3  # away from the singularity
        e_q, lock = quat_to_euler(y[3:])
        assert not lock
        d = np.angle(np.exp(1j * (e_q - y[:3])))
        assert np.abs(d).max() < 1e-10


def test_euler_rate_inverse_is_inverse_and_finite_at_lock():
    e = np.array([0.4, 0.3, -1.2])
    assert_allclose(euler_rate_matrix(e) @ euler_rate_inverse(e), np.eye(3), atol=1e-14)
    E = euler_rate_inverse([0.4, np.pi / 2, 0.0])
    assert np.all(np.isfinite(E))
    with pytest.raises(ValueError, match="singular at pitch"):
        euler_rate_matrix([0.4, np.pi / 2, 0.0])


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_singular_pitch_is_reported_not_nan(sign):
    q = quat_from_euler([0.3, sign * np.pi / 2, 1.1])
    e, lock = quat_to_euler(q)
    assert lock
    assert np.all(np.isfinite(e))
    assert e[0] == 0.0 and e[1] == sign * np.pi / 2
    assert np.abs(quat_to_dcm(quat_from_euler(e)) - quat_to_dcm(q)).max() < 1e-12
    att = Attitude(coupling="hub_only", hub_inertia=AXI, q0=q)
    att.initialize(0.0)
    assert att["gimbal_lock"] is True or att["gimbal_lock"] == True  # noqa: E712
    assert np.all(np.isfinite(att["euler"]))
    # just off the singularity: reported unlocked, still finite
    q2 = quat_from_euler([0.3, sign * (np.pi / 2 - 1e-3), 1.1])
    e2, lock2 = quat_to_euler(q2)
    assert not lock2 and abs(np.cos(e2[1])) > GIMBAL_LOCK_COS
    assert_allclose(e2, [0.3, sign * (np.pi / 2 - 1e-3), 1.1], atol=1e-9)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("J, why", [
    ([1, 0, 0, 0, -1, 0, 0, 0, 1], "not positive definite"),
    ([0, 0, 0, 0, 1, 0, 0, 0, 1], "not positive definite"),
    ([1, 0.2, 0, 0, 1, 0, 0, 0, 1], "not symmetric"),
    ([1, 0, 0, 0, 1, 0, 0, 0, 2.5], "triangle inequality"),
    ([1, 0, 0, 0, 1, 0, 0, 0, float("nan")], "not all finite"),
])
def test_bad_hub_inertia_is_rejected_naming_the_parameter(J, why):
    with pytest.raises(ParameterError, match=r"Attitude\.hub_inertia.*" + why):
        Attitude(hub_inertia=J)
    att = Attitude(coupling="hub_only")
    with pytest.raises(ParameterError, match=r"hub_inertia.*" + why):
        att.set("hub_inertia", J)


def test_bad_attitude_parameters_are_rejected():
    with pytest.raises(ParameterError, match=r"Attitude\.hub_mass"):
        Attitude(hub_mass=0.0)
    with pytest.raises(ParameterError, match=r"Attitude\.q0.*non-zero"):
        Attitude(q0=[0, 0, 0, 0])
    with pytest.raises(ParameterError, match=r"Attitude\.coupling.*one of"):
        Attitude(coupling="floppy")
    with pytest.raises(ParameterError, match=r"Attitude\.boom_length"):
        Attitude(boom_length=-1.0)
