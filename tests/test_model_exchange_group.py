"""Groups of directly connected model-exchange FMUs integrated as one system (cosim.slaves.me_group).

Two linear model-exchange FMUs (tests/data/cfmu_me/me.c, compiled here) connected both ways:
a: x' = A_a x + (b_a u_a, 0), y_a = x1; b likewise; u_a = y_b, u_b = y_a. Monolithically a
4-state linear system, solved by the matrix exponential (an independent solution). As one
group member the result equals it to the solver's tolerance at any macro step; as separate
members (Jacobi, inputs held over the step) the error is first order in the macro step.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from cosim import System
from cosim.errors import ConfigurationError
from cosim.slaves.me import FMU2MESlave
from cosim.slaves.me_group import MEGroupSlave
from tests.test_model_exchange import METHODS, _compile

PA = {"a11": -1.0, "a12": 2.0, "a21": -2.0, "a22": -0.5, "b": 1.5, "x1_0": 1.0, "x2_0": 0.0}
PB = {"a11": -0.5, "a12": 1.0, "a21": -3.0, "a22": -1.0, "b": -2.0, "x1_0": 0.0, "x2_0": 0.5}


def _monolithic(t: np.ndarray) -> np.ndarray:
    """[x1_a, x2_a, x1_b, x2_b] at each t."""
    m = np.zeros((4, 4))
    for off, p, other in ((0, PA, 2), (2, PB, 0)):
        m[off:off + 2, off:off + 2] = [[p["a11"], p["a12"]], [p["a21"], p["a22"]]]
        m[off, other] += p["b"]  # u = the other's y = its x1
    x0 = np.array([PA["x1_0"], PA["x2_0"], PB["x1_0"], PB["x2_0"]])
    return np.array([expm(m * s) @ x0 for s in t])


@pytest.fixture(scope="module")
def linear(tmp_path_factory) -> Path:
    return _compile(tmp_path_factory.mktemp("cfmu_me_grp"), 2, "linear")


def _group(linear: Path, method: str) -> MEGroupSlave:
    return MEGroupSlave("g", {"a": FMU2MESlave("a", linear), "b": FMU2MESlave("b", linear)},
                        [("a.y", "b.u"), ("b.y", "a.u")], {"method": method, "rtol": 1e-10, "atol": 1e-12})


@pytest.mark.parametrize("method", METHODS)
def test_a_group_equals_the_monolithic_model_to_the_solver_tolerance(linear, method):
    s = System(stop_time=2.0, macro_step=0.2, isolate=False)
    s.add("g", component=_group(linear, method),
          parameters={**{f"a.{k}": v for k, v in PA.items()}, **{f"b.{k}": v for k, v in PB.items()}})
    with s.build("fmu") as ex:
        r = ex.run()
    exact = _monolithic(r.time)
    got = np.column_stack([r.column(c) for c in ("g.a.y", "g.b.y")])
    np.testing.assert_allclose(got, exact[:, [0, 2]], rtol=0, atol=1e-8)


def test_separate_members_are_only_first_order_where_the_group_is_exact(linear):
    errors = []
    for h in (0.02, 0.01, 0.005):
        s = System(stop_time=2.0, macro_step=h, isolate=False, algorithm="jacobi",
                   allow_algebraic_loops=True)  # declared y(u) feedthrough; d = 0 here
        for name, p in (("a", PA), ("b", PB)):
            s.add(name, fmu=linear, parameters=p, solver={"method": METHODS[0], "rtol": 1e-10, "atol": 1e-12})
        s.connect("a.y", "b.u")
        s.connect("b.y", "a.u")
        with s.build("fmu") as ex:
            r = ex.run()
        errors.append(float(np.max(np.abs(r.column("a.y") - _monolithic(r.time)[:, 0]))))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(0.9 < o < 1.1 for o in orders), (errors, orders)
    assert errors[-1] > 1e-4  # five orders above the group's error at a 40 times larger step


def test_a_group_state_round_trip_repeats_the_run_bit_for_bit(linear):
    s = System(stop_time=1.0, macro_step=0.1, isolate=False)
    s.add("g", component=_group(linear, "BDF"), parameters={f"a.{k}": v for k, v in PA.items()})
    with s.build("fmu") as ex:
        ex.start()
        ex.run(until_step=4)
        snap = ex.save_state()
        first = ex.run().values
        ex.restore_state(snap)
        again = ex.run().values
    np.testing.assert_array_equal(first[-1], again[-1])


def test_the_group_ports_hide_the_inputs_fed_inside(linear):
    g = _group(linear, "BDF")
    assert "a.y" in g.ports and "b.y" in g.ports and "a.u" not in g.ports and "b.u" not in g.ports
    assert g.nx == 4 and g.nz == 0


@pytest.mark.parametrize("connections, message", [
    ([("a.y", "c.u")], r"g: inner connection a\.y -> c\.u: 'c\.u' is not an input of a member \(a, b\)"),
    ([("a.u", "b.u")], r"g: inner connection a\.u -> b\.u: 'a\.u' is not an output"),
])
def test_a_bad_inner_connection_is_one_line(linear, connections, message):
    with pytest.raises(ConfigurationError, match=message) as e:
        MEGroupSlave("g", {"a": FMU2MESlave("a", linear), "b": FMU2MESlave("b", linear)}, connections)
    assert "\n" not in str(e.value)
