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
    s.exit_initialization()
    assert s.can_interpolate_inputs and s.max_input_derivative_order == 1
    s.derivative_writer(["v[3]", "u", "v[1]"], 1)(np.array([3.0, 1.0, 4.0]))
    c = s.component
    assert c.input_derivative("u") == 1.0 and list(c.input_derivative("v")) == [4.0, 0.0, 3.0]
    s.writer(["v[1]"])(np.array([2.0]))  # setting v[1] again forgets its derivative, not the others'
    assert c.input_derivative("u") == 1.0 and list(c.input_derivative("v")) == [0.0, 0.0, 3.0]
    s.writer(["u", "v[3]"])(np.array([2.0, 1.0]))
    assert c.input_derivative("u") == 0.0 and not c.input_derivative("v").any()


def test_a_direct_transfer_into_an_interpolating_component_forgets_its_derivatives():
    src, dst = InProcessSlave("a", CoupledMass(x0=0.25)), InProcessSlave("b", CoupledMass())
    for s in (src, dst):
        s.setup(0.0, 1.0)
        s.exit_initialization()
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


# ------------------------------------------------------------------ the structure (first-order hold)
def _mode_closed_form(t, w, z, f0, f1, f2, e0, v0):
    """eta'' + 2 z w eta' + w^2 eta = f0 + f1 t + f2 t^2 from (e0, v0): exact, underdamped or undamped."""
    c = f2 / w**2
    b = (f1 - 4.0 * z * w * c) / w**2
    a = (f0 - 2.0 * c - 2.0 * z * w * b) / w**2
    wd = w * np.sqrt(1.0 - z * z)
    A = e0 - a
    B = (v0 - b + z * w * A) / wd
    ex = np.exp(-z * w * t)
    eta = a + b * t + c * t * t + ex * (A * np.cos(wd * t) + B * np.sin(wd * t))
    rate = b + 2.0 * c * t + ex * ((-z * w * A + wd * B) * np.cos(wd * t) + (-z * w * B - wd * A) * np.sin(wd * t))
    return eta, rate


@pytest.fixture(scope="module")
def structures():
    from components.structure.component import StructureModal

    out = {}
    for zeta in (0.0, 0.02):
        c = StructureModal(alpha_T=1e-3, zeta=zeta, eta0=[1e-3, -2e-3, 5e-4], eta_dot0=[0.0, 1e-3, -1e-3])
        c.initialize(0.0)
        out[zeta] = c
    return out


def _ramps(nb):
    rng = np.random.default_rng(7)
    u0 = {"T_mean": 330.0 + rng.normal(0, 5, nb), "T_y": rng.normal(0, 2, nb), "T_z": rng.normal(0, 2, nb),
          "w": np.array([0.01, -0.02, 0.015]), "w_dot": np.array([1e-3, -2e-3, 5e-4])}
    du = {"T_mean": rng.normal(0, 1, nb), "T_y": rng.normal(0, 0.3, nb), "T_z": rng.normal(0, 0.3, nb),
          "w": np.array([2e-3, 1e-3, -3e-3]), "w_dot": np.array([-4e-4, 3e-4, 1e-4])}
    return u0, du


@pytest.mark.parametrize("zeta", [0.0, 0.02])
def test_structure_is_exact_for_inputs_linear_in_time(structures, zeta):
    """Every input a ramp (temperatures, hub rate and acceleration): the modal state at each step equals
    the closed-form solution of eq. (23) with the forcing quadratic in t (the centrifugal load of a rate
    ramp), and D at the end of each step is eq. (24) there."""
    c = structures[zeta]
    snap = c.get_state()
    nb = c["T_mean"].shape[0]
    u0, du = _ramps(nb)
    cm = c.modes
    delta = np.asarray(cm.delta)

    def inputs(t):
        return {k: u0[k] + du[k] * t for k in u0}

    def load(t):  # Phi^T P at the inputs of time t, by the component's own maps (eq. 19-21, 23)
        for k, v in inputs(t).items():
            c.set(k, v)
        return c.modal_load()

    h, T = 0.7, 3.5
    ts = (0.0, 1.0, 2.0)  # f(t) = Phi^T P(t) - delta w'(t) is quadratic: three points fix it
    fs = [load(t) - delta @ inputs(t)["w_dot"] for t in ts]
    f2 = (fs[2] - 2 * fs[1] + fs[0]) / 2.0
    f1 = fs[1] - fs[0] - f2
    f0 = fs[0]
    e0, v0 = np.array(c["eta0"]), np.array(c["eta_dot0"])
    try:
        t = 0.0
        while t < T - 1e-9:
            for k, v in inputs(t).items():
                c.set(k, v)
                c.set_input_derivative(k, 1, du[k])
            c.step(t, h)
            t += h
            eta, rate = _mode_closed_form(t, cm.omega, zeta, f0, f1, f2, e0, v0)
            scale = np.abs(eta).max() + np.abs(rate).max()
            assert np.abs(c["eta"] - eta).max() <= 1e-12 * scale
            assert np.abs(c["eta_dot"] - rate).max() <= 1e-12 * scale
            w2 = cm.omega**2
            D = -delta.T @ (load(t) - w2 * eta - 2 * zeta * cm.omega * rate)  # eq. (24) at t, inputs of t
            assert np.abs(c["D"] - D).max() <= 1e-11 * np.abs(D).max()
    finally:
        c.set_state(snap)


def test_structure_with_zero_derivatives_is_the_held_step(structures):
    c = structures[0.02]
    snap = c.get_state()
    u0, _ = _ramps(c["T_mean"].shape[0])
    try:
        for k, v in u0.items():
            c.set(k, v)
        c.step(0.0, 0.5)
        held = {k: c[k].copy() for k in ("eta", "eta_dot", "D", "u_nodes", "x_hub", "theta_res")}
        c.set_state(snap)
        for k, v in u0.items():
            c.set(k, v)
        c.set_input_derivative("w", 1, np.zeros(3))
        c.step(0.0, 0.5)
        for k, v in held.items():
            np.testing.assert_allclose(c[k], v, rtol=1e-13, atol=1e-15 * (1 + np.abs(v).max()))
    finally:
        c.set_state(snap)


# ------------------------------------------------------------------ the attitude (RK4 with linear inputs)
def test_attitude_rk4_keeps_its_order_with_linear_inputs():
    """One step (one RK4 sub-step) with Tc, D, eta_dot ramps against a tight solve_ivp of eq. (24) and the
    quaternion kinematics: local error O(h^5) with the derivatives, O(h^2) when the inputs are held."""
    from components.attitude import Attitude

    w0 = np.array([0.3, -0.2, 0.25])
    a = Attitude(w0=w0.tolist(), max_substep=10.0)
    a.initialize(0.0)
    J, delta, Jinv = a.state["J"], a.state["delta"], a.state["J_eff_inv"]
    snap = a.get_state()
    u0 = {"Tc": np.array([0.5, -0.3, 0.2]), "D": np.array([0.1, 0.2, -0.1]), "eta_dot": np.array([0.3, -0.2, 0.1])}
    du = {"Tc": np.array([-1.0, 0.8, 0.5]), "D": np.array([0.4, -0.6, 0.3]), "eta_dot": np.array([0.5, 0.2, -0.4])}

    def f(s, y):
        q, w = y[:4], y[4:]
        momentum = J @ w + delta.T @ (u0["eta_dot"] + s * du["eta_dot"])
        wd = Jinv @ (u0["Tc"] + s * du["Tc"] + u0["D"] + s * du["D"] - np.cross(w, momentum))
        return np.concatenate([0.5 * np.array([-q[1:] @ w, *(q[0] * w + np.cross(q[1:], w))]), wd])

    def errors(derivatives):
        out = []
        for h in (0.2, 0.1, 0.05):
            a.set_state(snap)
            for k, v in u0.items():
                a.set(k, v)
                if derivatives:
                    a.set_input_derivative(k, 1, du[k])
            a.step(0.0, h)
            ref = solve_ivp(f, (0.0, h), np.concatenate([[1.0, 0, 0, 0], w0]), rtol=1e-13, atol=1e-15,
                            method="DOP853").y[:, -1]
            out.append(max(np.abs(a["w"] - ref[4:]).max(), np.abs(a["q"] - ref[:4]).max()))
            if derivatives:  # w_dot: eq. (24) at the new state with the inputs at the end of the step
                assert np.abs(a["w_dot"] - f(h, np.concatenate([a["q"], a["w"]]))[4:]).max() <= 1e-13
        return np.array(out)
    linear, held = errors(True), errors(False)
    assert np.all(np.log2(linear[:-1] / linear[1:]) > 4.6), linear
    assert np.all(np.log2(held[:-1] / held[1:]) < 2.4), held
    assert linear[-1] < held[-1] / 100


# ------------------------------------------------------------------ FMU slaves and isolation
def test_our_binary_declares_input_interpolation_and_pythonfmus_binary_does_not(tmp_path, monkeypatch):
    """An interpolating component's FMU declares canInterpolateInputs and its order (a tool annotation)
    only with our binary; one that does not interpolate never declares it; pythonfmu 0.7's binary
    answers fmi2SetRealInputDerivatives with 'not supported' and fmi2Error, so an FMU carrying it
    declares nothing, and declared anyway the writer's call is refused in one line naming the slave."""
    from fmus import native_build
    from fmus.adapter import build_fmu

    from cosim.errors import FMUError
    from cosim.registry import registry
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave, annotated_input_order

    s = FMUSlave("m", fmu_for("CoupledMass"))
    assert s.md.coSimulation.canInterpolateInputs is True and s.can_interpolate_inputs
    assert s.max_input_derivative_order == CoupledMass.input_derivative_order == 2
    with pytest.raises(PortError, match="input derivatives are for Real inputs; x is not"):
        s.derivative_writer(["x"], 1)
    w = FMUSlave("w", fmu_for("Wheels"))
    assert w.md.coSimulation.canInterpolateInputs is False and w.max_input_derivative_order is None
    with pytest.raises(PortError, match="the FMU does not declare canInterpolateInputs"):
        w.derivative_writer(["T_cmd[1]"], 1)

    monkeypatch.setattr(native_build, "compiler", lambda: None)
    monkeypatch.setattr(native_build, "_NOTICED", set())
    path = build_fmu(registry.model("CoupledMass").load(), tmp_path, model_name="CoupledMass")
    p = FMUSlave("m", path)
    assert p.md.coSimulation.canInterpolateInputs is False and not p.can_interpolate_inputs
    assert annotated_input_order(path) is None
    monkeypatch.setattr(p.md.coSimulation, "canInterpolateInputs", True)
    p.setup(0.0, 1.0)
    try:
        p.exit_initialization()
        write = p.derivative_writer(["x_other"], 1)
        with pytest.raises(FMUError) as e:
            write(np.array([1.0]))
        assert "slave 'm': fmi2SetRealInputDerivatives of x_other failed" in str(e.value)
        assert "not supported" in str(e.value) and "\n" not in str(e.value)
    finally:
        p.terminate()


@pytest.mark.parametrize("order, value, text", [
    (3, 1.0, "x_other: derivative order 3 is out of range; expected 1 .. 2"),
    (1, float("nan"), "x_other: derivative of order 1 is nan; expected a finite number"),
    (1, float("inf"), "expected a finite number"),
])
def test_our_fmus_refuse_bad_derivatives_with_an_fmi_error_and_a_message(order, value, text):
    """An order above the component's input_derivative_order, or a value that is not finite: the call
    returns fmi2Error with a one-line message naming the variable, and the next step fails."""
    from cosim.errors import FMUError, SlaveStepError
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave

    s = FMUSlave("m", fmu_for("CoupledMass"))
    s.setup(0.0, 1.0)
    try:
        s.exit_initialization()
        with pytest.raises(FMUError) as e:
            s.derivative_writer(["x_other"], order)(np.array([value]))
        msg = str(e.value)
        assert "slave 'm': fmi2SetRealInputDerivatives of x_other failed" in msg and text in msg, msg
        with pytest.raises(SlaveStepError, match="cannot step after an earlier error"):
            s.do_step(0.0, 0.1)
    finally:
        s.terminate()


def test_our_fmus_refuse_derivatives_of_outputs_and_of_components_without_interpolation():
    """Called on the binary directly (a master that skips the flag): a component that does not
    interpolate, or a variable that is not a Real input, is an error status."""
    from cosim.errors import FMUError
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave

    for model, scalar, text in (("Wheels", "T_cmd[1]", "takes no input derivatives (interpolates_inputs is False)"),
                                ("CoupledMass", "x", "s.x (value reference 7) is an output of type Real; input "
                                 "derivatives are for Real inputs")):
        s = FMUSlave("s", fmu_for(model))
        s.setup(0.0, 1.0)
        try:
            s.exit_initialization()
            fmu = s._live()
            with pytest.raises(FMUError) as e:
                s._value_call("fmi2SetRealInputDerivatives", [scalar], fmu.setRealInputDerivatives,
                              [s.variables[scalar].vr], [1], [1.0])
            assert text in str(e.value) and "\n" not in str(e.value), str(e.value)
        finally:
            s.terminate()


def test_coupled_masses_as_fmus_with_quadratic_extrapolation_equal_in_process_bit_for_bit():
    """Two masses coupled by springs, Gauss-Seidel with quadratic extrapolation: as FMUs (first and
    second input derivatives through fmi2SetRealInputDerivatives) the run equals in-process."""
    from cosim.algorithms import GaussSeidel
    from cosim.system.system import System

    def system(derivatives: bool) -> System:
        s = System(stop_time=0.2, macro_step=0.01,
                   algorithm=GaussSeidel(extrapolation="quadratic", input_derivatives=derivatives))
        s.add("a", model="CoupledMass", parameters={"x0": 0.1, "k": 10.0})
        s.add("b", model="CoupledMass", parameters={"m": 2.0, "k": 20.0})
        s.connect("a.x", "b.x_other")
        return s.connect("b.x", "a.x_other")
    runs = {}
    for master, derivatives in (("fmu", True), ("inprocess", True), ("fmu", False)):
        with system(derivatives).build(master) as ex:
            runs[master, derivatives] = ex.run()
    got, ref = runs["fmu", True], runs["inprocess", True]
    assert sorted(got.stats["input_derivatives_to"]) == ["a", "b"] == sorted(ref.stats["input_derivatives_to"])
    assert np.array_equal(got.time, ref.time) and np.array_equal(got.values, ref.values)
    assert not np.array_equal(runs["fmu", False].values, got.values)  # the derivatives did reach the FMUs


def _thermal_inputs(t: float) -> dict[str, np.ndarray]:
    """Inputs linear in time: the values at ``t`` (the slopes are ``_THERMAL_SLOPES``)."""
    return {k: v0 + _THERMAL_SLOPES[k] * t for k, v0 in _THERMAL_START.items()}


_THERMAL_START = {"sun_dir": np.array([0.6, 0.0, 0.8]), "shadow": np.array(1.0), "nadir_dir": np.array([0.0, 0.0, -1.0]),
                  "q_ir": np.array(220.0), "q_albedo": np.array(300.0), "earth_radius_angle": np.array(1.1)}
_THERMAL_SLOPES = {"sun_dir": np.array([0.0, 0.01, 0.0]), "shadow": np.array(-0.1), "nadir_dir": np.zeros(3),
                   "q_ir": np.array(-2.0), "q_albedo": np.array(-15.0), "earth_radius_angle": np.array(0.0)}


def test_a_thermal_fmu_on_linear_input_ramps_equals_the_component_exactly():
    """The Thermal FMU (geometric mode, collimated Earth) given its inputs' slopes (a vector port by elements) steps as
    the component given the same slopes, bit for bit; without them it steps otherwise."""
    from components.base import element_name
    from components.thermal import Thermal

    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave

    h, steps = 1.0, 5
    c = Thermal(instance_name="th")
    c.set("mode", "geometric")
    c.set("earth_model", "collimated")  # the inputs need not be one orbit's
    for k, v in _thermal_inputs(0.0).items():
        c.set(k, v if v.ndim else float(v))
    c.initialize(0.0)
    ref = []
    for n in range(steps):
        for k, v in _thermal_inputs(n * h).items():
            c.set(k, v if v.ndim else float(v))
        c.set_input_derivative("sun_dir", 1, 0.01, index=1)  # the one element that moves
        for k in ("shadow", "q_ir", "q_albedo"):
            c.set_input_derivative(k, 1, float(_THERMAL_SLOPES[k]))
        c.step(n * h, h)
        ref.append(np.concatenate([c.values["T_mean"], c.values["T_y"], c.values["T_z"]]))

    def scalars(k: str) -> list[str]:
        size = c.ports[k].size
        return [k] if size is None else [element_name(k, i + 1) for i in range(size)]
    outs = [x for k in ("T_mean", "T_y", "T_z") for x in scalars(k)]
    runs = {}
    for derivatives in (True, False):
        s = FMUSlave("th", fmu_for("Thermal"))
        s.setup(0.0, steps * h)
        try:
            s.set_parameters({"mode": "geometric", "earth_model": "collimated"})
            s.enter_initialization()
            writers = {k: s.writer(scalars(k)) for k in _THERMAL_START}
            for k, v in _thermal_inputs(0.0).items():
                writers[k](np.atleast_1d(v))
            s.exit_initialization()
            slopes = [(s.derivative_writer(["sun_dir[2]"], 1), np.array([0.01]))] + \
                [(s.derivative_writer([k], 1), np.atleast_1d(_THERMAL_SLOPES[k])) for k in ("shadow", "q_ir", "q_albedo")]
            read = s.reader(outs)
            got = []
            for n in range(steps):
                for k, v in _thermal_inputs(n * h).items():
                    writers[k](np.atleast_1d(v))
                if derivatives:
                    for write, v in slopes:
                        write(v)
                s.do_step(n * h, h)
                got.append(read())
            runs[derivatives] = np.array(got)
        finally:
            s.terminate()
    assert np.array_equal(runs[True], np.array(ref))
    assert not np.array_equal(runs[False], runs[True])


def test_a_thermal_fmu_names_its_first_order_so_quadratic_extrapolation_sends_slopes_only():
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave

    s = FMUSlave("th", fmu_for("Thermal"))
    assert s.can_interpolate_inputs and s.max_input_derivative_order == 1


def test_an_isolated_slave_forwards_input_derivatives_to_its_worker():
    """A user's interpolating slave in a worker process: the run with linear extrapolation and input
    derivatives equals the same slave in process, bit for bit."""
    from cosim.algorithms import GaussSeidel
    from cosim.slaves.isolation import IsolatedSlave
    from cosim.system.resolve import DEFAULT_RESOLVERS
    from cosim.system.system import System

    from .interpolating import MassResolver

    def system(isolate: bool) -> System:
        s = System(stop_time=0.2, macro_step=0.01, algorithm=GaussSeidel(extrapolation="quadratic"))
        s.add("a", model="ReopenableMass", parameters={"x0": 0.1, "k": 10.0}, isolate=isolate)
        s.add("b", model="CoupledMass", parameters={"m": 2.0, "k": 20.0})
        s.connect("a.x", "b.x_other")
        return s.connect("b.x", "a.x_other")
    resolvers = (MassResolver(), *DEFAULT_RESOLVERS)
    with system(False).build("inprocess", resolvers=resolvers) as ex:
        ref = ex.run()
    with system(True).build("inprocess", resolvers=resolvers) as ex:
        assert isinstance(ex.slaves["a"], IsolatedSlave) and ex.slaves["a"].can_interpolate_inputs
        got = ex.run()
    assert sorted(got.stats["input_derivatives_to"]) == ["a", "b"] == sorted(ref.stats["input_derivatives_to"])
    np.testing.assert_array_equal(got.values, ref.values)
    held = System(stop_time=0.2, macro_step=0.01, algorithm=GaussSeidel(extrapolation="quadratic",
                                                                         input_derivatives=False))
    held.add("a", model="CoupledMass", parameters={"x0": 0.1, "k": 10.0})
    held.add("b", model="CoupledMass", parameters={"m": 2.0, "k": 20.0})
    held.connect("a.x", "b.x_other")
    held.connect("b.x", "a.x_other")
    with held.build("inprocess") as ex:
        assert not np.array_equal(ex.run().values, got.values)  # the derivatives did reach the worker


# ------------------------------------------------------------------ the spacecraft's structure-attitude pair
def _pair_rates(h: float, algorithm, w_start) -> np.ndarray:
    from cosim.system.system import System

    s = System(stop_time=2.0, macro_step=h, algorithm=algorithm)
    sp = {"alpha_T": 0.0, "zeta": 0.005}
    if w_start is not None:
        sp["w"] = w_start
    s.add("structure", model="Structure", parameters=sp)
    s.add("attitude", model="Attitude", parameters={"w0": [0.001, -0.002, 0.0015], "max_substep": 0.05})
    for a, b in (("attitude.w", "structure.w"), ("attitude.w_dot", "structure.w_dot"), ("structure.D", "attitude.D"),
                 ("structure.eta_dot", "attitude.eta_dot")):
        s.connect(a, b)
    with s.build("inprocess") as ex:
        r = ex.run()
    return np.array([r.column(f"attitude.w[{i}]")[-1] for i in (1, 2, 3)])


def _richardson_order(algorithm_of, w_start) -> float:
    """The order from runs at h, h/2, h/4 (no reference needed): log2 |y_h - y_h/2| / |y_h/2 - y_h/4|."""
    y = [_pair_rates(h, algorithm_of(), w_start) for h in (0.04, 0.02, 0.01)]
    return float(np.log2(np.abs(y[0] - y[1]).max() / np.abs(y[1] - y[2]).max()))


def test_structure_and_attitude_converge_at_second_order_with_linear_extrapolation_and_derivatives():
    """The added-mass pair of the spacecraft (w, w_dot one way, D, eta_dot the other), Gauss-Seidel: linear
    extrapolation with input derivatives is second order once the cycle starts consistent (the structure's
    start value of w = the attitude's w0); zero-order hold is first order."""
    from cosim.algorithms import GaussSeidel

    order = ["structure", "attitude"]
    w0 = [0.001, -0.002, 0.0015]
    linear = _richardson_order(lambda: GaussSeidel(order=order, extrapolation="linear"), w0)
    constant = _richardson_order(lambda: GaussSeidel(order=order), w0)
    assert 1.85 < linear < 2.2, linear
    assert 0.85 < constant < 1.25, constant
    # started from the structure's start value w = 0 the first D is wrong by O(1): first order again
    inconsistent = _richardson_order(lambda: GaussSeidel(order=order, extrapolation="linear"), None)
    assert inconsistent < 1.3, inconsistent


def test_writing_part_of_a_vector_input_forgets_the_derivatives_of_those_elements_only():
    """Two links into one port (elements 1 and 3, element 2): setting one does not undo the other's."""
    s = InProcessSlave("r", Ramp())
    s.setup(0.0, 1.0)
    s.exit_initialization()
    c = s.component
    s.derivative_writer(["v[1]", "v[3]"], 1)(np.array([1.0, 3.0]))
    s.derivative_writer(["v[2]"], 1)(np.array([2.0]))
    s.writer(["v[2]"])(np.array([5.0]))
    assert list(c.input_derivative("v")) == [1.0, 0.0, 3.0]
    s.writer(["v[3]", "v[1]", "v[2]"])(np.array([0.0, 0.0, 0.0]))  # every element: the port's are forgotten
    assert not c.has_input_derivatives
