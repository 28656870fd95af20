"""The master: FMU vs in-process agreement, convergence order, multi-rate, state, third-party FMUs."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

from components.base import Component, input_port, output_port
from cosim.cli.main import main as cosim_main
from cosim.algorithms import graph_order
from cosim.core.exchange import Link
from cosim.system.system import System

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))
import oscillator as osc  # noqa: E402  (the example master script)


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_fmu_and_inprocess_masters_agree(oscillator_toml, tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert cosim_main(["run", str(oscillator_toml), "--master", "fmu", "--csv", str(a), "--quiet"]) == 0
    assert cosim_main(["run", str(oscillator_toml), "--master", "inprocess", "--csv", str(b), "--quiet"]) == 0
    ha, va = read_csv(a)
    hb, vb = read_csv(b)
    assert ha == hb
    assert ha[0] == "time" and "mass1.x" in ha and "mass2.F_coupling" in ha
    assert va.shape == vb.shape == (10001, 7)
    np.testing.assert_allclose(va, vb, rtol=0, atol=1e-12)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_first_order_convergence(algorithm):
    steps = np.array([4e-3, 2e-3, 1e-3, 5e-4])
    err = np.array([osc.error_vs_exact(h, algorithm, stop_time=5.0) for h in steps])
    slope = np.polyfit(np.log(steps), np.log(err), 1)[0]
    assert 0.95 < slope < 1.05, (slope, err)


def test_gauss_seidel_beats_jacobi():
    for h in (2e-3, 1e-3):
        assert osc.error_vs_exact(h, "gauss-seidel", stop_time=5.0) < 0.5 * osc.error_vs_exact(h, "jacobi", stop_time=5.0)


def test_time_is_integer_steps():
    """1e-1 does not add up exactly in floating point; master times are t0 + n h."""
    s = osc.make_system(macro_step=0.1, stop_time=10.0)
    with s.build("inprocess") as ex:
        r = ex.run()
    assert len(r.time) == 101
    np.testing.assert_array_equal(r.time, 0.1 * np.arange(101))
    assert r.time[-1] == 10.0


class Counter(Component):
    """Records every (t, h) it is stepped with; output = number of calls."""

    model_name = "Counter"

    def declare_ports(self):
        return [input_port("u", "m"), output_port("calls"), output_port("u_seen", "m")]

    def on_initialize(self, t0):
        self.log = []
        self.state = {"n": 0}

    def on_step(self, t, h):
        self.log.append((t, h))
        self.state["n"] += 1
        self["calls"] = float(self.state["n"])
        self["u_seen"] = self["u"]


def test_multirate_calls_and_hold():
    """A slave stepped every 10 base steps: a tenth of the calls, outputs published at the end of
    each of its steps and held in between (never seen before their time)."""
    s = System(stop_time=1.0, macro_step=0.01, algorithm="jacobi")
    s.add("fast", model="CoupledMass", parameters={"x0": 0.1})
    slow = Counter()
    s.add("slow", component=slow, step_multiple=10)
    s.connect("fast.x", "slow.u")
    with s.build("inprocess") as ex:
        r = ex.run()
    assert r.calls == {"fast": 100, "slow": 10}
    assert [h for _, h in slow.log] == pytest.approx([0.1] * 10, rel=1e-12)
    np.testing.assert_allclose([t for t, _ in slow.log], 0.1 * np.arange(10), atol=1e-12)
    calls = r.column("slow.calls")
    n = np.arange(len(r.time))
    # at base step n the slow slave has *completed* floor(n / 10) steps
    np.testing.assert_array_equal(calls, n // 10)
    # its step from t_10k used the fast slave's x(t_10k), published at t_10(k+1), held 10 steps
    x = r.column("fast.x")
    u_seen = r.column("slow.u_seen")
    for k in range(10):
        np.testing.assert_array_equal(u_seen[10 * (k + 1): 10 * (k + 2)], x[10 * k])


def test_multirate_consumer_sees_held_values():
    """A fast consumer of a slow source sees the source's value of its last completed step."""
    s = System(stop_time=0.02, macro_step=1e-3, algorithm="gauss-seidel")
    s.add("slow", model="CoupledMass", parameters={"v0": 1.0, "k": 0.0, "kc": 0.0}, step_multiple=5)
    seen = Counter()
    s.add("fast", component=seen)
    s.connect("slow.x", "fast.u")
    with s.build("inprocess") as ex:
        r = ex.run()
    # slow moves at 1 m/s: its published x is 5 ms * k at base steps 5k..5k+4
    n = np.arange(len(r.time))
    np.testing.assert_allclose(r.column("slow.x"), 1e-3 * 5 * (n // 5), atol=1e-15)
    # the fast slave, stepped from t_n with the input moved at t_n, saw the same held value
    np.testing.assert_allclose(r.column("fast.u_seen")[1:], 1e-3 * 5 * ((n[1:] - 1) // 5), atol=1e-15)


def test_execution_state_round_trip_fmu():
    s = osc.make_system(macro_step=1e-3, stop_time=2.0)
    with s.build("fmu") as ex:
        ex.run(until_step=500)
        snap = ex.save_state()
        r1 = ex.run(until_step=1500)
        ex.restore_state(snap)
        r2 = ex.run(until_step=1500)
    np.testing.assert_array_equal(r1.values, r2.values)
    np.testing.assert_array_equal(r1.time, r2.time)
    assert r1.time[0] == pytest.approx(0.5) and r1.time[-1] == pytest.approx(1.5)


def test_graph_order_breaks_cycles():
    links = [Link(a, (), b, ()) for a, b in (("a", "b"), ("b", "c"), ("c", "b"), ("d", "a"))]
    assert graph_order(["a", "b", "c", "d"], links) == ["d", "a", "b", "c"]


def test_third_party_c_fmu(c_fmu):
    """Our master drives an FMU written in C, learning its ports from the model description."""
    s = System(stop_time=2.0, macro_step=0.01, algorithm="gauss-seidel", record="outputs")
    s.add("lag", fmu=c_fmu, parameters={"k": 2.0, "y0": 0.0})
    s.add("src", fmu=c_fmu, parameters={"k": 1e-9, "y0": 3.0})  # a nearly constant source of 3 K
    s.connect("src.y", "lag.u")
    with s.build("fmu") as ex:
        assert ex.slaves["lag"].ports["v"].size == 2
        r = ex.run()
    y = r.column("lag.y")
    # exact: u = 3 (1 - tiny) held, first-order lag with k = 2, one step of delay at t=0 (GS order src, lag)
    np.testing.assert_allclose(y[-1], 3.0 * (1 - np.exp(-2.0 * 2.0)), rtol=1e-6)
    np.testing.assert_allclose(r.column("lag.v[2]"), 2 * y, rtol=1e-14)


def test_vector_element_connection(c_fmu):
    """One element of a vector output drives a scalar input (Jacobi: u = 2 from t = 0)."""
    s = System(stop_time=1.0, macro_step=0.01)
    s.add("lag", fmu=c_fmu, parameters={"k": 5.0})
    s.add("src", fmu=c_fmu, parameters={"y0": 1.0, "k": 1e-12})
    s.connect("src.v[2]", "lag.u")
    with s.build("fmu") as ex:
        r = ex.run()
    assert r.column("lag.y")[-1] == pytest.approx(2.0 * (1 - np.exp(-5.0)), rel=1e-9)


def test_progress_bar_only_on_a_terminal():
    import io

    from cosim.observers.base import ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    pipe, tty = io.StringIO(), Tty()
    for stream in (pipe, tty):
        with osc.make_system(macro_step=1e-3, stop_time=0.5).build("inprocess", observers=[ProgressBar(stream)]) as ex:
            ex.run()
    assert pipe.getvalue() == ""
    out = tty.getvalue()
    assert "100.0%" in out and "t=0.5/0.5 s" in out and out.endswith("\n")


def test_example_master_script_runs_and_prints_its_numbers():
    """examples/oscillator.py as a user runs it: FMU = in-process, errors halve with the step."""
    import re
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    p = subprocess.run([sys.executable, str(root / "examples" / "oscillator.py")], capture_output=True,
                       text=True, timeout=300, cwd=root)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "max |difference| over all signals: 0.000e+00" in p.stdout
    rows = [list(map(float, l.split())) for l in p.stdout.splitlines() if re.match(r"\s*\d\.\de-0\d\s", l)]
    assert len(rows) == 4
    steps, jac, gs = (np.array(c) for c in zip(*rows))
    assert np.all(gs < jac)
    np.testing.assert_allclose(jac[:-1] / jac[1:], 2.0, rtol=0.05)  # first order


def test_a_stop_time_beyond_double_range_is_a_one_line_configuration_error():
    from cosim.errors import ConfigurationError

    s = System(stop_time=10**400, macro_step=1e-3)
    s.add("a", model="CoupledMass")
    with pytest.raises(ConfigurationError, match="start and stop time must be finite numbers"):
        s.build("inprocess")


@pytest.mark.parametrize("where", ["start", "record", "finish"])
def test_a_failing_observer_is_named_and_the_rows_before_are_kept(tmp_path, where):
    """An observer's own bug (not a file it writes) ends the run as an ObserverError naming it and the
    time; the table and the CSV keep every row recorded before."""
    from cosim.errors import ObserverError
    from cosim.observers.base import CSVWriter, Observer

    class Broken(Observer):
        def start(self, run):
            if where == "start":
                raise KeyError("no such column")

        def record(self, n, t, row, text=()):
            if where == "record" and n == 5:
                raise ValueError("bad row")

        def finish(self, run, error):
            if where == "finish":
                raise ZeroDivisionError("division by zero")

    s = System(stop_time=0.01, macro_step=1e-3)
    s.add("a", model="CoupledMass", parameters={"x0": 0.1})
    csv = CSVWriter(tmp_path / "a.csv", flush_every=1)
    with s.build("inprocess", observers=[csv, Broken()]) as ex:
        r = ex.run(raise_errors=False)
    assert isinstance(r.error, ObserverError) and "observer Broken failed" in str(r.error)
    rows = {"start": 0, "record": 6, "finish": 11}[where]
    assert len(r.time) == rows and (tmp_path / "a.csv").read_text().count("\n") == 1 + rows
    if where == "record":
        assert "recording t=0.005 s: ValueError: bad row" in str(r.error)
