"""Jacobi with direct-feedthrough members: values move in the connection graph's order, so a chain
lag -> t1 -> t2 of members whose output depends directly on their input (``y = k u``, FMI
``dependencies``) passes the lag's value of ``t_{n+1}`` to t2 at ``t_{n+1}``, whatever the order the
members are declared in; the declaration order given explicitly lags t2 one macro step. Verification
against values computed here from the lag's own column (``k = 2`` twice: exact in floating point)
and against Gauss-Seidel, which takes each input just before its slave steps."""

from __future__ import annotations

import numpy as np

from cosim.system.system import System


def _chain(c_fmu, types_fmu, algorithm: str, order: list[str] | None = None, feedback: bool = False):
    s = System(stop_time=0.5, macro_step=0.1, algorithm=algorithm, order=order)
    s.add("t2", fmu=types_fmu)  # declared before its source t1, which is declared before its source
    s.add("t1", fmu=types_fmu)
    s.add("lag", fmu=c_fmu, parameters={"y0": 0.1, "k": 2.0} if feedback else {"u": 1.0, "y0": 0.0, "k": 2.0})
    s.connect("lag.y", "t1.u")
    s.connect("t1.y", "t2.u")
    if feedback:  # a cycle, not an algebraic loop: the lag's output is its state
        s.connect("t2.y", "lag.u")
    with s.build("fmu") as ex:
        return ex.run()


def test_jacobi_passes_a_feedthrough_chain_along_in_one_communication_point(c_fmu, types_fmu):
    r = _chain(c_fmu, types_fmu, "jacobi")
    lag = r.column("lag.y")
    assert len(lag) == 6 and np.all(np.diff(lag) > 0)  # the lag rises from 0 towards 1: no constant
    np.testing.assert_array_equal(r.column("t1.y"), 2.0 * lag)
    np.testing.assert_array_equal(r.column("t2.y"), 4.0 * lag)
    gs = _chain(c_fmu, types_fmu, "gauss-seidel")
    assert gs.columns == r.columns
    np.testing.assert_array_equal(gs.values, r.values)


def test_jacobi_in_declaration_order_lags_the_chain_one_step(c_fmu, types_fmu):
    """The order decides the moves where sources have direct feedthrough: t2 moved first reads t1's
    output before t1's input moved, i.e. the lag's value of the step before."""
    r = _chain(c_fmu, types_fmu, "jacobi", order=["t2", "t1", "lag"])
    lag = r.column("lag.y")
    np.testing.assert_array_equal(r.column("t1.y"), 2.0 * lag)
    np.testing.assert_array_equal(r.column("t2.y")[1:], 4.0 * lag[:-1])


def test_jacobi_orders_by_the_feedthrough_links_inside_a_cycle(c_fmu, types_fmu):
    """lag -> t1 -> t2 -> lag: the connection graph is one cycle (its order would start at t2, the
    first declared); the order of the direct-feedthrough links alone (t1 -> t2 -> lag) still moves
    t1's input before t2 reads t1, so the chain is exact at every communication point."""
    r = _chain(c_fmu, types_fmu, "jacobi", feedback=True)
    lag = r.column("lag.y")
    assert len(lag) == 6 and np.all(np.diff(lag) > 0)  # y' = 2 (4 y - y): grows from 0.1
    np.testing.assert_array_equal(r.column("t1.y"), 2.0 * lag)
    np.testing.assert_array_equal(r.column("t2.y"), 4.0 * lag)
