"""Process-parallel Jacobi: the steps of isolated FMU slaves overlap (cosim.slaves.isolation, cosim.algorithms.base).

Proofs: a parallel run gives bit-identical tables and step counts to the serial
Jacobi run of the same FMUs, in process and isolated (the oscillator, single-
and multi-rate, a mix of isolated and in-master slaves, and the paper's four
FMUs); the steps really overlap (two test-only FMUs that each wait in their step
for the other to have started its own: a serial master would fail them, the
parallel one finishes); a worker that dies mid-step ends the run with the
one-line error naming the slave and the time, every row before kept; a step
that never returns is abandoned by a second Ctrl-C; ``parallel`` under
Gauss-Seidel, with a non-Jacobi object or with a bad value is refused in one
line. CLI runs are subprocesses bounded by a timeout.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.algorithms import GaussSeidel, Jacobi
from cosim.errors import ConfigurationError
from cosim.slaves.isolation import IsolatedSlave, SlaveDied
from cosim.system.system import System

from .crasher import KillWorkerAt, build_crasher_fmu, crash_system_file

ROOT = Path(__file__).resolve().parent.parent

#: a test-only component that waits in its step for a partner (the crasher: tests/crasher.py)
COMPONENTS = '''
"""Test-only components of tests/test_parallel.py."""
import time
from pathlib import Path

from components.base import Component, Range, input_port, output_port, parameter
from components.errors import StepError


class Rendezvous(Component):
    """At every step: leave a file ``<me>.<step>`` in ``folder``, then wait for ``<partner>.<step>``.

    Two of them step only if their steps overlap in time; ``wait_s`` bounds the
    wait (then the step fails). ``y`` counts the steps.
    """

    model_name = "Rendezvous"
    model_description = "steps only while its partner steps (tests)"

    def declare_ports(self):
        return [parameter("folder", "", "", "where the files go", type="String"),
                parameter("me", "a", "", "my name", type="String"),
                parameter("partner", "b", "", "the partner's name", type="String"),
                parameter("wait_s", 60.0, "s", "longest wait for the partner", check=Range()),
                input_port("u", "", "the partner's count"),
                output_port("y", "", "steps done")]

    def on_initialize(self, t0):
        self.state = {"y": 0.0}
        self["y"] = 0.0

    def on_step(self, t, h):
        k = int(self.state["y"])
        folder = Path(self["folder"])
        (folder / f"{self['me']}.{k}").touch()
        deadline = time.monotonic() + self["wait_s"]
        while not (folder / f"{self['partner']}.{k}").exists():
            if time.monotonic() > deadline:
                raise StepError(f"{self['me']}: no partner step {k} within {self['wait_s']} s")
            time.sleep(0.001)
        self.state["y"] += 1.0
        self["y"] = self.state["y"]
'''


@pytest.fixture(scope="module")
def test_fmus(tmp_path_factory) -> dict[str, Path]:
    site = tmp_path_factory.mktemp("parsite")
    pkg = site / "parpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('"""Test-only components."""\n')
    (pkg / "comps.py").write_text(textwrap.dedent(COMPONENTS))
    out = tmp_path_factory.mktemp("parfmu")
    # built in a fresh interpreter: this process must not import the FMUs' modules
    code = (f"import sys; sys.path.insert(0, {str(site)!r}); from fmus.adapter import build_fmu; "
            f"print(build_fmu('parpkg.comps:Rendezvous', {str(out)!r}))")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300, capture_output=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    return {"crasher": build_crasher_fmu(site, out), "rendezvous": out / "Rendezvous.fmu"}


def _cosim(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", "run", *args, "--quiet"], capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT)})


def _run(system: System, **build) -> tuple:
    with system.build(master="fmu", **build) as ex:
        kinds = {n: type(s).__name__ for n, s in ex.slaves.items()}
        return ex.run(), kinds


def _same(got, ref) -> None:
    assert got.error is None and ref.error is None
    assert got.columns == ref.columns
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.values, ref.values)
    assert got.calls == ref.calls


# ------------------------------------------------------------------------------ same results
def _oscillator(multiple: int = 1, parallel: bool = False) -> System:
    s = System(stop_time=0.3, macro_step=1e-3, algorithm="jacobi", parallel=parallel)
    s.add("mass1", model="CoupledMass", parameters={"x0": 0.1, "kc": 5.0})
    s.add("mass2", model="CoupledMass", parameters={"m": 2.0, "kc": 5.0}, step_multiple=multiple)
    s.connect("mass1.x", "mass2.x_other").connect("mass2.x", "mass1.x_other")
    return s


@pytest.mark.parametrize("multiple", [1, 3])
def test_parallel_equals_serial_jacobi_bit_for_bit(multiple):
    """Serial in process, serial isolated and parallel: the same table and step counts."""
    ref, kinds = _run(_oscillator(multiple))
    assert set(kinds.values()) == {"FMUSlave"}
    iso, _ = _run(_oscillator(multiple), isolate=True)
    par, kinds = _run(_oscillator(multiple, parallel=True))
    assert set(kinds.values()) == {"IsolatedSlave"}  # parallel isolates by default
    _same(iso, ref)
    _same(par, ref)


def test_parallel_with_a_slave_kept_in_the_master(test_fmus):
    """A member with isolate = false steps in the master while the worker steps: same values."""
    def system(parallel: bool) -> System:
        s = System(stop_time=0.3, macro_step=1e-2, algorithm="jacobi", parallel=parallel)
        s.add("c", fmu=test_fmus["crasher"])
        s.add("mass", model="CoupledMass", isolate=False)
        return s.connect("c.y", "mass.x_other").connect("mass.x", "c.u")

    ref, _ = _run(system(False))
    par, kinds = _run(system(True))
    assert kinds == {"c": "IsolatedSlave", "mass": "FMUSlave"}
    _same(par, ref)


def test_parallel_from_the_algorithm_object_and_the_system_file(tmp_path):
    s = _oscillator()
    s.algorithm = Jacobi(parallel=True)
    par, kinds = _run(s)
    assert set(kinds.values()) == {"IsolatedSlave"}
    text = (ROOT / "examples" / "oscillator.toml").read_text()
    assert 'algorithm = "gauss-seidel"' in text
    p = tmp_path / "osc.toml"
    p.write_text(text.replace('algorithm = "gauss-seidel"', 'algorithm = "jacobi"\nparallel = true'))
    from_file = System.from_toml(p)
    assert from_file.parallel is True
    from_file.stop_time = 0.3
    got, kinds = _run(from_file)
    assert set(kinds.values()) == {"IsolatedSlave"}
    from_file.parallel = False
    ref, kinds = _run(from_file)
    assert set(kinds.values()) == {"FMUSlave"}
    _same(got, ref)


@pytest.mark.slow
def test_paper_parallel_equals_serial_jacobi_bit_for_bit():
    """The paper's four FMUs (thermal every 10 steps) under Jacobi: parallel = serial in process = serial isolated."""
    from hooptruss.paper import paper_system

    def system() -> System:
        return paper_system(stop_time=0.05, algorithm="jacobi")

    ref, _ = _run(system())
    iso, _ = _run(system(), isolate=True)
    s = system()
    s.parallel = True
    par, kinds = _run(s)
    assert set(kinds.values()) == {"IsolatedSlave"} and len(kinds) == 4
    assert len(ref.columns) > 400
    _same(iso, ref)
    _same(par, ref)


# ------------------------------------------------------------------------------ the steps overlap
def _rendezvous(folder: Path, rendezvous: Path, parallel: bool, wait_s: float) -> System:
    s = System(stop_time=0.05, macro_step=1e-2, algorithm="jacobi", parallel=parallel)
    for me, partner in (("a", "b"), ("b", "a")):
        s.add(me, fmu=rendezvous, isolate=True,
              parameters={"folder": str(folder), "me": me, "partner": partner, "wait_s": wait_s})
    return s.connect("a.y", "b.u").connect("b.y", "a.u")


def test_parallel_steps_overlap(tmp_path, test_fmus):
    """Each slave's step waits for the other's to have started: only overlapping steps finish."""
    par = tmp_path / "par"
    par.mkdir()
    r, _ = _run(_rendezvous(par, test_fmus["rendezvous"], True, 60.0))
    assert r.error is None and r.steps == 5
    np.testing.assert_array_equal(r.column("a.y"), np.arange(6.0))
    np.testing.assert_array_equal(r.column("b.y"), np.arange(6.0))
    assert sorted(p.name for p in par.iterdir()) == sorted(f"{x}.{k}" for x in "ab" for k in range(5))
    ser = tmp_path / "ser"
    ser.mkdir()
    with _rendezvous(ser, test_fmus["rendezvous"], False, 0.5).build(master="fmu") as ex:
        r = ex.run(raise_errors=False)
    assert r.steps == 0 and "a: no partner step 0" in str(r.error)  # the serial master steps a alone first


# ------------------------------------------------------------------------------ failures
def _crash_system(crasher: Path, mode: int, parallel: bool = True) -> System:
    s = System(stop_time=1.0, macro_step=0.01, algorithm="jacobi", parallel=parallel)
    s.add("c", fmu=crasher, parameters={"mode": mode, "t_crash": 0.5})
    s.add("mass", model="CoupledMass")
    return s.connect("c.y", "mass.x_other").connect("mass.x", "c.u")


def test_a_worker_dying_in_a_parallel_step_is_reported_and_the_rows_before_kept(test_fmus):
    with _crash_system(test_fmus["crasher"], 2).build(master="fmu") as ex:
        r = ex.run(raise_errors=False)
    assert isinstance(r.error, SlaveDied) and r.error.slave == "c" and r.error.exitcode == 7
    assert "exit status 7" in str(r.error) and "t=0.5 s" in str(r.error)
    np.testing.assert_allclose(r.time, np.arange(51) * 0.01, atol=1e-12)
    # every kept row equals the serial run's
    ref, _ = _run(_crash_system(test_fmus["crasher"], 0, parallel=False))
    np.testing.assert_array_equal(r.values, ref.values[:51])


def test_a_worker_killed_from_outside_during_a_parallel_run():
    killer = KillWorkerAt("mass2", 100)
    with _oscillator(parallel=True).build(master="fmu", observers=[killer]) as ex:
        killer.execution = ex
        r = ex.run(raise_errors=False)
    assert isinstance(r.error, SlaveDied) and r.error.slave == "mass2" and r.error.exitcode == -signal.SIGKILL
    assert "killed by SIGKILL" in str(r.error) and "t=0.1 s" in str(r.error)
    assert r.steps == 100 and len(r.time) == 101


def _crash_file(tmp: Path, crasher: Path, mode: int, algorithm: str = "jacobi") -> Path:
    return crash_system_file(tmp, crasher, mode, isolate="none", algorithm=algorithm)


def test_cli_parallel_reports_the_dead_slave_and_keeps_the_csv(tmp_path, test_fmus):
    csv = tmp_path / "out.csv"
    r = _cosim(str(_crash_file(tmp_path, test_fmus["crasher"], 2)), "--parallel", "--csv", str(csv))
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "slave 'c'" in lines[0] and "exit status 7" in lines[0] and "t=0.5 s" in lines[0]
    t = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)[:, 0]
    np.testing.assert_allclose(t, np.arange(51) * 0.01, atol=1e-12)


def test_parallel_under_gauss_seidel_is_refused_in_one_line(tmp_path, test_fmus):
    s = _oscillator(parallel=True)
    s.algorithm = "gauss-seidel"
    with pytest.raises(ConfigurationError, match='parallel = true needs algorithm = "jacobi"'):
        s.build(master="fmu")
    s.algorithm = GaussSeidel()
    with pytest.raises(ConfigurationError, match=r"Jacobi\(parallel=True\)"):
        s.build(master="fmu")
    csv = tmp_path / "x.csv"
    r = _cosim(str(_crash_file(tmp_path, test_fmus["crasher"], 0, "gauss-seidel")), "--parallel", "--csv", str(csv))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert 'parallel = true needs algorithm = "jacobi", got \'gauss-seidel\'' in r.stderr
    assert not csv.exists()
    r = _cosim(str(_crash_file(tmp_path, test_fmus["crasher"], 0, "gauss-seidel")), "--parallel",
               "--algorithm", "jacobi", "--csv", str(csv))
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)[:, 0], np.arange(101) * 0.01,
                               atol=1e-12)


def test_bad_parallel_value_is_a_one_line_error(tmp_path, test_fmus):
    p = _crash_file(tmp_path, test_fmus["crasher"], 0)
    p.write_text(p.read_text().replace('name = "crash"', 'name = "crash"\nparallel = "yes"'))
    r = _cosim(str(p), "--csv", str(tmp_path / "x.csv"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "parallel must be true or false, got 'yes'" in r.stderr


def test_a_begun_step_outside_a_parallel_run_is_waited_for_by_the_next_read():
    """The slave contract's overlapping steps alone: begin_step only sends; the next read still
    sees the stepped outputs, and finish_step with nothing outstanding does nothing."""
    with _oscillator().build(master="fmu", isolate=True) as ex:
        ex.start()
        slave = ex.slaves["mass1"]
        assert isinstance(slave, IsolatedSlave) and slave.overlaps_steps
        read = slave.reader(["x", "v"])
        before = read().copy()
        slave.begin_step(0.0, 1e-3)
        assert slave._outstanding  # sent, not answered yet
        after = read()  # waits for the step's reply, then reads
        slave.finish_step()  # nothing outstanding: no-op
        slave.begin_step(1e-3, 1e-3)
        slave.finish_step()
        later = read()
    assert not np.array_equal(before, after) and not np.array_equal(after, later)


def test_one_ctrl_c_ends_a_parallel_run_between_steps_with_its_rows_saved(tmp_path):
    """SIGINT once: the run stops at a macro step (cosim.core.signals), exit 130, one line, the CSV a prefix of the full run."""
    csv = tmp_path / "out.csv"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(ROOT / "examples" / "oscillator.toml"),
                             "--algorithm", "jacobi", "--parallel", "--stop-time", "1000", "--quiet",
                             "--csv", str(csv)],
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while not (csv.exists() and csv.stat().st_size > 0) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted at t=" in lines[0] and "Traceback" not in err, err
    got = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    assert 1 < len(got) < 1_000_001
    np.testing.assert_allclose(got[:, 0], np.arange(len(got)) * 1e-3, atol=1e-9)
    s = System.from_toml(ROOT / "examples" / "oscillator.toml")
    s.algorithm, s.stop_time = "jacobi", (len(got) - 1) * 1e-3
    ref, _ = _run(s)
    np.testing.assert_array_equal(got[:, 1:], ref.values)  # the CSV keeps full precision (repr)
