"""Reaction wheels and the attitude's new inputs (external torque, wheel momentum).

* limits: a command beyond the torque limit is scaled to it (direction kept) and reported; a wheel at
  its capacity stops taking momentum and reports it;
* friction: the viscous spin-down is the exponential ``h0 exp(-c_v t / I_w)``, the Coulomb one the
  line ``h0 - c_c t`` that stops at zero;
* conservation: the total angular momentum, body + flexible modes + wheels, is conserved with no
  external torque, in the co-simulation (in-process master, Gauss-Seidel, wheels before the attitude)
  and in a monolithic integration of the flexible equations written here (solve_ivp);
* the paper's run is unchanged: with the new inputs at their default 0 the attitude component
  takes exactly the paper's path (bit for bit against the pure functions).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from components.attitude import Attitude, angular_acceleration, coupling_data, effective_inertia, rk4_attitude_step
from components.attitude_ext import angular_acceleration_ext
from components.errors import ParameterError
from components.kinematics import quat_derivative, quat_to_dcm
from components.wheels import Wheels, wheel_axes
from cosim.system.system import System


@pytest.mark.parametrize("n", [3, 4])
def test_torque_beyond_the_limit_is_clipped_keeping_its_direction_and_reported(n):
    w = Wheels(n_wheels=n, torque_max=0.03)
    w.initialize(0.0)
    cmd = np.array([0.2, -0.1, 0.05])
    w.set("T_cmd", cmd)
    w.step(0.0, 1.0)
    A = wheel_axes(n)
    tau = -np.linalg.pinv(A) @ cmd
    scale = 0.03 / np.max(np.abs(tau))
    assert w["torque_saturated"] and w["torque_scale"] == pytest.approx(scale, rel=1e-14)
    assert np.allclose(w["T_body"], scale * cmd, rtol=1e-12, atol=0)
    assert np.max(np.abs(w["h"])) == pytest.approx(0.03, rel=1e-12)  # one second at the limit
    # within the limit: the command passes unchanged and nothing is reported
    w.set("T_cmd", 0.5 * scale * cmd)
    w.step(1.0, 1.0)
    assert not w["torque_saturated"] and w["torque_scale"] == 1.0
    assert np.allclose(w["T_body"], 0.5 * scale * cmd, rtol=1e-12, atol=1e-18)
    assert np.allclose(w["h_w"], A @ w["h"], rtol=0, atol=1e-15)
    assert np.array_equal(w["h_w_dot"], -w["T_body"])


def test_a_wheel_at_capacity_stops_taking_momentum_and_reports_it():
    w = Wheels(h_max=0.05, torque_max=0.03)
    w.set("T_cmd", [-0.02, 0.0, 0.0])  # spins wheel 1 up at +0.02 N m s/s
    w.initialize(0.0)
    for k in range(2):
        w.step(float(k), 1.0)
    assert not w["momentum_saturated"] and w["h"][0] == pytest.approx(0.04)
    w.step(2.0, 1.0)  # would reach 0.06
    assert w["momentum_saturated"] and w["h"][0] == 0.05
    assert w["T_body"][0] == pytest.approx(-0.01, rel=1e-12)  # only what it could take
    w.step(3.0, 1.0)
    assert w["momentum_saturated"] and w["T_body"][0] == 0.0 and w["h"][0] == 0.05
    w.set("T_cmd", [0.02, 0.0, 0.0])  # the other way: it unloads
    w.step(4.0, 1.0)
    assert not w["momentum_saturated"] and w["h"][0] == pytest.approx(0.03)


def test_viscous_and_coulomb_spin_down_follow_their_closed_forms():
    I, cv = 0.02, 1e-4
    w = Wheels(viscous=cv, wheel_inertia=I, h0=[1.0, -0.5, 0.0], max_substep=0.05)
    w.initialize(0.0)
    for k in range(100):
        w.step(k * 0.37, 0.37)
    t = 100 * 0.37
    assert w["h"][0] == pytest.approx(math.exp(-cv / I * t), rel=1e-12)
    assert w["h"][1] == pytest.approx(-0.5 * math.exp(-cv / I * t), rel=1e-12)
    cc = 0.01
    w = Wheels(coulomb=cc, h0=[0.3, -0.2, 0.0], max_substep=0.1)
    w.initialize(0.0)
    w.step(0.0, 10.0)
    assert w["h"][0] == pytest.approx(0.3 - cc * 10.0, abs=1e-14) and w["h"][1] == pytest.approx(-0.1, abs=1e-14)
    w.step(10.0, 30.0)
    assert w["h"][0] == 0.0 and w["h"][1] == 0.0 and w["h"][2] == 0.0  # stopped, and stiction holds them
    w.set("T_cmd", [-0.005, 0.0, 0.0])  # below the Coulomb torque: still at rest
    w.step(40.0, 1.0)
    assert w["h"][0] == 0.0


def test_bad_wheel_limits_get_one_line_errors():
    for kw, needle in (({"torque_max": 0.0}, "Wheels.torque_max"), ({"h_max": -1.0}, "Wheels.h_max"),
                       ({"n_wheels": 5}, "Wheels.n_wheels"), ({"wheel_inertia": 0.0}, "Wheels.wheel_inertia")):
        with pytest.raises(ParameterError) as exc:
            Wheels(**kw)
        assert needle in str(exc.value) and "\n" not in str(exc.value)


# --------------------------------------------------------------------------- conservation
def _coupled_run(algorithm: str, n_wheels: int, h: float = 0.05, stop: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    s = System(stop_time=stop, macro_step=h, algorithm=algorithm,
               order=["wheels", "attitude"] if algorithm == "gauss-seidel" else None)
    s.add("wheels", model="Wheels", parameters={"n_wheels": n_wheels, "T_cmd": [0.02, -0.01, 0.015],
                                                "h0": [0.3, -0.1, 0.2] + [0.1] * (n_wheels - 3)})
    s.add("attitude", model="Attitude", parameters={"coupling": "rigid", "w0": [1e-3, -2e-3, 1.5e-3],
                                                    "max_substep": 0.01})
    for a, b in (("wheels.T_body", "attitude.Tc"), ("wheels.h_w", "attitude.h_w"),
                 ("wheels.h_w_dot", "attitude.h_w_dot")):
        s.connect(a, b)
    with s.build("inprocess") as ex:
        r = ex.run()
    col = lambda name, n: np.column_stack([r.column(f"{name}[{i}]") for i in range(1, n + 1)])  # noqa: E731
    q, w, hw = col("attitude.q", 4), col("attitude.w", 3), col("wheels.h_w", 3)
    J = coupling_data(coupling="rigid").J
    # the true total: the body's momentum from the attitude, the wheels' from the wheels
    H = np.array([quat_to_dcm(q[k]) @ (J @ w[k] + hw[k]) for k in range(len(q))])
    return H, hw, col("attitude.H", 3)


@pytest.mark.parametrize("n_wheels", [3, 4])
def test_total_momentum_body_plus_wheels_is_conserved_in_the_cosimulation(n_wheels):
    H, hw, H_att = _coupled_run("gauss-seidel", n_wheels)
    exchanged = np.max(np.linalg.norm(hw - hw[0], axis=1))
    assert exchanged > 0.3 and exchanged > 0.1 * np.linalg.norm(H[0])  # a real exchange, not a rounding
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-10
    assert np.allclose(H_att, H, rtol=0, atol=1e-13 * np.linalg.norm(H[0]))  # the attitude's H output is it


def test_total_momentum_body_flexible_wheels_is_conserved_in_a_monolithic_integration():
    """The attitude equation with wheels (attitude_ext), eq. (23) for the modes, wheels h' = tau."""
    cd = coupling_data()
    J, delta, lam = cd.J, cd.delta, cd.omega ** 2
    Jinv = np.linalg.inv(effective_inertia(J, delta))
    A = wheel_axes(4)
    tau = np.array([0.01, -0.02, 0.015, 0.005])  # motor torques on the wheels
    F = np.array([1e-3, -2e-3, 5e-4])             # a constant internal modal load (Phi^T P)
    nm = lam.size

    def rhs(t, y):
        q, w, eta, eta_d, h = y[:4], y[4:7], y[7:7 + nm], y[7 + nm:7 + 2 * nm], y[7 + 2 * nm:]
        D = -delta.T @ (F - lam * eta)
        wd = angular_acceleration_ext(w, -A @ tau + D, eta_d, A @ h, J, delta, Jinv)
        etadd = F - lam * eta - delta @ wd
        return np.concatenate([quat_derivative(q, w), wd, eta_d, etadd, tau])

    y0 = np.concatenate([[1.0, 0, 0, 0], [0.01, -0.02, 0.015], np.zeros(2 * nm), [0.3, -0.1, 0.2, 0.1]])
    sol = solve_ivp(rhs, (0.0, 60.0), y0, method="DOP853", rtol=1e-13, atol=1e-15, dense_output=False,
                    t_eval=np.linspace(0.0, 60.0, 61))

    def total(y):
        q, w, eta_d, h = y[:4], y[4:7], y[7 + nm:7 + 2 * nm], y[7 + 2 * nm:]
        return quat_to_dcm(q) @ (J @ w + delta.T @ eta_d + A @ h)

    Hs = np.array([total(sol.y[:, k]) for k in range(sol.y.shape[1])])
    assert np.max(np.linalg.norm(Hs - Hs[0], axis=1)) / np.linalg.norm(Hs[0]) < 1e-10
    assert np.linalg.norm(A @ (sol.y[7 + 2 * nm:, -1] - y0[7 + 2 * nm:])) > 1.0  # wheels exchanged > 1 N m s


def test_with_the_new_inputs_at_zero_the_attitude_takes_the_papers_path_bit_for_bit():
    a = Attitude(coupling="rigid", w0=[0.01, -0.02, 0.015])
    a.set("Tc", [1e-3, 2e-3, -1e-3])
    a.initialize(0.0)
    st = a.state
    q, w = st["q"].copy(), st["w"].copy()
    for k in range(20):
        a.step(k * 0.05, 0.05)
        q, w = rk4_attitude_step(q, w, 0.05, 5, lambda w_: angular_acceleration(
            w_, np.array([1e-3, 2e-3, -1e-3]), np.zeros(3), np.zeros(3), st["J"], st["delta"], st["J_eff_inv"]))
    assert np.array_equal(a.state["q"], q) and np.array_equal(a.state["w"], w)


def test_gravity_gradient_input_adds_to_the_control_torque():
    # a constant T_ext about a principal axis from rest: theta = T t^2 / (2 J_ii), as a control torque would give
    a, b = Attitude(coupling="hub_only"), Attitude(coupling="hub_only")
    a.set("T_ext", [0.0, 0.0, 1e-3])
    b.set("Tc", [0.0, 0.0, 1e-3])
    a.initialize(0.0)
    b.initialize(0.0)
    for k in range(10):
        a.step(k * 0.1, 0.1)
        b.step(k * 0.1, 0.1)
    assert np.allclose(a["q"], b["q"], rtol=0, atol=1e-15) and np.allclose(a["w"], b["w"], rtol=0, atol=1e-17)
    assert np.allclose(a["w_dot"], b["w_dot"], rtol=1e-14, atol=0)
