"""Input extrapolation of the explicit algorithms (cosim.algorithms.extrapolation).

* the polynomial arithmetic against polynomials it must reproduce exactly
  (property-based), and the closed forms of equally spaced samples;
* observed orders on the split two-mass oscillator against its closed-form
  solution (components.oscillator.two_mass_exact): constant 1, linear 2 with and
  without input derivatives, quadratic 3 with derivatives and 2 with held means;
* the FMU master equal to the in-process master bit for bit where both take the
  same path (held means: our FMUs take no input derivatives);
* what is held (hold option, discrete variability), the settings' one-line errors.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.oscillator import CoupledMass, two_mass_exact
from cosim.algorithms import GaussSeidel, Jacobi
from cosim.algorithms.extrapolation import newton_coefficients, step_mean, taylor_at_start
from cosim.errors import ConfigurationError
from cosim.system.system import System

M1 = dict(m=1.0, k=10.0, c=0.1, kc=5.0, x0=0.1, v0=0.0)
M2 = dict(m=2.0, k=20.0, c=0.2, kc=5.0, x0=0.0, v0=0.0)
STEPS = (0.04, 0.02, 0.01)


def _oscillator(h: float, algorithm, stop: float = 2.0, multiple2: int = 1) -> System:
    s = System(stop_time=stop, macro_step=h, algorithm=algorithm, name="oscillator")
    s.add("mass1", model="CoupledMass", parameters=M1)
    s.add("mass2", model="CoupledMass", parameters=M2, step_multiple=multiple2)
    s.connect("mass1.x", "mass2.x_other")
    s.connect("mass2.x", "mass1.x_other")
    return s


def _run(system: System, master: str = "inprocess"):
    with system.build(master) as ex:
        return ex.run()


def _error(h: float, algorithm, multiple2: int = 1) -> float:
    r = _run(_oscillator(h, algorithm, multiple2=multiple2))
    exact = two_mass_exact(r.time, M1["m"], M1["k"], M1["c"], M2["m"], M2["k"], M2["c"], M1["kc"],
                           [M1["x0"], M1["v0"], M2["x0"], M2["v0"]])
    return float(np.max(np.abs(r.column("mass1.x") - exact[:, 0])))


def _orders(algorithm_of, multiple2: int = 1) -> np.ndarray:
    e = np.array([_error(h, algorithm_of(), multiple2) for h in STEPS])
    return np.log2(e[:-1] / e[1:])


# ------------------------------------------------------------------ the arithmetic
_coef = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(c=st.lists(_coef, min_size=3, max_size=3),
       nodes=st.lists(st.integers(-12, 2), min_size=3, max_size=3, unique=True),
       steps=st.integers(1, 10), degree=st.integers(0, 2))
def test_polynomials_of_the_samples_degree_are_reproduced(c, nodes, steps, degree):
    """Samples of a polynomial of degree <= their number - 1: value, derivatives and mean are its own."""
    nodes = sorted(nodes, reverse=True)[:degree + 1]
    coef = np.array(c[:degree + 1] + [0.0] * (2 - degree))
    h = 0.125

    def p(s):  # in base steps
        return coef[0] + coef[1] * s + coef[2] * s * s
    samples = [(k, np.array([p(k)])) for k in nodes]
    value, d1, d2 = taylor_at_start(samples, h, 2)
    scale = 1.0 + np.abs(coef).sum() * 150.0
    assert value[0] == pytest.approx(coef[0], abs=1e-9 * scale)
    assert d1[0] * h == pytest.approx(coef[1], abs=1e-9 * scale)
    assert d2[0] * h * h == pytest.approx(2.0 * coef[2], abs=1e-9 * scale)
    mean = coef[0] + coef[1] * steps / 2.0 + coef[2] * steps * steps / 3.0
    assert step_mean(samples, steps)[0] == pytest.approx(mean, abs=1e-9 * scale * steps * steps)


@settings(max_examples=40, deadline=None)
@given(x=st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=3, max_size=3))
def test_equally_spaced_samples_give_the_closed_forms(x):
    """Jacobi's samples at t_n, t_n-1, t_n-2: the formulas of the module docstring."""
    x0, x1, x2 = (np.array([v]) for v in x)
    h = 0.01
    lin = [(0, x0), (-1, x1)]
    assert step_mean(lin, 1)[0] == (x0 + (x0 - x1) / 2.0)[0]  # bit for bit: the midpoint value
    value, d1 = taylor_at_start(lin, h, 1)
    assert value[0] == x0[0] and d1[0] == ((x0 - x1) / h)[0]
    quad = lin + [(-2, x2)]
    ab3 = (23.0 * x0 - 16.0 * x1 + 5.0 * x2) / 12.0  # Adams-Bashforth 3
    assert step_mean(quad, 1)[0] == pytest.approx(ab3[0], abs=1e-12 * (1 + np.abs(x).max()))
    value, d1, d2 = taylor_at_start(quad, h, 2)
    assert value[0] == x0[0]
    assert d2[0] == pytest.approx(((x0 - 2 * x1 + x2) / h**2)[0], abs=1e-9 * (1 + np.abs(x).max()) / h**2)
    assert d1[0] == pytest.approx(((3 * x0 - 4 * x1 + x2) / (2 * h))[0], abs=1e-9 * (1 + np.abs(x).max()) / h)
    # Gauss-Seidel's forward samples t_n+1, t_n: the trapezoid mean
    assert step_mean([(1, x1), (0, x0)], 1)[0] == pytest.approx(((x0 + x1) / 2)[0], abs=1e-12 * (1 + np.abs(x).max()))


def test_newton_coefficients_of_unequal_nodes():
    """Divided differences for nodes 2, -1, -5 (a multi-rate source's samples) of s^2 - 3 s + 1."""
    samples = [(k, np.array([k * k - 3.0 * k + 1.0])) for k in (2, -1, -5)]
    c, nodes = newton_coefficients(samples)
    assert nodes == [2.0, -1.0]
    assert c[0][0] == -1.0 and c[1][0] == pytest.approx(-2.0) and c[2][0] == pytest.approx(1.0)


# ------------------------------------------------------------------ observed orders
@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
def test_constant_is_first_order(cls):
    orders = _orders(lambda: cls(extrapolation="constant"))
    assert np.all((orders > 0.9) & (orders < 1.1)), orders


@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
@pytest.mark.parametrize("derivatives", [True, False])
def test_linear_is_second_order_with_and_without_input_derivatives(cls, derivatives):
    orders = _orders(lambda: cls(extrapolation="linear", input_derivatives=derivatives))
    assert np.all((orders > 1.9) & (orders < 2.15)), orders


@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
def test_quadratic_is_third_order_with_input_derivatives_and_second_with_held_means(cls):
    with_d = _orders(lambda: cls(extrapolation="quadratic"))
    held = _orders(lambda: cls(extrapolation="quadratic", input_derivatives=False))
    assert np.all((with_d > 2.9) & (with_d < 3.1)), with_d
    assert np.all((held > 1.8) & (held < 2.4)), held


@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
def test_linear_is_second_order_with_a_multirate_slave(cls):
    """mass2 steps every 2 base steps: its samples are 2 apart, mass1 extrapolates them over each step."""
    orders = _orders(lambda: cls(extrapolation="linear"), multiple2=2)
    assert np.all((orders > 1.9) & (orders < 2.15)), orders


def test_the_first_step_of_a_linear_run_is_the_held_one():
    """One sample at the start: the polynomial is the constant, as zero-order hold."""
    a = _run(_oscillator(0.01, Jacobi(extrapolation="linear"), stop=0.01))
    b = _run(_oscillator(0.01, Jacobi(), stop=0.01))
    assert np.array_equal(a.values, b.values)


# ------------------------------------------------------------------ FMU master = in-process master
@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
@pytest.mark.parametrize("extrapolation", ["linear", "quadratic"])
def test_fmu_master_equals_inprocess_held_means_bit_for_bit(cls, extrapolation):
    """Our FMUs (our own binary) take the input derivatives the extrapolation gives
    (fmi2SetRealInputDerivatives, orders 1 and 2): the same as the in-process master, bit for bit;
    the held-mean path (input_derivatives=False) is another run."""
    fmu = _run(_oscillator(0.01, cls(extrapolation=extrapolation), stop=0.5), "fmu")
    ref = _run(_oscillator(0.01, cls(extrapolation=extrapolation), stop=0.5))
    assert sorted(fmu.stats["input_derivatives_to"]) == sorted(ref.stats["input_derivatives_to"]) \
        == ["mass1", "mass2"]
    assert np.array_equal(fmu.values, ref.values)
    assert fmu.columns == ref.columns
    held = _run(_oscillator(0.01, cls(extrapolation=extrapolation, input_derivatives=False), stop=0.5))
    assert not np.array_equal(held.values, ref.values)


def test_inprocess_components_get_the_derivatives():
    r = _run(_oscillator(0.01, GaussSeidel(extrapolation="quadratic"), stop=0.05))
    assert sorted(r.stats["input_derivatives_to"]) == ["mass1", "mass2"]
    assert r.stats["extrapolation"] == "quadratic"


# ------------------------------------------------------------------ what is held
def test_a_held_input_sees_the_newest_value():
    """hold = ['mass2.x_other']: mass2's input is the zero-order hold one; mass1's is extrapolated."""
    s = _oscillator(0.01, Jacobi(extrapolation="linear", hold=["mass2.x_other"]), stop=0.3)
    r = _run(s)
    assert r.stats["held_links"] == ["mass1.x -> mass2.x_other"]
    seen = []

    class Spy(CoupledMass):
        def on_step(self, t, h):
            seen.append((self["x_other"], self.has_input_derivatives))
            super().on_step(t, h)
    s2 = System(stop_time=0.3, macro_step=0.01, algorithm=Jacobi(extrapolation="linear", hold=["mass2.x_other"]))
    s2.add("mass1", model="CoupledMass", parameters=M1)
    s2.add("mass2", component=Spy(**M2))
    s2.connect("mass1.x", "mass2.x_other")
    s2.connect("mass2.x", "mass1.x_other")
    r2 = _run(s2)
    assert np.array_equal(r2.column("mass1.x"), r.column("mass1.x"))
    x1 = r2.column("mass1.x")
    assert [v for v, _ in seen] == list(x1[:-1])  # the value at t_n, held
    assert not any(d for _, d in seen)


def test_hold_naming_an_unknown_port_is_one_line():
    with pytest.raises(ConfigurationError) as e:
        _run(_oscillator(0.01, GaussSeidel(extrapolation="linear", hold=["mass1.nope"]), stop=0.02))
    assert "mass1 has no port 'nope'" in str(e.value) and "\n" not in str(e.value)


def test_hold_naming_an_unknown_member_is_refused_at_build():
    with pytest.raises(ConfigurationError) as e:
        _oscillator(0.01, Jacobi(extrapolation="linear", hold=["ghost.x"])).build("inprocess")
    assert "'ghost.x' names no member" in str(e.value)


@pytest.mark.parametrize("kwargs, text", [
    ({"extrapolation": "cubic"}, "extrapolation = 'cubic': expected one of 'constant', 'linear', 'quadratic'"),
    ({"input_derivatives": "yes"}, "input_derivatives = 'yes': expected true or false"),
    ({"hold": "mass1.x"}, "hold = 'mass1.x': expected a list of 'component.port' names"),
])
@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
def test_bad_settings_are_one_line_errors(cls, kwargs, text):
    with pytest.raises(ConfigurationError) as e:
        cls(**kwargs)
    assert text in str(e.value) and cls.name in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
def test_an_extrapolating_object_holds_configuration_only(cls):
    """The samples live in the run's closure: one object runs a system twice, and two builds stepping in turn."""
    alg = cls(extrapolation="quadratic", hold=["mass1.x"])
    before = dict(vars(alg))
    first = _run(_oscillator(0.01, alg, stop=0.2))
    a, b = _oscillator(0.01, alg, stop=0.2).build("inprocess"), _oscillator(0.01, alg, stop=0.2).build("inprocess")
    rows: dict[str, list] = {"a": [], "b": []}
    with a, b:
        for n in range(0, 20, 5):
            for key, ex in (("a", a), ("b", b)):
                r = ex.run(until_step=n + 5)
                rows[key].append(r.values if n == 0 else r.values[1:])  # a later run repeats its first row
    second = _run(_oscillator(0.01, alg, stop=0.2))
    assert np.array_equal(first.values, second.values)
    assert np.array_equal(np.vstack(rows["a"]), first.values) and np.array_equal(np.vstack(rows["b"]), first.values)
    assert vars(alg) == before


# ------------------------------------------------------------------ the paper's system
def _paper(algorithm, stop: float = 0.03) -> System:
    from pathlib import Path

    s = System.from_toml(Path(__file__).resolve().parent.parent / "examples" / "paper" / "paper.toml")
    s.stop_time, s.algorithm, s.order = stop, algorithm, None
    return s


@pytest.mark.parametrize("cls", [Jacobi, GaussSeidel])
def test_paper_fmu_master_equals_inprocess_held_means_and_the_sampled_torque_is_held(cls):
    """The paper's four FMUs with linear extrapolation equal the in-process master bit for bit, the input
    derivatives included (our FMUs declare canInterpolateInputs, fmi2SetRealInputDerivatives); the
    controller's torque (a sampled-data law, variability discrete) is never extrapolated."""
    order = {"order": ["controller", "thermal", "structure", "attitude"]} if cls is GaussSeidel else {}
    fmu = _run(_paper(cls(extrapolation="linear", **order)), "fmu")
    ref = _run(_paper(cls(extrapolation="linear", **order)))
    assert np.array_equal(fmu.values, ref.values) and fmu.columns == ref.columns
    assert fmu.stats["held_links"] == ["controller.Tc -> attitude.Tc"] == ref.stats["held_links"]
    assert sorted(fmu.stats["input_derivatives_to"]) == sorted(ref.stats["input_derivatives_to"]) \
        == ["attitude", "structure", "thermal"]
    held = _run(_paper(cls(extrapolation="linear", input_derivatives=False, **order)))
    assert not np.array_equal(held.values, ref.values)   # the derivatives reach the components


def test_held_outputs_are_discrete_in_process_as_in_the_fmu():
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave
    from cosim.slaves.inprocess import InProcessSlave
    from components.controller import SlidingModeController

    fmu = FMUSlave("c", fmu_for("SlidingModeController"))
    inp = InProcessSlave("c", SlidingModeController())
    for name, v in fmu.variables.items():
        if v.causality == "output":
            assert inp.variables[name].variability == ("discrete" if v.variability == "discrete" else None)
    assert fmu.variables["Tc[1]"].variability == "discrete" and fmu.variables["w_cmd[2]"].variability == "discrete"


def test_a_held_output_that_is_no_output_is_refused():
    from components.errors import ComponentError

    class Odd(CoupledMass):
        held_outputs = frozenset({"x_other", "nope"})
    with pytest.raises(ComponentError) as e:
        Odd()
    assert "held_outputs 'nope', 'x_other' are not output ports" in str(e.value)
