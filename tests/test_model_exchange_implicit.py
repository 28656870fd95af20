"""Model-exchange members under the implicit algorithm (rollback by FMU state get/set).

A re-stepped macro step must repeat its first attempt exactly: the member's state is the
FMU's serialised state plus its integrator's (time, next time event, event counters), and
the solver is restarted after a saved state whether or not it is restored. Checked on the
slave (save, step, restore, step again: the outputs bit for bit, for every solver), in an
implicit run whose second iteration of every window returns exactly its first (residual 0),
and in a loop with a co-simulation FMU against the monolithic solution (the converged
implicit scheme with held inputs is first order in the macro step). The FMUs are compiled
here from C (tests/data/cfmu_me/me.c, the linear model, and tests/data/cfmu/lag.c).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from cosim import System
from cosim.algorithms import Implicit
from cosim.slaves.me import FMU2MESlave
from tests.test_model_exchange import METHODS, _compile

B, D, K = 0.5, 0.5, 2.0  # me: x' = -x + B u, y = x + D u; lag: z' = K (u - z)


@pytest.fixture(scope="module")
def linear(tmp_path_factory) -> Path:
    return _compile(tmp_path_factory.mktemp("cfmu_me_lin"), 2, "linear")


@pytest.fixture(scope="module")
def ball(tmp_path_factory) -> Path:
    return _compile(tmp_path_factory.mktemp("cfmu_me_ball"), 1, "ball")


@pytest.mark.parametrize("method", METHODS + ["RK45", "LSODA"])
def test_a_restored_member_repeats_its_step_bit_for_bit(ball, method):
    """Through a bounce (a state event inside the repeated step) and with the solver continued before."""
    s = FMU2MESlave("m", ball, {"method": method, "rtol": 1e-8})
    s.setup(0.0, 2.0)
    s.enter_initialization()
    s.exit_initialization()
    read = s.reader(["h", "v", "bounces", "t_bounce"])
    h, t = 0.05, 0.0
    for _ in range(8):  # the solver is continued over these steps
        s.do_step(t, h)
        t += h
    try:
        for _ in range(4):  # 0.4 s to 0.6 s: the first bounce at 0.4515 s
            snap = s.get_state()
            s.do_step(t, h)
            first = read().copy()
            s.set_state(snap)
            s.do_step(t, h)
            np.testing.assert_array_equal(read(), first)
            t += h
        assert read()[2] == 1.0
    finally:
        s.terminate()


def _loop(linear: Path, c_fmu: Path, h: float, algorithm, method: str = METHODS[0]):
    s = System(stop_time=1.0, macro_step=h, isolate=False)
    s.add("me", fmu=linear, parameters={"a11": -1.0, "a22": -1.0, "b": B, "d": D, "x1_0": 1.0},
          solver={"method": method, "rtol": 1e-10, "atol": 1e-12})
    s.add("lag", fmu=c_fmu, parameters={"k": K})
    s.connect("me.y", "lag.u")
    s.connect("lag.y", "me.u")
    s.algorithm = algorithm
    with s.build("fmu") as ex:
        return ex.run()


def _exact(t: np.ndarray) -> np.ndarray:
    """Monolithic: x' = -x + B z, z' = K (x + (D - 1) z), x(0) = 1, z(0) = 0; z at each t."""
    a = np.array([[-1.0, B], [K, K * (D - 1.0)]])
    return np.array([(expm(a * s) @ np.array([1.0, 0.0]))[1] for s in t])


def test_implicit_loop_of_a_model_exchange_and_a_cosimulation_fmu_converges_at_order_one(linear, c_fmu):
    errors = []
    for h in (0.02, 0.01, 0.005):
        r = _loop(linear, c_fmu, h, Implicit(coupling_tolerance=1e-12))
        assert r.stats["not_converged"] == 0 and r.stats["max_iterations_in_a_step"] > 2  # a real loop
        errors.append(float(np.max(np.abs(r.column("lag.y") - _exact(r.time)))))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(0.9 < o < 1.1 for o in orders), (errors, orders)


@pytest.mark.parametrize("method", METHODS)
def test_every_implicit_window_converges_in_two_iterations_when_nothing_feeds_back(linear, c_fmu, method):
    """me -> lag only, no acceleration: iteration 2 steps me again from its restored state with the
    same (no) inputs; its output must equal iteration 1's exactly for the residual to be 0 (the
    tolerance 1e-16 is below one rounding of the output)."""
    s = System(stop_time=1.0, macro_step=0.05, isolate=False)
    s.add("me", fmu=linear, parameters={"a11": -1.0, "a22": -1.0, "b": B, "d": D, "x1_0": 1.0},
          solver={"method": method, "rtol": 1e-10, "atol": 1e-12})
    s.add("lag", fmu=c_fmu, parameters={"k": K})
    s.connect("me.y", "lag.u")
    s.algorithm = Implicit(coupling_tolerance=1e-16, acceleration="none", initial_guess="hold")
    with s.build("fmu") as ex:
        r = ex.run()
    st = r.stats
    assert st["not_converged"] == 0 and st["macro_steps"] == 20
    assert st["iterations"] == 2 * st["macro_steps"] and st["max_iterations_in_a_step"] == 2
    np.testing.assert_allclose(r.column("me.y"), np.exp(-r.time), rtol=0, atol=1e-8)
