"""The master's fast paths give the values of the generic ones, bit for bit; the algorithm contract holds.

* in-process readers (slices, reused transfer buffers) against an independent
  gather of the port values;
* a direct port-to-port transfer against the master's read-then-write;
* the built-in algorithms against plugin algorithms written from the contract's
  rules alone (:mod:`cosim.algorithms.base`), and with direct transfers
  switched off;
* an algorithm that re-steps every macro step from a snapshot (rule 8) against
  the same algorithm stepping once;
* an algorithm object shared by two builds stepping in turn, and one running
  two different systems.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.base import Component, element_name, input_port, output_port, split_element
from cosim.algorithms import Algorithm, GaussSeidel
from cosim.slaves.inprocess import InProcessSlave
from cosim.system.system import System

from pathlib import Path

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper" / "paper.toml"


class Source(Component):
    """Outputs of every shape the readers handle: vectors, a scalar, an Integer vector."""

    model_name = "Source"

    def declare_ports(self):
        return [output_port("a", size=5), output_port("c"), output_port("b", size=3),
                output_port("k", type="Integer", size=2)]

    def on_step(self, t, h):
        pass


class Target(Component):
    """Inputs to move values into."""

    model_name = "Target"

    def declare_ports(self):
        return [input_port("x", size=5), input_port("z"), input_port("y", size=3), output_port("o")]

    def on_step(self, t, h):
        pass


def _pair(values: np.ndarray) -> tuple[InProcessSlave, InProcessSlave]:
    src, dst = InProcessSlave("src", Source()), InProcessSlave("dst", Target())
    src.component.initialize(0.0)
    dst.component.initialize(0.0)
    c = src.component
    c.put("a", values[:5].copy())
    c.put("c", float(values[5]))
    c.put("b", values[6:9].copy())
    c.put("k", np.array([3, -7], dtype=np.int64))
    return src, dst


def _gathered(comp: Component, scalars: list[str]) -> np.ndarray:
    """The values of ``scalars`` one by one, from the component's public ``get``."""
    out = []
    for s in scalars:
        base, i = split_element(s)
        out.append(float(comp.get(base)[i - 1]) if i is not None else float(comp.get(s)))
    return np.array(out)


SOURCE_SCALARS = [element_name("a", i) for i in range(1, 6)] + ["c"] + \
    [element_name("b", i) for i in range(1, 4)] + [element_name("k", i) for i in range(1, 3)]
TARGET_SCALARS = [element_name("x", i) for i in range(1, 6)] + ["z"] + [element_name("y", i) for i in range(1, 4)]
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
values9 = st.lists(finite, min_size=9, max_size=9).map(np.array)


@settings(max_examples=150, deadline=None)
@given(values9, st.lists(st.sampled_from(SOURCE_SCALARS), min_size=1, max_size=14))
def test_inprocess_readers_match_the_port_values(values, scalars):
    src, _ = _pair(values)
    want = _gathered(src.component, scalars)
    fresh, buffered = src.reader(scalars), src.transfer_reader(scalars)
    a = fresh()
    np.testing.assert_array_equal(a, want)
    np.testing.assert_array_equal(buffered(), want)
    assert a.dtype == np.float64
    a[:] = 12345.0  # a fresh reader's result is the caller's: the next read is unaffected
    np.testing.assert_array_equal(fresh(), want)
    src.component.put("a", values[:5] + 1.0)  # put() stores a new array: readers see it
    np.testing.assert_array_equal(fresh(), _gathered(src.component, scalars))


@settings(max_examples=150, deadline=None)
@given(values9, st.data())
def test_direct_transfer_equals_read_then_write(values, data):
    n = data.draw(st.integers(1, 9))
    source = data.draw(st.lists(st.sampled_from(SOURCE_SCALARS[:9]), min_size=n, max_size=n))
    target = data.draw(st.permutations(TARGET_SCALARS).map(lambda p: p[:n]))
    src, dst = _pair(values)
    ref_src, ref_dst = _pair(values)
    move = src.direct_transfer(source, dst, target)
    ref_dst.writer(target)(ref_src.reader(source)())
    if move is None:  # not aligned port to port: the master reads and writes (checked elsewhere)
        return
    move()
    for p in ("x", "z", "y"):
        np.testing.assert_array_equal(dst.component.get(p), ref_dst.component.get(p))
        assert type(dst.component.get(p)) is type(ref_dst.component.get(p))


def test_direct_transfer_is_made_for_whole_real_ports_only():
    src, dst = _pair(np.arange(9.0))
    a = [element_name("a", i) for i in range(1, 6)]
    x = [element_name("x", i) for i in range(1, 6)]
    assert src.direct_transfer(a + ["c"], dst, x + ["z"]) is not None
    assert src.direct_transfer([element_name("k", 1)], dst, ["z"]) is None  # Integer source
    assert src.direct_transfer(a, dst, x[:4] + ["z"]) is None  # runs not aligned
    assert src.direct_transfer(a, InProcessSlave("t", Target()), x[:4]) is None  # lengths differ


class GenericGaussSeidel(Algorithm):
    """Gauss-Seidel written from the contract's rules only (what a plugin algorithm does)."""

    name = "generic-gs"

    def start(self, plan):
        plan.transfer_all()

        def macro(n):
            for s in plan.slaves:
                if n % s.multiple == 0:
                    if s.transfer is not None:
                        s.transfer()
                    s.step(n)
            plan.publish(n + 1)
            return n + 1
        return macro


class GenericJacobi(Algorithm):
    """Jacobi written from the contract's rules only."""

    name = "generic-jacobi"

    def default_order(self, names, links):
        return list(names)

    def start(self, plan):
        plan.transfer_all()

        def macro(n):
            for s in plan.slaves:
                if n % s.multiple == 0:
                    s.step(n)
            plan.publish(n + 1)
            for s in plan.slaves:
                if (n + 1) % s.multiple == 0 and s.transfer is not None:
                    s.transfer()
            return n + 1
        return macro


class RestepGaussSeidel(GenericGaussSeidel):
    """Gauss-Seidel that steps every macro step, rolls it back from a snapshot and steps it again.

    The second pass must give the first pass's values exactly: what an iterating or
    step-rejecting algorithm relies on (rule 8).
    """

    name = "restep-gs"

    def start(self, plan):
        once = super().start(plan)

        def macro(n):
            snap = plan.save()
            once(n)
            plan.restore(snap)
            return once(n)
        return macro


def _paper_run(algorithm, stop=0.05, **build):
    s = System.from_toml(PAPER)
    s.stop_time = stop
    s.algorithm, s.order = algorithm, None
    with s.build("inprocess", **build) as ex:
        return ex.run()


@pytest.fixture(scope="module")
def order():
    return System.from_toml(PAPER).order


@pytest.mark.parametrize("generic, builtin", [("gs", "gauss-seidel"), ("jacobi", "jacobi")])
def test_step_plan_equals_the_generic_calls(generic, builtin, order, monkeypatch):
    """Paper system, 50 macro steps (thermal every 10): every recorded value and call count equal."""
    ref = _paper_run(GenericGaussSeidel(order) if generic == "gs" else GenericJacobi(order))
    fast = _paper_run(GaussSeidel(order) if generic == "gs" else builtin)
    monkeypatch.setattr(InProcessSlave, "direct_transfer", lambda self, *a: None)
    no_direct = _paper_run(GaussSeidel(order) if generic == "gs" else builtin)
    for r in (fast, no_direct):
        assert r.columns == ref.columns and r.calls == ref.calls
        np.testing.assert_array_equal(r.time, ref.time)
        np.testing.assert_array_equal(r.values, ref.values)
    assert ref.calls["thermal"] == 5 and ref.calls["attitude"] == 50


@pytest.mark.parametrize("master", ["inprocess", "fmu"])
def test_a_macro_step_stepped_again_after_a_rollback_gives_the_same_values(order, master):
    """Paper system (multi-rate thermal, direct transfers in process, FMU states with FMUs): every
    macro step saved, stepped, restored and stepped again equals stepping it once, bit for bit."""
    def run(alg):
        s = System.from_toml(PAPER)
        s.stop_time = 0.03
        s.algorithm, s.order = alg, None
        with s.build(master) as ex:
            return ex.run()

    once, twice = run(GaussSeidel(order)), run(RestepGaussSeidel(order))
    assert twice.columns == once.columns
    np.testing.assert_array_equal(twice.time, once.time)
    np.testing.assert_array_equal(twice.values, once.values)
    assert twice.calls["attitude"] == 2 * once.calls["attitude"] == 60


def test_one_algorithm_object_runs_two_different_systems():
    """The object holds configuration only: the paper and the oscillator in turn with one Jacobi()."""
    from cosim.algorithms import Jacobi

    alg = Jacobi()
    paper = System.from_toml(PAPER)
    paper.stop_time, paper.algorithm, paper.order = 0.01, alg, None
    osc = System(stop_time=0.01, macro_step=1e-3)
    osc.add("a", model="CoupledMass", parameters={"x0": 0.1})
    osc.add("b", model="CoupledMass")
    osc.connect("a.x", "b.x_other")
    osc.connect("b.x", "a.x_other")
    osc.algorithm = alg
    results = []
    for s in (paper, osc, paper):
        with s.build("inprocess") as ex:
            results.append(ex.run())
    assert results[1].columns[0] == "a.x" and results[1].values.shape[0] == 11
    np.testing.assert_array_equal(results[0].values, results[2].values)
    assert alg.order is None and vars(alg) == vars(Jacobi())  # its settings, nothing of a run


def test_algorithm_object_shared_by_two_builds(order):
    """Two executions of one algorithm object stepping in turn: each as a run of its own."""
    def build(alg):
        s = System.from_toml(PAPER)
        s.stop_time = 0.02
        s.algorithm, s.order = alg, None
        return s.build("inprocess")

    def rows(parts):
        return np.concatenate([p.values[(1 if k else 0):] for k, p in enumerate(parts)])

    alg = GaussSeidel(order)
    with build(GaussSeidel(order)) as alone, build(alg) as one, build(alg) as two:
        ref = [alone.run(until_step=u) for u in (5, 12, 20)]
        parts = {id(one): [], id(two): []}
        for until in (5, 12, 20):
            for ex in (one, two):
                parts[id(ex)].append(ex.run(until_step=until))
    for ex in (one, two):
        np.testing.assert_array_equal(rows(parts[id(ex)]), rows(ref))


def test_csv_and_rerun_report_the_same_saved_time(tmp_path):
    """Both outputs hold rows up to the same master time, and say so with the same float (at
    t = 9 ms, t * 1e9 / 1e9 != t: the CLI then named the two files in two clauses)."""
    from cosim.observers.base import CSVWriter
    from cosim.observers.rerun import RerunRecorder

    assert round(9 * 1e-3 * 1e9) / 1e9 != 9 * 1e-3  # the case this test is about
    s = System(stop_time=0.009, macro_step=1e-3)
    s.add("m", model="CoupledMass", parameters={"x0": 0.1})
    csv, rrd = CSVWriter(tmp_path / "a.csv", flush_every=4), RerunRecorder(tmp_path / "a.rrd", batch=4)
    with s.build("inprocess", observers=[csv, rrd]) as ex:
        ex.run()
        t_end = ex.grid.time_of(ex.grid.n_steps)
    assert csv.saved_until == rrd.saved_until == t_end


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_one_write_per_target_equals_one_per_link_with_fmus(algorithm, monkeypatch):
    """FMU slaves: attitude's inputs from structure and controller set in one fmi2SetReal per
    step, the same values as one set per link; and FMU = in-process bit for bit."""
    from cosim.core.exchange import Exchange

    def run(master):
        s = System.from_toml(PAPER)
        s.stop_time, s.algorithm = 0.03, algorithm
        if algorithm == "jacobi":
            s.order = None
        with s.build(master) as ex:
            combined = [tr for tr in ex._exchange._transfers["attitude"] if tr.read is None]
            return ex.run(), combined

    one, combined = run("fmu")
    assert len(combined) == 1  # structure and controller -> attitude: one write
    inproc, _ = run("inprocess")
    monkeypatch.setattr(Exchange, "_combine_writes", lambda self, links: None)
    per_link, combined = run("fmu")
    assert combined == []
    for r in (per_link, inproc):
        assert r.columns == one.columns and r.calls == one.calls
        np.testing.assert_array_equal(r.values, one.values)


def test_multirate_slave_published_in_one_read(monkeypatch):
    """Thermal (every 10 steps) is read by structure and by the recorder: one read per publish,
    the same values as a read per reader (FMU slaves; in process the values are checked by
    test_master's multi-rate tests against the hold semantics)."""
    from cosim.core.exchange import Exchange

    def run():
        s = System.from_toml(PAPER)
        s.stop_time = 0.03
        with s.build("fmu") as ex:
            return ex.run()

    one = run()
    original = Exchange._publish_plan

    def each(self, name):
        pubs = self._published[name]
        return lambda: [pub.refresh() for pub in pubs] and None
    monkeypatch.setattr(Exchange, "_publish_plan", each)
    per_reader = run()
    monkeypatch.setattr(Exchange, "_publish_plan", original)
    np.testing.assert_array_equal(per_reader.values, one.values)
    assert one.calls["thermal"] == 3
