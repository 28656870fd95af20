"""The typed-port component base: ports, validation, structural parameters, state."""

from __future__ import annotations

import numpy as np
import pytest

from components.base import Component, Predicate, Range, input_port, output_port, parameter
from components.errors import ComponentError, ParameterError, PortError
from components.oscillator import CoupledMass
from components.units import parse_unit


class Vec(Component):
    model_name = "Vec"
    structural_defaults = {"n": 3}

    def declare_ports(self):
        n = self.structural["n"]
        return [
            parameter("n", 3, type="Integer", structural=True, check=Range(1, None)),
            parameter("gain", [1.0] * n, "1", size=n, check=Range(0, None, lo_open=True)),
            parameter("mode", "a", type="String", check=Predicate(lambda v: v in ("a", "b"), "'a' or 'b'")),
            input_port("u", "K", size=n),
            output_port("y", "K", size=n),
        ]

    def on_initialize(self, t0):
        self.state["acc"] = np.zeros(self.structural["n"])
        self["y"] = self.state["acc"]

    def on_step(self, t, h):
        self.state["acc"] = self.state["acc"] + h * self["gain"] * self["u"]
        self["y"] = self.state["acc"]


def test_vector_ports_and_scalar_names():
    c = Vec(n=4)
    assert c.port("u").size == 4
    names = [n for n, _, _ in c.scalar_variables()]
    assert "u[1]" in names and "u[4]" in names and "y[4]" in names and "u[5]" not in names


def test_parameter_validation_names_parameter_and_range():
    with pytest.raises(ParameterError, match=r"Vec.gain = .*expected a finite number in \(0, inf\)"):
        Vec(gain=[1.0, -1.0, 2.0])
    c = Vec()
    with pytest.raises(ParameterError, match=r"Vec.mode = 'c': expected 'a' or 'b'"):
        c.set("mode", "c")
    with pytest.raises(PortError, match=r"expected a vector of length 3"):
        c.set("gain", [1.0, 2.0])


def test_unknown_names_list_valid_ones():
    with pytest.raises(ParameterError, match=r"no port 'gian'; ports are: n, gain, mode, u, y"):
        Vec(gian=1.0)
    with pytest.raises(PortError, match=r"is an output and cannot be set"):
        Vec().set("y", [0, 0, 0])


def test_structural_parameter_fixed_after_construction():
    c = Vec(n=2)
    c.set("n", 2)  # same value is fine
    with pytest.raises(ParameterError, match=r"structural parameter"):
        c.set("n", 5)


def test_state_round_trip_is_exact():
    c = Vec()
    c.initialize(0.0)
    c.set("u", [1.0, 2.0, 3.0])
    for k in range(5):
        c.step(k * 0.1, 0.1)
    snap = c.get_state()
    for k in range(5, 10):
        c.step(k * 0.1, 0.1)
    y1 = c.get("y")
    c.set_state(snap)
    for k in range(5, 10):
        c.step(k * 0.1, 0.1)
    np.testing.assert_array_equal(c.get("y"), y1)



def test_values_is_the_live_storage_with_its_documented_aliasing():
    c = Vec(n=3)
    c.initialize(0.0)
    v = c.values
    assert list(v) == list(c.ports) and v["mode"] == "a" and v["n"] == 3
    assert v["u"].dtype == np.float64 and v["u"].shape == (3,)
    v["u"][1] = 2.5  # a vector input written in place: what get and the next step see
    v["u"][:] = [1.0, v["u"][1], 3.0]
    np.testing.assert_array_equal(c.get("u"), [1.0, 2.5, 3.0])
    c.step(0.0, 0.1)
    np.testing.assert_array_equal(c.values["y"], 0.1 * np.array([1.0, 2.5, 3.0]))
    y = c.values["y"]
    c.step(0.1, 0.1)  # a step stores a new array: one kept from before is no longer the output
    assert c.values["y"] is not y and y[0] == 0.1 and c.values["y"][0] == 0.2
    c.put("u", np.array([0.0, 0.0, 1.0]))  # put replaces the entry, in the same mapping
    assert c.values is v and v["u"].tolist() == [0.0, 0.0, 1.0]
    snap = c.get_state()
    c.set_state(snap)  # a new mapping: re-read component.values after a restore
    assert c.values is not v and c.values["u"].tolist() == [0.0, 0.0, 1.0]
    v["u"][0] = 9.0
    assert c.get("u")[0] == 0.0

def test_step_before_initialize_and_bad_step():
    c = Vec()
    with pytest.raises(ComponentError, match="before initialize"):
        c.step(0.0, 0.1)
    c.initialize(0.0)
    with pytest.raises(ComponentError, match="step size must be > 0"):
        c.step(0.0, 0.0)


def test_coupled_mass_step_is_exact():
    """One mass with the neighbour clamped at 0: free vibration at sqrt((k+kc)/m)."""
    m, k, kc = 2.0, 3.0, 5.0
    c = CoupledMass(m=m, k=k, kc=kc, x0=0.1)
    c.initialize(0.0)
    for i in range(7):
        c.step(0.3 * i, 0.3)
    w = np.sqrt((k + kc) / m)
    np.testing.assert_allclose(c["x"], 0.1 * np.cos(w * 2.1), rtol=1e-12)


@pytest.mark.parametrize("text, exps, offset", [
    ("N.m", (1, 2, -2, 0, 0, 0, 0, 0), 0.0),
    ("rad/s2", (0, 0, -2, 0, 0, 0, 0, 1), 0.0),
    ("W/(m.K)", (1, 1, -3, 0, -1, 0, 0, 0), 0.0),
    ("degC", (0, 0, 0, 0, 1, 0, 0, 0), 273.15),
    ("", (0,) * 8, 0.0),
])
def test_units_parse(text, exps, offset):
    u = parse_unit(text)
    assert u.exponents == exps and u.offset == offset


def test_units_K_and_degC_differ():
    assert not parse_unit("K").same_as(parse_unit("degC"))
    assert parse_unit("N.m").same_as(parse_unit("J"))
    with pytest.raises(PortError, match="unknown unit symbol"):
        parse_unit("furlong")
