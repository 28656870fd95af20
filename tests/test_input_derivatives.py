"""Input time derivatives end to end: the component API, the in-process slave, and the components that use them.

* :meth:`components.base.Component.set_input_derivative`: for the next step only,
  forgotten when the input is set again or a state restored; one-line errors;
* the in-process slave: ``can_interpolate_inputs`` from the component, its
  derivative writer, its writers forgetting the derivatives they overwrite;
* the components: the oscillator mass exact for inputs quadratic in time.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from components.base import Component, input_port, output_port
from components.errors import PortError
from components.oscillator import CoupledMass
from cosim.slaves.inprocess import InProcessSlave


class Ramp(Component):
    """Integrates its inputs exactly for linear inputs: y(t + h) = y + u h + u' h^2 / 2."""

    model_name = "Ramp"
    interpolates_inputs = True

    def declare_ports(self):
        return [input_port("u"), input_port("v", size=3), input_port("k", type="Integer"), output_port("y"),
                output_port("z", size=3)]

    def on_initialize(self, t0):
        self.state = {"y": 0.0, "z": np.zeros(3)}

    def on_step(self, t, h):
        self.state["y"] += self["u"] * h + 0.5 * self.input_derivative("u") * h * h
        self.state["z"] = self.state["z"] + self["v"] * h + 0.5 * self.input_derivative("v") * h * h
        self["y"] = self.state["y"]
        self["z"] = self.state["z"]


def _ramp() -> Ramp:
    c = Ramp()
    c.initialize(0.0)
    return c


# ------------------------------------------------------------------ the component API
def test_derivatives_hold_for_the_next_step_only():
    c = _ramp()
    c.set("u", 1.0)
    c.set_input_derivative("u", 1, 2.0)
    assert c.has_input_derivatives and c.input_derivative("u") == 2.0
    c.step(0.0, 0.5)
    assert c["y"] == 0.5 + 0.25  # u h + u' h^2 / 2
    assert not c.has_input_derivatives and c.input_derivative("u") == 0.0
    c.step(0.5, 0.5)
    assert c["y"] == 0.75 + 0.5  # held again


def test_derivatives_are_forgotten_when_the_input_is_set_again_or_a_state_restored():
    c = _ramp()
    snap = c.get_state()
    c.set_input_derivative("u", 1, 2.0)
    c.set_input_derivative("v", 1, [1.0, 2.0, 3.0])
    c.set("u", 3.0)
    assert c.input_derivative("u") == 0.0 and list(c.input_derivative("v")) == [1.0, 2.0, 3.0]
    c.set_state(snap)
    assert not c.has_input_derivatives
    assert "_input_derivatives" not in repr(c.get_state())  # not part of the state


def test_vector_elements_are_set_by_index():
    c = _ramp()
    c.set_input_derivative("v", 1, 5.0, index=1)
    c.set_input_derivative("v", 1, [7.0, 8.0], index=np.array([0, 2]))
    assert list(c.input_derivative("v")) == [7.0, 5.0, 8.0]
    d = c.input_derivative("v")
    d[0] = 99.0
    assert c.input_derivative("v")[0] == 7.0  # a copy


@pytest.mark.parametrize("call, text", [
    (lambda c: c.set_input_derivative("y", 1, 1.0), "Ramp.y: input derivatives are for Real inputs (y is an output of type Real)"),
    (lambda c: c.set_input_derivative("k", 1, 1.0), "Ramp.k: input derivatives are for Real inputs (k is an input of type Integer)"),
    (lambda c: c.set_input_derivative("u", 2, 1.0), "Ramp.u: derivative order 2 is out of range; expected 1 .. 1"),
    (lambda c: c.set_input_derivative("u", True, 1.0), "Ramp.u: derivative order True is out of range"),
    (lambda c: c.set_input_derivative("v", 1, [1.0, 2.0]), "Ramp.v: expected a vector of length 3"),
    (lambda c: c.set_input_derivative("u", 1, [1.0, 2.0]), "Ramp.u: derivative must be one number"),
    (lambda c: c.set_input_derivative("v", 1, 1.0, index=5), "Ramp.v: derivative elements 5 do not fit the port"),
    (lambda c: c.set_input_derivative("nope", 1, 1.0), "no port 'nope'"),
])
def test_bad_derivatives_are_one_line_errors(call, text):
    with pytest.raises(PortError) as e:
        call(_ramp())
    assert text in str(e.value) and "\n" not in str(e.value)


def test_a_component_that_does_not_interpolate_refuses_derivatives():
    class Held(Ramp):
        interpolates_inputs = False
    c = Held()
    with pytest.raises(PortError, match="Ramp: takes no input derivatives"):
        c.set_input_derivative("u", 1, 1.0)


# ------------------------------------------------------------------ the in-process slave
def test_inprocess_slave_writes_derivatives_and_its_writers_forget_them():
    s = InProcessSlave("r", Ramp())
    s.setup(0.0, 1.0)
    s.initialize()
    assert s.can_interpolate_inputs and s.max_input_derivative_order == 1
    s.derivative_writer(["v[3]", "u", "v[1]"], 1)(np.array([3.0, 1.0, 4.0]))
    c = s.component
    assert c.input_derivative("u") == 1.0 and list(c.input_derivative("v")) == [4.0, 0.0, 3.0]
    s.writer(["v[1]"])(np.array([2.0]))  # setting v again forgets v's derivatives, not u's
    assert c.input_derivative("u") == 1.0 and not c.input_derivative("v").any()
    s.writer(["u"])(np.array([2.0]))
    assert not c.has_input_derivatives


def test_a_direct_transfer_into_an_interpolating_component_forgets_its_derivatives():
    src, dst = InProcessSlave("a", CoupledMass(x0=0.25)), InProcessSlave("b", CoupledMass())
    for s in (src, dst):
        s.setup(0.0, 1.0)
        s.initialize()
    move = src.direct_transfer(["x"], dst, ["x_other"])
    assert move is not None
    dst.derivative_writer(["x_other"], 2)(np.array([3.0]))
    move()
    assert dst.component["x_other"] == 0.25 and not dst.component.has_input_derivatives


@pytest.mark.parametrize("scalars, order, text", [
    (["y"], 1, "slave 'r': y is not a Real input"),
    (["k"], 1, "slave 'r': k is not a Real input"),
    (["u"], 2, "slave 'r': input derivative order 2 is out of range; expected 1 .. 1"),
])
def test_inprocess_derivative_writer_errors_are_one_line(scalars, order, text):
    s = InProcessSlave("r", Ramp())
    with pytest.raises(PortError) as e:
        s.derivative_writer(scalars, order)
    assert text in str(e.value) and "\n" not in str(e.value)


def test_a_slave_of_a_component_without_interpolation_cannot_interpolate():
    class Plain(Ramp):
        interpolates_inputs = False
    s = InProcessSlave("p", Plain())
    assert not s.can_interpolate_inputs
    with pytest.raises(PortError, match="its inputs take no time derivatives"):
        s.derivative_writer(["u"], 1)


# ------------------------------------------------------------------ the oscillator mass
def test_oscillator_mass_is_exact_for_a_quadratic_input():
    """m x'' + c x' + (k + kc) x = kc u(t), u = u0 + u1 t + u2 t^2 / 2, against a tight solve_ivp."""
    p = dict(m=1.5, k=4.0, c=0.3, kc=2.0, x0=0.2, v0=-0.1)
    u0, u1, u2 = 0.3, -0.8, 1.7
    c = CoupledMass(**p)
    c.initialize(0.0)
    h, t = 0.25, 0.0
    for _ in range(4):  # the master sets u(t_n) and its derivatives there at every step
        c.set("x_other", u0 + u1 * t + 0.5 * u2 * t * t)
        c.set_input_derivative("x_other", 1, u1 + u2 * t)
        c.set_input_derivative("x_other", 2, u2)
        c.step(t, h)
        t += h

    def f(s, y):
        u = u0 + u1 * s + 0.5 * u2 * s * s
        return [y[1], (p["kc"] * u - p["c"] * y[1] - (p["k"] + p["kc"]) * y[0]) / p["m"]]
    ref = solve_ivp(f, (0.0, 1.0), [p["x0"], p["v0"]], rtol=1e-13, atol=1e-15, method="DOP853").y[:, -1]
    assert c["x"] == pytest.approx(ref[0], abs=1e-12) and c["v"] == pytest.approx(ref[1], abs=1e-12)
    u_end = u0 + u1 + 0.5 * u2
    assert c["F_coupling"] == pytest.approx(p["kc"] * (u_end - ref[0]), abs=1e-11)  # u at the time reached


def test_oscillator_mass_with_zero_derivatives_is_the_held_step():
    a, b = CoupledMass(x0=0.1), CoupledMass(x0=0.1)
    for c in (a, b):
        c.initialize(0.0)
        c.set("x_other", 0.4)
    b.set_input_derivative("x_other", 1, 0.0)
    a.step(0.0, 0.1)
    b.step(0.0, 0.1)
    assert a["x"] == pytest.approx(b["x"], rel=1e-14, abs=1e-16)
    assert a["v"] == pytest.approx(b["v"], rel=1e-14, abs=1e-16)
