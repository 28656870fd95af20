"""Initialisation of cycles: the fixed-point sweep of a cycle's inputs in Initialization Mode.

``initialization.cycles = "sweep"`` (cosim/core/initialisation.py) against analytic fixed
points, through both masters (in process, FMI 2.0 and FMI 3.0 FMUs built from the same
component) bit for bit; the spacecraft's structure-attitude cycle started consistent (the
structure's first ``D`` from the attitude's ``w0``), and what that does to the observed order of
the implicit algorithm with the linear waveform; the default unchanged; a cycle that does not
converge; a slave whose outputs do not follow its inputs in Initialization Mode.
"""

from __future__ import annotations

import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.algorithms.ordering import cycle_groups, graph_order
from cosim.core.exchange import Link
from cosim.core.execution import Member
from cosim.core.initialisation import Initialization
from cosim.errors import ConfigurationError
from cosim.slaves.inprocess import InProcessSlave
from cosim.system.system import System

AFFINE = '''
"""y = a u + b, in Initialization Mode and after every step (an algebraic map; tests only)."""
from components.base import Component, input_port, output_port, parameter


class Affine(Component):
    """An affine map of its input."""

    model_name = "Affine"

    def declare_ports(self):
        return [parameter("a", 0.5, "1", "gain"), parameter("b", 1.0, "m", "offset"),
                input_port("u", "m", "input"), output_port("y", "m", "output")]

    def on_initialize(self, t0):
        self["y"] = self["a"] * self["u"] + self["b"]

    def on_step(self, t, h):
        self["y"] = self["a"] * self["u"] + self["b"]
'''


@pytest.fixture(scope="module")
def affine(tmp_path_factory):
    """The Affine class, from a package on the import path (so it can be built into FMUs)."""
    site = tmp_path_factory.mktemp("site")
    (site / "affinepkg").mkdir()
    (site / "affinepkg" / "__init__.py").write_text('"""Test package."""\n')
    (site / "affinepkg" / "affine.py").write_text(textwrap.dedent(AFFINE))
    sys.path.insert(0, str(site))
    import affinepkg.affine

    yield affinepkg.affine.Affine
    sys.path.remove(str(site))
    for name in [m for m in sys.modules if m.split(".")[0] == "affinepkg"]:
        del sys.modules[name]


A, B, C, D = 0.6, 1.5, -0.8, 0.25  # |a c| < 1: the sweep contracts


def _pair(members, **init) -> System:
    """``one.y -> two.u``, ``two.y -> one.u``: ``y1 = a y2 + b``, ``y2 = c y1 + d``."""
    s = System(stop_time=0.02, macro_step=0.01, initialization=init or None)
    for name, kind, value in members:
        s.add(name, **{kind: value})
    s.connect("one.y", "two.u").connect("two.y", "one.u")
    return s


def _initial_outputs(s: System, master: str = "inprocess") -> tuple[np.ndarray, dict]:
    with s.build(master) as ex:
        ex.start()
        y = np.array([ex.slaves[n].reader(["y"])()[0] for n in ("one", "two")])
        return y, dict(ex._stats)


def test_two_member_algebraic_cycle_is_initialised_to_its_fixed_point(affine):
    """The fixed point ``y1 = (a d + b) / (1 - a c)``, ``y2 = c y1 + d``, to the tolerance; sequentially the
    first member starts from its input's start value 0 instead (``y1 = b``)."""
    def system(**init):
        return _pair([("one", "component", affine(a=A, b=B)), ("two", "component", affine(a=C, b=D))], **init)

    y1 = (A * D + B) / (1 - A * C)
    want = np.array([y1, C * y1 + D])
    got, stats = _initial_outputs(system(cycles="sweep", tolerance=1e-14))
    np.testing.assert_allclose(got, want, rtol=1e-13)
    (cycle,) = stats["initialization"]["cycles"]
    assert cycle["members"] == ["one", "two"] and cycle["converged"] and 3 <= cycle["sweeps"] <= 60
    seq, seq_stats = _initial_outputs(system())
    assert seq[0] == B and seq[1] == C * B + D and "initialization" not in seq_stats


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_sweep_through_fmus_equals_in_process_bit_for_bit(affine, tmp_path, fmi):
    """The same cycle with both members FMUs (FMI 2.0 or 3.0) of the same component: outputs computed
    on a get in Initialization Mode, identical values; also a mixed pair (one FMU, one in process) and
    the FMUs in worker processes."""
    from fmus.adapter import build_fmu

    fmu = build_fmu(affine, tmp_path, fmi=fmi)
    params = ({"a": A, "b": B}, {"a": C, "b": D})
    inproc, _ = _initial_outputs(_pair([(n, "component", affine(**p)) for n, p in zip(("one", "two"), params)],
                                       cycles="sweep"))
    s = _pair([(n, "fmu", fmu) for n in ("one", "two")], cycles="sweep")
    for n, p in zip(("one", "two"), params):
        s.components[n].parameters.update(p)
    both, _ = _initial_outputs(s)
    mixed = _pair([("one", "fmu", fmu), ("two", "component", affine(**params[1]))], cycles="sweep")
    mixed.components["one"].parameters.update(params[0])
    half, _ = _initial_outputs(mixed)
    s.isolate = True  # each FMU in a worker process: its reads in Initialization Mode forwarded there
    isolated, _ = _initial_outputs(s)
    np.testing.assert_array_equal(both, inproc)
    np.testing.assert_array_equal(half, inproc)
    np.testing.assert_array_equal(isolated, inproc)


def test_a_cycle_that_does_not_converge_is_one_line_naming_it_or_a_warning(affine):
    """``|a c| = 4``: the sweep diverges. Default: a one-line ConfigurationError naming the cycle and its worst
    link; ``on_nonconvergence = "warn"``: a RuntimeWarning with that line, the run starts and is counted."""
    def system(**init):
        return _pair([("one", "component", affine(a=2.0, b=1.0)), ("two", "component", affine(a=2.0, b=0.0))],
                     cycles="sweep", max_sweeps=8, **init)

    with pytest.raises(ConfigurationError) as err:
        system().build("inprocess").start()
    msg = str(err.value)
    assert "\n" not in msg and "the cycle of one, two did not converge in 8 sweeps" in msg
    assert "worst link" in msg and "max_sweeps" in msg
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with system(on_nonconvergence="warn").build("inprocess") as ex:
            r = ex.run()
    assert [w.category for w in caught] == [RuntimeWarning] and "did not converge" in str(caught[0].message)
    assert r.stats["initialization"]["cycles"][0]["converged"] is False and r.steps == 2


class _Foreign(InProcessSlave):
    """An in-process slave that, like an FMU computing its outputs only on leaving Initialization
    Mode, does not update them when read there (the slave contract's default :meth:`initial_reader`)."""

    def initial_reader(self, scalars):
        return self.reader(scalars)


class _ForeignResolver:
    """Component objects as :class:`_Foreign` slaves."""

    def resolve(self, spec, master, fmu_dir):
        return Member(_Foreign(spec.name, spec.instance), spec.step_multiple, dict(spec.parameters))


def test_a_slave_whose_outputs_do_not_follow_its_inputs_in_initialization_mode_converges_at_once(affine):
    """Its outputs stay what they were (start values 0): the second sweep moves the same values and stops;
    each leaves initialised from the zero it was given."""
    s = _pair([("one", "component", affine(a=A, b=B)), ("two", "component", affine(a=C, b=D))], cycles="sweep")
    with s.build("inprocess", resolvers=[_ForeignResolver()]) as ex:
        ex.start()
        (cycle,) = ex._stats["initialization"]["cycles"]
        y = [ex.slaves[n].reader(["y"])()[0] for n in ("one", "two")]
    assert cycle["converged"] and cycle["sweeps"] == 2
    assert y == [B, D]


def test_options_are_checked_in_one_message():
    s = System(initialization={"cycles": "both", "tolerance": -1, "max_sweeps": 1, "on_nonconvergence": "x"})
    s.add("m", model="CoupledMass")
    with pytest.raises(ConfigurationError) as err:
        s.build("inprocess")
    msg = str(err.value)
    assert "4 problems" in msg and "initialization.cycles = 'both'" in msg and "initialization.tolerance" in msg \
        and "initialization.max_sweeps = 1" in msg and "initialization.on_nonconvergence" in msg
    with pytest.raises(ConfigurationError, match="unknown option.*'sweeps'"):
        Initialization.of({"sweeps": 3})
    assert Initialization.of(None) == Initialization() and Initialization().cycles == "sequential"


def test_the_system_file_table_and_the_command_line(tmp_path):
    """``[initialization]`` in a system file, ``--set initialization.cycles=sweep`` on the command line."""
    from cosim.cli.main import main

    toml = (Path(__file__).parent.parent / "examples" / "oscillator.toml").read_text()
    path = tmp_path / "osc.toml"
    path.write_text(toml + '\n[initialization]\ncycles = "sweep"\nmax_sweeps = 7\n')
    s = System.from_toml(path)
    assert s.initialization == {"cycles": "sweep", "max_sweeps": 7}
    path.write_text(toml + '\n[initialization]\ncycles = "sweeps"\n')
    with pytest.raises(ConfigurationError, match="initialization.cycles = 'sweeps'"):
        System.from_toml(path).build("inprocess")
    out = tmp_path / "o.csv"
    assert main(["run", str(tmp_path / "osc.toml"), "--master", "inprocess", "--stop-time", "0.01",
                 "--set", "initialization.cycles=sequential", "--csv", str(out)]) == 0
    assert out.exists()


# --------------------------------------------------------------------------- the spacecraft
W0 = [0.001, -0.002, 0.0015]  # examples/orbit/tumble.toml's attitude.w0 (rad/s)


def _tumble(h: float = 0.1, stop: float = 0.2, cycles: str | None = None, free: bool = False,
            structure_w=None) -> System:
    s = System.from_toml(Path(__file__).parent.parent / "examples" / "orbit" / "tumble.toml")
    s.stop_time, s.macro_step, s.record_every = stop, h, 1
    s.initialization = None if cycles is None else {"cycles": cycles}
    assert s.components["attitude"].parameters["w0"] == W0
    # point values (the file exchanges step means, which a linear waveform must hold: docs/cosim.md)
    for comp in ("structure", "attitude"):
        s.components[comp].parameters["exchange"] = "end"
    if free:  # the controller's gains at 1e-12: no sampled torque steps (they cap the order at 1)
        s.components["controller"].parameters.update(Kp=[1e-12] * 3, Kd=[1e-12] * 3, Ki=[1e-12] * 3)
    if structure_w is not None:
        s.components["structure"].parameters["w"] = structure_w
    return s


def _initial(s: System, master: str, ports: dict[str, str]) -> dict[str, np.ndarray]:
    with s.build(master) as ex:
        ex.start()
        return {f"{m}.{p}": ex.slaves[m].reader(list(ex.slaves[m].ports[p].scalars))() for m, p in ports.items()}


def test_tumble_structure_starts_from_the_attitudes_initial_rate():
    """The structure's initial D is eq. (24) at eta = eta' = 0 with the centrifugal load of attitude.w0
    (alpha_T = 0: no thermal load), computed here from the structure's coupled modes; the sequential
    start gives D = 0 (from the start value w = 0); the sweep equals giving the structure w = w0 by hand,
    bit for bit, and the FMU master equals the in-process one bit for bit."""
    from components.structure.component import StructureModal

    ports = {"structure": "D", "attitude": "w_dot"}
    sweep = _initial(_tumble(cycles="sweep"), "inprocess", ports)
    seq = _initial(_tumble(), "inprocess", ports)
    by_hand = _initial(_tumble(structure_w=W0), "inprocess", ports)
    fmu = _initial(_tumble(cycles="sweep"), "fmu", ports)
    s = _tumble()
    c = StructureModal(**s.components["structure"].parameters)
    c.initialize(0.0)
    cm, w = c.modes, np.array(W0)
    want = -np.asarray(cm.delta).T @ np.einsum("mjk,j,k->m", np.asarray(cm.Q_centrifugal), w, w)
    assert np.abs(want).max() > 1e-4  # the test would prove nothing for a vanishing load
    np.testing.assert_allclose(sweep["structure.D"], want, rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(seq["structure.D"], np.zeros(3))
    for k in sweep:
        np.testing.assert_array_equal(sweep[k], by_hand[k])
        np.testing.assert_array_equal(fmu[k], sweep[k])


def test_tumble_runs_fmu_equal_to_in_process_with_the_sweep():
    """A few macro steps of the whole tumble (orbit, thermal, structure, attitude, PD controller, wheels)."""
    runs = {}
    for master in ("inprocess", "fmu"):
        with _tumble(stop=0.3, cycles="sweep").build(master) as ex:
            runs[master] = ex.run()
    assert runs["fmu"].columns == runs["inprocess"].columns
    np.testing.assert_array_equal(runs["fmu"].values, runs["inprocess"].values)
    assert runs["fmu"].stats == runs["inprocess"].stats


def _final_rate(h: float, cycles: str | None) -> np.ndarray:
    s = _tumble(h=h, stop=2.0, cycles=cycles, free=True)
    s.algorithm, s.order, s.algorithm_options = "implicit", None, {"waveform": "linear"}
    with s.build("inprocess") as ex:
        r = ex.run()
    return np.array([r.column(f"attitude.w[{i}]")[-1] for i in (1, 2, 3)])


def test_implicit_linear_waveform_is_second_order_on_the_free_tumble_with_the_sweep():
    """The tumble with the controller's gains at 1e-12, implicit coupling with the linear waveform, error of
    attitude.w at 2 s against a 0.0125 s run, macro steps 0.2, 0.1, 0.05 s: with the sweep both observed orders
    are >= 1.8 (measured 1.90, 2.04); started sequentially (the structure's first D from w = 0) they are
    below 1 (0.68, 0.89)."""
    ref = _final_rate(0.0125, "sweep")
    sweep = [float(np.abs(_final_rate(h, "sweep") - ref).max()) for h in (0.2, 0.1, 0.05)]
    seq = [float(np.abs(_final_rate(h, None) - ref).max()) for h in (0.2, 0.1, 0.05)]
    orders = np.log2(np.array(sweep[:-1]) / np.array(sweep[1:]))
    assert orders.min() >= 1.8, (sweep, orders)
    assert np.log2(seq[0] / seq[1]) < 1.2 and seq[-1] > 100 * sweep[-1], (seq, sweep)


# --------------------------------------------------------------------------- the components
def _catalogued() -> list[str]:
    from cosim.registry import registry

    registry.load_plugins()
    return [n for n, e in registry.models.items() if not e.inprocess_only]


def _inputs(slave, seed: int) -> list[tuple[list[str], np.ndarray]]:
    """Every Real input with its start value plus a seeded perturbation."""
    rng = np.random.default_rng(seed)
    out = []
    for port in slave.ports.values():
        if port.causality == "input" and port.type == "Real":
            start = np.array([slave.variables[s].start or 0.0 for s in port.scalars], dtype=float)
            out.append((port.scalars, start + 1e-2 * np.maximum(1.0, np.abs(start))
                        * rng.standard_normal(len(start))))
    return out


@pytest.mark.parametrize("model", _catalogued())
def test_every_catalogued_component_computes_initial_outputs_from_the_inputs_set_idempotently(model):
    """In Initialization Mode: inputs A set, outputs read; inputs B set, outputs read; then leaving. The
    outputs read after B, and those after leaving, equal a fresh slave given B only (on_initialize is a
    function of the parameters and inputs: computing again changes nothing), in process and as an FMU,
    bit for bit between the two."""
    got = {}
    for master in ("inprocess", "fmu"):
        for case in ("A then B", "B"):
            s = System(stop_time=1.0, macro_step=0.01)
            s.add("c", model=model)
            with s.build(master) as ex:
                slave = ex.slaves["c"]
                outputs = [sc for p in slave.ports.values() if p.causality == "output" and p.type != "String"
                           for sc in p.scalars]
                read = slave.initial_reader(outputs)
                slave.setup(0.0, 1.0)
                slave.set_parameters(dict(ex.members["c"].parameters))
                slave.enter_initialization()
                if case == "A then B":
                    for scalars, v in _inputs(slave, 1):
                        slave.writer(scalars)(v)
                    first = read().copy()
                for scalars, v in _inputs(slave, 2):
                    slave.writer(scalars)(v)
                during = read().copy()
                slave.exit_initialization()
                got[master, case] = (during, slave.reader(outputs)())
                if case == "A then B" and model not in ("PDController", "SlidingModeController", "Wheels",
                                                        "SlewCommand", "Thermal"):
                    # outputs that depend on the inputs at all: B's differ from A's
                    assert not np.array_equal(first, during), model
    for master in ("inprocess", "fmu"):
        for k in (0, 1):
            np.testing.assert_array_equal(got[master, "A then B"][k], got[master, "B"][k], err_msg=f"{model} {master}")
    np.testing.assert_array_equal(got["fmu", "B"][0], got["inprocess", "B"][0], err_msg=model)
    np.testing.assert_array_equal(got["fmu", "B"][1], got["inprocess", "B"][1], err_msg=model)
    np.testing.assert_array_equal(got["inprocess", "B"][0], got["inprocess", "B"][1], err_msg=model)


# --------------------------------------------------------------------------- the order of cycles
@st.composite
def _graphs(draw):
    n = draw(st.integers(1, 7))
    names = [f"s{i}" for i in range(n)]
    edges = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=14))
    return names, [Link(names[a], (), names[b], ()) for a, b in edges]


def _reach(names, links):
    """Every slave reachable from each (itself included), by closure over the links."""
    r = {n: {n} for n in names}
    changed = True
    while changed:
        changed = False
        for link in links:
            for x in names:
                if link.source in r[x] and link.target not in r[x]:
                    r[x].add(link.target)
                    changed = True
    return r


@settings(max_examples=150, deadline=None)
@given(_graphs())
def test_cycle_groups_are_the_strongly_connected_components_sources_first(graph):
    names, links = graph
    groups = cycle_groups(names, links)
    assert sorted(n for g in groups for n in g) == sorted(names)
    reach = _reach(names, links)
    index = {n: k for k, g in enumerate(groups) for n in g}
    for a in names:
        for b in names:
            assert (index[a] == index[b]) == (b in reach[a] and a in reach[b])
    for link in links:
        assert index[link.source] <= index[link.target]
    order = graph_order(names, links)
    for g in groups:
        assert g == [n for n in order if n in g]
    if all(len(g) == 1 for g in groups):
        assert [g[0] for g in groups] == order
