"""Implicit coupling with rollback (cosim/algorithms/implicit.py).

The analytic case is the hybrid-coordinate split of the spacecraft reduced to one
axis and one mode: a rigid hub of effective inertia ``J_eff = J - delta^2`` and a
mode ``eta`` of the appendage, coupled through ``delta`` (paper eq. 22-24):

    J_eff w'  = D,                D = delta omega^2 eta            (the hub, eq. 24)
    eta'' + omega^2 eta = -delta w'                                 (the mode, eq. 23)

The hub takes the appendage's torque ``D`` and returns ``w'``; the mode takes
``w'`` and returns ``D``; each integrates its half exactly with its input held.
The modal inertia the hub feels through the interface, ``delta^2``, is eight
times its own ``J_eff`` (the spacecraft's pitch axis: 902.6 against 100.9 kg m^2):
an added-mass coupling. Monolithically ``eta`` oscillates at ``Omega = omega
sqrt(J / J_eff)`` and ``J w + delta eta'`` is conserved.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from components.base import Component, Range, input_port, output_port, parameter
from components.oscillator import two_mass_exact
from cosim.algorithms import GaussSeidel, Implicit, Jacobi
from cosim.algorithms.implicit import NotConvergedError
from cosim.errors import ConfigurationError
from cosim.registry import registry
from cosim.slaves.inprocess import InProcessSlave
from cosim.system.resolve import DEFAULT_RESOLVERS, ComponentResolver
from cosim.system.system import System

from tests.conftest import ROOT

OSCILLATOR = ROOT / "examples" / "oscillator.toml"
PAPER = ROOT / "examples" / "paper" / "paper.toml"

# the analytic case: delta^2 / J_eff = 8
J_EFF, DELTA, OMEGA = 1.0, math.sqrt(8.0), 1.0
W0, ETA0, ETA_DOT0 = 0.1, 0.0, 0.05


class Hub(Component):
    """Rigid hub ``J_eff w' = D`` with ``D`` held over the step (integrated exactly)."""

    model_name = "TestHub"

    def declare_ports(self):
        return [parameter("J_eff", 1.0, "kg.m2", "effective inertia", check=Range(0.0, None, lo_open=True)),
                parameter("w0", 0.0, "rad/s", "initial rate"),
                input_port("D", "N.m", "torque of the appendage on the hub"),
                output_port("w", "rad/s", "rate"),
                output_port("w_dot", "rad/s2", "acceleration with the held torque"),
                output_port("theta", "rad", "angle")]

    def on_initialize(self, t0):
        self.state = {"w": float(self["w0"]), "theta": 0.0}
        self._outputs()

    def on_step(self, t, h):
        a = self["D"] / self["J_eff"]
        st = self.state
        st["theta"] += st["w"] * h + 0.5 * a * h * h
        st["w"] += a * h
        self._outputs()

    def _outputs(self):
        self["w"], self["theta"] = self.state["w"], self.state["theta"]
        self["w_dot"] = self["D"] / self["J_eff"]


class Mode(Component):
    """One mode ``eta'' + omega^2 eta = -delta w'`` with ``w'`` held (exact); ``D = delta omega^2 eta``."""

    model_name = "TestMode"

    def declare_ports(self):
        return [parameter("omega", 1.0, "rad/s", "mode frequency", check=Range(0.0, None, lo_open=True)),
                parameter("delta", 1.0, "", "modal participation"),
                parameter("eta0", 0.0, "", "initial modal coordinate"),
                parameter("eta_dot0", 0.0, "", "initial modal rate"),
                input_port("w_dot", "rad/s2", "hub acceleration"),
                output_port("D", "N.m", "torque on the hub"),
                output_port("eta", "", "modal coordinate"),
                output_port("eta_dot", "", "modal rate")]

    def on_initialize(self, t0):
        self.state = {"y": np.array([self["eta0"], self["eta_dot0"]], dtype=float)}
        self._outputs()

    def on_step(self, t, h):
        w = self["omega"]
        p = -self["delta"] * self["w_dot"] / (w * w)  # the particular solution of the held forcing
        e, ed = self.state["y"]
        c, s = math.cos(w * h), math.sin(w * h)
        self.state["y"] = np.array([p + (e - p) * c + ed / w * s, -(e - p) * w * s + ed * c])
        self._outputs()

    def _outputs(self):
        e, ed = self.state["y"]
        self["eta"], self["eta_dot"] = e, ed
        self["D"] = self["delta"] * self["omega"] ** 2 * e


def monolithic(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The coupled solution in closed form: ``w(t)`` and ``eta(t)``."""
    Om = OMEGA * math.sqrt(1.0 + DELTA**2 / J_EFF)
    eta = ETA0 * np.cos(Om * t) + ETA_DOT0 / Om * np.sin(Om * t)
    integral = ETA0 * np.sin(Om * t) / Om + ETA_DOT0 * (1.0 - np.cos(Om * t)) / Om**2
    return W0 + DELTA * OMEGA**2 / J_EFF * integral, eta


def two_body(algorithm, h: float, stop: float, **build):
    """Run the hub and the mode; the result and the relative error of ``w`` against :func:`monolithic`."""
    s = System(stop_time=stop, macro_step=h)
    s.add("hub", component=Hub(J_eff=J_EFF, w0=W0))
    s.add("mode", component=Mode(omega=OMEGA, delta=DELTA, eta0=ETA0, eta_dot0=ETA_DOT0))
    s.connect("hub.w_dot", "mode.w_dot")
    s.connect("mode.D", "hub.D")
    s.algorithm = algorithm
    with s.build("inprocess", **build) as ex:
        r = ex.run(raise_errors=False)
    if not len(r.time):
        return r, math.inf
    col = {c: i for i, c in enumerate(r.columns)}
    w_ref, _ = monolithic(r.time)
    w = r.values[:, col["hub.w"]]
    with np.errstate(invalid="ignore", over="ignore"):
        err = float(np.max(np.abs(w - w_ref)) / np.max(np.abs(w_ref - W0)))
    return r, err if np.isfinite(err) else math.inf


def _order(errors: list[float]) -> float:
    return math.log2(errors[-2] / errors[-1])


# --------------------------------------------------------------------------- the analytic case
def test_explicit_coupling_diverges_where_implicit_is_stable():
    """At h = 0.4 s (Omega h = 1.2) Gauss-Seidel (mode first) and Jacobi amplify the modal exchange
    step after step; implicit coupling stays within the monolithic amplitude and converges in at
    most four iterations per step (IQN-ILS on a two-unknown linear problem)."""
    h, stop = 0.4, 40.0
    for explicit in (GaussSeidel(["mode", "hub"]), GaussSeidel(["hub", "mode"]), Jacobi()):
        _, err = two_body(explicit, h, stop)
        assert err > 1e3, (explicit, err)
    r, err = two_body(Implicit(), h, stop)
    assert r.error is None and r.stats["not_converged"] == 0 and r.stats["max_iterations_in_a_step"] <= 4
    col = r.columns.index("hub.w")
    w_ref, _ = monolithic(r.time)
    # the converged scheme dissipates (held end values): never above the exact amplitude
    assert np.max(np.abs(r.values[:, col] - W0)) <= np.max(np.abs(w_ref - W0))
    assert err < 1.0


def test_implicit_coupling_converges_to_the_monolithic_solution_at_first_order():
    """Held inputs (constant waveform): the converged scheme's error against the closed form
    halves with the step, order 1 (0.9 to 1.1 between the two finest steps)."""
    errs = [two_body(Implicit(), h, 4.0)[1] for h in (0.05, 0.025, 0.0125, 0.00625)]
    assert errs == sorted(errs, reverse=True)
    assert 0.9 <= _order(errs) <= 1.1
    assert errs[-1] < 0.02


def test_linear_waveform_is_second_order_with_the_step_mean_output_held():
    """``waveform = "linear"``: the hub gets the mean of the torque's two ends (the trapezoidal
    rule); its ``w_dot`` is evaluated with the held torque, a mean over the step, so it is listed in
    ``hold`` and the mode gets it held. Error order 2 (>= 1.9). Without ``hold`` the mode would get
    the mean of two step means, half a step late, and the order drops to about 1."""
    steps = (0.1, 0.05, 0.025)
    held = [two_body(Implicit(waveform="linear", hold=["hub.w_dot"]), h, 4.0)[1] for h in steps]
    assert _order(held) >= 1.9 and held[-1] < 3e-3
    lagged = [two_body(Implicit(waveform="linear"), h, 4.0)[1] for h in steps]
    assert _order(lagged) < 1.3 and lagged[-1] > 10 * held[-1]


def test_a_multi_rate_member_steps_only_when_due():
    """The mode stepping every 2 base steps: it steps in the iterations of the windows where it is
    due only; in the others its torque is the published (held) value and the window converges in
    one iteration, so the hub's steps exceed the mode's by the number of those windows."""
    s = System(stop_time=2.0, macro_step=0.05)
    s.add("hub", component=Hub(J_eff=J_EFF, w0=W0))
    s.add("mode", component=Mode(omega=OMEGA, delta=DELTA, eta0=ETA0, eta_dot0=ETA_DOT0), step_multiple=2)
    s.connect("hub.w_dot", "mode.w_dot")
    s.connect("mode.D", "hub.D")
    s.algorithm = Implicit()
    with s.build("inprocess") as ex:
        r = ex.run()
    st = r.stats
    assert st["macro_steps"] == 40 and st["not_converged"] == 0
    assert r.calls["hub"] == st["iterations"] and r.calls["hub"] - r.calls["mode"] == 20
    assert r.calls["mode"] > 20  # the due windows iterate


# --------------------------------------------------------------------------- equal to the monolithic step
def _oscillator(algorithm, stop: float = 2.0, h: float = 0.05, master: str = "inprocess"):
    s = System.from_toml(OSCILLATOR)
    s.stop_time, s.macro_step = stop, h
    s.algorithm, s.order = algorithm, None
    with s.build(master) as ex:
        return ex.run()


def _oscillator_recursion(h: float, n: int, waveform: str) -> np.ndarray:
    """The monolithic step of the same discretisation: ``[x1, v1, x2, v2]`` at every step.

    Each mass's own exact transition (``CoupledMass``: the augmented ``[x, v, u]`` exponential)
    gives ``y_i' = P_i y_i + g_i u_i``; implicit coupling at convergence has ``u_1 = x_2'`` and
    ``u_2 = x_1'`` (constant waveform) or the means ``(x_2 + x_2')/2``, ``(x_1 + x_1')/2``
    (linear), so each step is one 4x4 linear solve.
    """
    m1, k1, c1, m2, k2, c2, kc = 1.0, 10.0, 0.1, 2.0, 20.0, 0.2, 5.0
    blocks = []
    for m, k, c in ((m1, k1, c1), (m2, k2, c2)):
        a = np.array([[0.0, 1.0, 0.0], [-(k + kc) / m, -c / m, kc / m], [0.0, 0.0, 0.0]])
        F = expm(a * h)
        blocks.append((F[:2, :2], F[:2, 2]))
    (P1, g1), (P2, g2) = blocks
    beta = 1.0 if waveform == "constant" else 0.5
    # unknowns y' = [x1', v1', x2', v2']: y1' - beta g1 x2' = P1 y1 + (1 - beta) g1 x2, likewise
    M = np.eye(4)
    M[0:2, 2] -= beta * g1
    M[2:4, 0] -= beta * g2
    y = np.array([0.1, 0.0, 0.0, 0.0])
    out = [y]
    for _ in range(n):
        rhs = np.concatenate([P1 @ y[:2] + (1 - beta) * g1 * y[2], P2 @ y[2:] + (1 - beta) * g2 * y[0]])
        y = np.linalg.solve(M, rhs)
        out.append(y)
    return np.array(out)


@pytest.mark.parametrize("waveform", ["constant", "linear"])
def test_converged_implicit_step_equals_the_monolithic_step_of_the_same_discretisation(waveform):
    """What "equal" means: each mass is integrated exactly with its input held (constant) or with
    the mean of its input's two ends (linear); the converged implicit step solves both halves with
    the other's end-of-step value, which is one linear solve of the two halves together (the
    monolithic step of that discretisation, :func:`_oscillator_recursion`). The run matches it to
    1e-12 relative at every communication point, while both differ from the continuous solution by
    the coupling's discretisation error (first order held, second order linear), far above that."""
    h, stop = 0.05, 2.0
    # the recursion holds the step-midpoint value under the linear waveform: no input derivatives
    r = _oscillator(Implicit(coupling_tolerance=1e-14, waveform=waveform, input_derivatives=False), stop, h)
    col = {c: i for i, c in enumerate(r.columns)}
    got = r.values[:, [col["mass1.x"], col["mass1.v"], col["mass2.x"], col["mass2.v"]]]
    ref = _oscillator_recursion(h, round(stop / h), waveform)
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(got - ref)) <= 1e-12 * scale
    exact = two_mass_exact(r.time, 1.0, 10.0, 0.1, 2.0, 20.0, 0.2, 5.0, np.array([0.1, 0.0, 0.0, 0.0]))
    assert np.max(np.abs(ref - exact)) > 1e-5 * scale


def test_observed_orders_on_the_oscillator():
    """Against the closed form (components.oscillator.two_mass_exact): held inputs order 1, the
    linear waveform order 2 (the masses' outputs are states, values at the step's end)."""
    def error(waveform, h):
        r = _oscillator(Implicit(waveform=waveform), 2.0, h)
        col = {c: i for i, c in enumerate(r.columns)}
        got = r.values[:, [col["mass1.x"], col["mass1.v"], col["mass2.x"], col["mass2.v"]]]
        exact = two_mass_exact(r.time, 1.0, 10.0, 0.1, 2.0, 20.0, 0.2, 5.0, np.array([0.1, 0.0, 0.0, 0.0]))
        return float(np.max(np.abs(got - exact)))

    held = [error("constant", h) for h in (0.02, 0.01, 0.005)]
    linear = [error("linear", h) for h in (0.02, 0.01, 0.005)]
    assert 0.9 <= _order(held) <= 1.1
    assert _order(linear) >= 1.9


# --------------------------------------------------------------------------- FMU = in process
@pytest.mark.parametrize("options", [{}, {"waveform": "linear", "input_derivatives": False},
                                     {"scheme": "serial", "acceleration": "aitken"}],
                         ids=["iqn-ils", "linear", "serial-aitken"])
def test_fmu_master_equals_in_process_on_the_oscillator(options):
    """examples/oscillator.toml for 1 s: FMU states saved and restored every macro step, every
    recorded value and the iteration counts the same bit for bit."""
    fmu = _oscillator(Implicit(**options), 1.0, 1e-3, "fmu")
    inproc = _oscillator(Implicit(**options), 1.0, 1e-3, "inprocess")
    assert fmu.columns == inproc.columns
    np.testing.assert_array_equal(fmu.time, inproc.time)
    np.testing.assert_array_equal(fmu.values, inproc.values)
    assert fmu.stats == inproc.stats and fmu.stats["iterations"] > fmu.stats["macro_steps"]


def test_fmu_master_equals_in_process_on_the_paper_system():
    """The paper's system for 0.05 s (multi-rate thermal, sliding-mode controller): bit for bit."""
    def run(master):
        s = System.from_toml(PAPER)
        s.stop_time = 0.05
        s.algorithm, s.order = Implicit(), None
        with s.build(master) as ex:
            return ex.run()

    fmu, inproc = run("fmu"), run("inprocess")
    assert fmu.columns == inproc.columns
    np.testing.assert_array_equal(fmu.values, inproc.values)
    assert fmu.stats == inproc.stats and fmu.stats["not_converged"] == 0 and fmu.calls == inproc.calls


# --------------------------------------------------------------------------- rollback of every component
def _catalogued():
    registry.load_plugins()
    return [n for n, e in registry.models.items() if not e.inprocess_only]


def _drive(slave, rng: np.random.Generator) -> None:
    """Set every Real input to its start value plus a small seeded perturbation."""
    for name, port in slave.ports.items():
        if port.causality != "input" or port.type != "Real":
            continue
        start = np.array([slave.variables[s].start or 0.0 for s in port.scalars], dtype=float)
        slave.writer(port.scalars)(start + 1e-3 * np.maximum(1.0, np.abs(start)) * rng.standard_normal(len(start)))


def _rollback_case(model: str, master: str) -> None:
    s = System(stop_time=1.0, macro_step=0.01)
    s.add("c", model=model)
    with s.build(master) as ex:
        ex.start()
        slave = ex.slaves["c"]
        outputs = [sc for p in slave.ports.values() if p.causality == "output" and p.type != "String"
                   for sc in p.scalars]
        read = slave.reader(outputs)
        t, h = 0.0, 0.01
        rng = np.random.default_rng(7)
        for _ in range(3):  # away from the initial state
            _drive(slave, rng)
            slave.do_step(t, h)
            t += h
        snap = slave.get_state()
        at_snap = read().copy()
        seed = int(rng.integers(2**31))

        def steps():
            r = np.random.default_rng(seed)
            out = []
            for k in range(4):
                _drive(slave, r)
                slave.do_step(t + k * h, h)
                out.append(read())
            return np.array(out)

        first = steps()
        assert np.ptp(first, axis=0).any(), f"{model}: the outputs do not move; the test would prove nothing"
        slave.set_state(snap)
        np.testing.assert_array_equal(read(), at_snap, err_msg=f"{model} ({master}): outputs after set_state")
        np.testing.assert_array_equal(steps(), first, err_msg=f"{model} ({master})")
        slave.set_state(snap)
        np.testing.assert_array_equal(steps(), first, err_msg=f"{model} ({master}), restored twice")


@pytest.mark.parametrize("model", _catalogued())
def test_every_catalogued_component_rolls_back_bit_for_bit_in_process(model):
    """Stepped, saved, stepped with seeded inputs, restored, stepped again: the same outputs, twice."""
    _rollback_case(model, "inprocess")


@pytest.mark.parametrize("model", _catalogued())
def test_every_catalogued_component_rolls_back_bit_for_bit_as_fmu(model):
    """The same through the FMU's serialised state (fmi2GetFMUstate / fmi2SerializeFMUstate)."""
    _rollback_case(model, "fmu")


# --------------------------------------------------------------------------- reported as chosen
def test_a_step_that_does_not_converge_raises_one_line_naming_the_worst_coupling():
    r, _ = two_body(Implicit(max_iterations=1), 0.4, 0.8)
    s_err = r.error
    assert isinstance(s_err, NotConvergedError) and r.time.tolist() == [0.0]
    msg = str(s_err)
    assert "\n" not in msg
    assert msg.startswith("implicit coupling did not converge at t = 0 s in 1 iterations: worst coupling ")
    assert s_err.coupling in ("hub.w_dot -> mode.w_dot", "mode.D -> hub.D") and s_err.coupling in msg
    assert s_err.residual > 1e-10 and f"{s_err.residual:.3g}" in msg and s_err.time == 0.0
    assert "on_nonconvergence = \"accept\"" in msg


def test_a_step_that_does_not_converge_is_accepted_and_counted_when_chosen():
    r, _ = two_body(Implicit(max_iterations=2, on_nonconvergence="accept"), 0.4, 2.0)
    st = r.stats
    assert r.error is None and st["macro_steps"] == 5 and st["iterations"] == 10
    assert st["not_converged"] == 5 and st["worst_residual"] > 1e-10
    assert st["not_converged_first"].startswith("implicit coupling did not converge at t = 0 s in 2 iterations")
    ok, _ = two_body(Implicit(), 0.4, 2.0)
    assert ok.stats["not_converged"] == 0 and ok.stats["worst_residual"] <= 1e-10
    assert "not_converged_first" not in ok.stats


# --------------------------------------------------------------------------- refusals
class _NoState(InProcessSlave):
    @property
    def can_get_set_state(self) -> bool:
        return False


class _NoStateResolver(ComponentResolver):
    """Component objects as slaves that cannot save their state (an FMU without state get/set)."""

    def resolve(self, spec, master, fmu_dir):
        m = super().resolve(spec, master, fmu_dir)
        if m is not None and spec.name == "mode":
            m.slave.__class__ = _NoState
        return m


def test_a_member_that_cannot_save_its_state_is_refused_in_one_line():
    r, _ = two_body(Implicit(), 0.1, 0.2, resolvers=[_NoStateResolver(), *DEFAULT_RESOLVERS])
    assert isinstance(r.error, ConfigurationError)
    msg = str(r.error)
    assert "\n" not in msg and msg.startswith("algorithm 'implicit': mode cannot save and restore its state")
    ok, _ = two_body(GaussSeidel(), 0.1, 0.2, resolvers=[_NoStateResolver(), *DEFAULT_RESOLVERS])
    assert ok.error is None


@pytest.mark.parametrize("options, text", [
    ({"coupling_tolerance": 0.0}, "coupling_tolerance must be a number in (0, 1], got 0.0"),
    ({"max_iterations": 0}, "max_iterations must be a whole number >= 1, got 0"),
    ({"acceleration": "broyden"}, "acceleration must be one of 'none', 'constant', 'aitken', 'iqn-ils', got 'broyden'"),
    ({"reuse": -1}, "reuse must be a whole number >= 0, got -1"),
    ({"on_nonconvergence": "warn"}, "on_nonconvergence must be one of 'error', 'accept', got 'warn'"),
    ({"waveform": "cubic"}, "waveform must be one of 'constant', 'linear', got 'cubic'"),
    ({"initial_omega": 1.5}, "initial_omega must be a number in (0, 1], got 1.5"),
    ({"filter_eps": 1.0}, "filter_eps must be below 1, got 1.0"),
    ({"scheme": "staggered"}, "scheme must be one of 'parallel', 'serial', got 'staggered'"),
    ({"hold": "hub.w_dot"}, "hold must be a list of 'component.port' outputs, got 'hub.w_dot'"),
])
def test_options_are_checked_in_one_line(options, text):
    with pytest.raises(ConfigurationError) as exc:
        Implicit(**options)
    assert str(exc.value) == f"algorithm 'implicit': {text}"


def test_two_bad_options_in_one_message():
    with pytest.raises(ConfigurationError, match="2 problems: max_iterations .*; waveform "):
        Implicit(max_iterations=0, waveform="cubic")


def test_hold_naming_an_unknown_component_or_port_is_refused():
    s = System(stop_time=0.2, macro_step=0.1)
    s.add("hub", component=Hub())
    s.add("mode", component=Mode())
    s.connect("hub.w_dot", "mode.w_dot")
    s.connect("mode.D", "hub.D")
    s.algorithm = Implicit(hold=["rotor.w_dot"])
    with pytest.raises(ConfigurationError, match=r"hold names unknown component\(s\) in \['rotor.w_dot'\]"):
        s.build("inprocess")
    s.algorithm = Implicit(hold=["hub.D"])
    with s.build("inprocess") as ex:
        r = ex.run(raise_errors=False)
    assert str(r.error) == "algorithm 'implicit': hold: hub.D is not an output; outputs of hub are: w, w_dot, theta"


def test_registered_by_name_and_one_object_runs_two_systems():
    """``algorithm = "implicit"`` resolves; the object holds configuration only."""
    assert registry.algorithms["implicit"] is Implicit
    alg = Implicit()
    before = dict(vars(alg))
    a, _ = two_body(alg, 0.1, 0.5)
    b = _oscillator(alg, 0.5, 0.05)
    c, _ = two_body(alg, 0.1, 0.5)
    np.testing.assert_array_equal(a.values, c.values)
    assert a.stats == c.stats and b.stats["macro_steps"] == 10 and vars(alg) == before
