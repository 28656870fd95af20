"""Crash isolation: FMU slaves in worker processes (cosim.slaves.isolation).

Proofs: an isolated run gives bit-identical results to the same FMUs loaded in
process (Jacobi, Gauss-Seidel, multi-rate, state save/restore); an FMU that
aborts, segfaults or calls ``exit(7)`` at a chosen time (a test-only component
exported with :func:`fmus.adapter.build_fmu`) ends the run with a one-line
message naming the slave, the time and the signal or status, exit 1, and the CSV
and recording hold every row up to the last finished step; a step that never
returns is abandoned by a second Ctrl-C. CLI runs are subprocesses bounded by a
timeout.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from cosim.slaves.isolation import IsolatedSlave, SlaveDied
from cosim.observers.rrd import read_scalars
from cosim.system.resolve import DEFAULT_RESOLVERS
from cosim.system.system import System

from .crasher import HeldResolver, KillWorkerAt, build_crasher_fmu, crash_system_file

ROOT = Path(__file__).resolve().parent.parent




@pytest.fixture(scope="module")
def crasher_fmu(tmp_path_factory) -> Path:
    return build_crasher_fmu(tmp_path_factory.mktemp("crashsite"), tmp_path_factory.mktemp("crashfmu"))




def _cosim(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", "run", *args, "--quiet"], capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT), "RERUN": "on"})


def _csv_times(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)[:, 0]


# ------------------------------------------------------------------------------ same results
def _oscillator(algorithm: str, multiple: int = 1) -> System:
    s = System(stop_time=0.5, macro_step=1e-3, algorithm=algorithm)
    s.add("mass1", model="CoupledMass", parameters={"x0": 0.1, "kc": 5.0})
    s.add("mass2", model="CoupledMass", parameters={"m": 2.0, "kc": 5.0}, step_multiple=multiple)
    s.connect("mass1.x", "mass2.x_other").connect("mass2.x", "mass1.x_other")
    return s


@pytest.mark.parametrize("algorithm,multiple", [("jacobi", 1), ("gauss-seidel", 1), ("gauss-seidel", 3)])
def test_isolated_run_equals_the_in_process_fmu_run(algorithm, multiple):
    """The same FMUs through the pipe protocol give bit-identical tables."""
    with _oscillator(algorithm, multiple).build(master="fmu") as ex:
        ref = ex.run()
    with _oscillator(algorithm, multiple).build(master="fmu", isolate=True) as ex:
        assert all(isinstance(s, IsolatedSlave) for s in ex.slaves.values())
        got = ex.run()
    assert got.columns == ref.columns
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.values, ref.values)
    assert got.calls == ref.calls


def test_isolated_state_save_and_restore_replays_exactly():
    """get/set FMU state through the worker: a restored run repeats the same values."""
    with _oscillator("gauss-seidel").build(master="fmu", isolate=True) as ex:
        ex.start()
        ex.run(until_step=100)
        snap = ex.save_state()
        first = ex.run(until_step=200)
        ex.restore_state(snap)
        again = ex.run(until_step=200)
    np.testing.assert_array_equal(first.values[-1], again.values[-1])
    assert again.steps == 200


def test_isolate_per_component_and_from_the_system_file(tmp_path, crasher_fmu):
    s = System.from_toml(crash_system_file(tmp_path, crasher_fmu, 0, isolate="component"))
    with s.build(master="fmu") as ex:
        assert isinstance(ex.slaves["c"], IsolatedSlave)
        assert not isinstance(ex.slaves["mass"], IsolatedSlave)
        r = ex.run()
    # y' = u + 1 with u = mass.x: y(1) is 1 plus the integral of the mass's position
    assert r.error is None and r.steps == 100
    s = System.from_toml(crash_system_file(tmp_path, crasher_fmu, 0))
    with s.build(master="fmu") as ex:
        assert all(isinstance(x, IsolatedSlave) for x in ex.slaves.values())
        r2 = ex.run()
    np.testing.assert_array_equal(r.values, r2.values)


def test_bad_isolate_value_is_a_one_line_error(tmp_path, crasher_fmu):
    p = crash_system_file(tmp_path, crasher_fmu, 0, isolate="none")
    p.write_text(p.read_text().replace('name = "crash"', 'name = "crash"\nisolate = "yes"'))
    r = _cosim(str(p), "--csv", str(tmp_path / "x.csv"))
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "isolate must be true or false" in r.stderr


# ------------------------------------------------------------------------------ crashes
@pytest.mark.parametrize("mode,how", [(1, "killed by SIGABRT"), (2, "exit status 7"), (3, "killed by SIGSEGV")])
def test_crashing_fmu_in_a_worker_leaves_the_master_standing(crasher_fmu, mode, how):
    """In process (Python API): the run ends with SlaveDied naming slave, time and cause."""
    s = System(stop_time=1.0, macro_step=0.01)
    s.add("c", fmu=crasher_fmu, parameters={"mode": mode, "t_crash": 0.5}, isolate=True)
    s.add("mass", model="CoupledMass")
    s.connect("c.y", "mass.x_other")
    with s.build(master="fmu") as ex:
        r = ex.run(raise_errors=False)
    assert isinstance(r.error, SlaveDied)
    assert r.error.slave == "c" and r.error.time == pytest.approx(0.5)
    assert how in str(r.error) and "t=0.5 s" in str(r.error)
    # every row up to the last finished step (0.5 s), none after
    np.testing.assert_allclose(r.time, np.arange(51) * 0.01, atol=1e-12)
    np.testing.assert_allclose(r.column("c.y"), r.time, atol=1e-12)  # y' = 0 + 1


@pytest.mark.parametrize("mode,how", [(1, "killed by SIGABRT"), (2, "exit status 7"), (3, "killed by SIGSEGV")])
def test_cli_reports_the_dead_slave_and_keeps_csv_and_recording(tmp_path, crasher_fmu, mode, how):
    p = crash_system_file(tmp_path, crasher_fmu, mode, isolate="none")
    csv, rrd = tmp_path / "out.csv", tmp_path / "out.rrd"
    r = _cosim(str(p), "--isolate", "--csv", str(csv), "--rrd", str(rrd))
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "slave 'c'" in lines[0] and how in lines[0] and "t=0.5 s" in lines[0]
    assert f"saved in {csv}, {rrd}" in lines[0]
    t = _csv_times(csv)
    np.testing.assert_allclose(t, np.arange(51) * 0.01, atol=1e-12)
    series = read_scalars(rrd)
    rt, y = series["c/y"]
    np.testing.assert_array_equal(rt, np.round(t * 1e9).astype(np.int64))
    np.testing.assert_allclose(y[:, 0], np.loadtxt(csv, delimiter=",", skiprows=1)[:, 1 + 0], atol=0)


def test_without_isolation_an_exiting_fmu_takes_the_master_with_it(tmp_path, crasher_fmu):
    """Why the option exists: in process, exit(7) in the FMU is the master's exit status."""
    p = crash_system_file(tmp_path, crasher_fmu, 2, isolate="none")
    r = _cosim(str(p), "--csv", str(tmp_path / "x.csv"))
    assert r.returncode == 7 and r.stderr == ""


@pytest.mark.parametrize("flag", ["--isolate", "--parallel"])
def test_second_ctrl_c_abandons_a_worker_that_never_returns(tmp_path, crasher_fmu, flag):
    """Isolated, and under parallel Jacobi (the step only sent, its reply awaited later)."""
    p = crash_system_file(tmp_path, crasher_fmu, 4, isolate="none")  # Jacobi: --parallel needs it
    csv = tmp_path / "out.csv"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(p), flag, "--quiet", "--csv", str(csv)],
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            # a background job inherits SIGINT ignored; a user's terminal does not
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while not csv.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(3.0)  # 50 steps take far less: the worker now hangs in the step from 0.5 s
        proc.send_signal(signal.SIGINT)
        time.sleep(0.5)
        assert proc.poll() is None  # the first Ctrl-C waits for the step
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted at t=0.5 s" in lines[0], err
    np.testing.assert_allclose(_csv_times(csv), np.arange(51) * 0.01, atol=1e-12)


def _types_pair(types_fmu, isolate: bool, **params):
    s = System(stop_time=2.0, macro_step=0.1)
    s.add("a", fmu=types_fmu, parameters=params, isolate=isolate)
    s.add("b", fmu=types_fmu, parameters={"b_in": True, "k": 3.0}, isolate=isolate)
    s.connect("a.s_out", "b.s_in")
    with s.build("fmu") as ex:
        return ex.run()


@pytest.mark.parametrize("params", [{}, {"stop_at": 1.05}])
def test_third_party_fmu_isolated_equals_in_process(types_fmu, params):
    """A C FMU with every FMI type, Strings, direct feedthrough, an event and a termination request."""
    ref = _types_pair(types_fmu, False, **params)
    got = _types_pair(types_fmu, True, **params)
    assert got.columns == ref.columns and got.text_columns == ref.text_columns
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.values, ref.values)
    assert got.text == ref.text
    assert (got.terminated is None) == (ref.terminated is None) == ("stop_at" not in params)
    if ref.terminated is not None:
        assert str(got.terminated) == str(ref.terminated) and got.terminated.time == ref.terminated.time


def test_a_set_up_error_reads_the_same_isolated(tmp_path):
    """Set-up requests are pipelined; a bad parameter still gives the same one line, exit 2, no file."""
    out = []
    for extra in ((), ("--isolate",)):
        csv = tmp_path / f"e{len(extra)}.csv"
        r = _cosim(str(ROOT / "examples" / "oscillator.toml"), "--csv", str(csv), "--set", "mass1.m=-1", *extra)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and not csv.exists()
        out.append(r.stderr)
    assert out[0] == out[1] and "slave 'mass1': setting parameter m = -1 failed" in out[0]


def test_an_isolated_master_never_loads_an_fmu_binary():
    """So pythonfmu's teardown (which can abort at exit) never runs in the master: workers leave with os._exit."""
    code = ("import sys; sys.path.insert(0, 'examples'); import oscillator as o; "
            "from cosim.slaves.fmu import fmus_loaded; "
            "ex = o.make_system(stop_time=0.05).build(master='fmu', isolate=True); r = ex.run(); ex.terminate(); "
            "print(r.steps, fmus_loaded())")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0 and r.stdout.split() == ["50", "False"], r.stderr


def test_a_worker_killed_from_outside_is_reported_and_the_rows_before_kept():
    s = _oscillator("gauss-seidel")
    killer = KillWorkerAt("mass2", 100)
    with s.build(master="fmu", isolate=True, observers=[killer]) as ex:
        killer.execution = ex
        r = ex.run(raise_errors=False)
    assert isinstance(r.error, SlaveDied) and r.error.slave == "mass2" and r.error.exitcode == -signal.SIGKILL
    assert "killed by SIGKILL" in str(r.error) and "t=0.1 s" in str(r.error)
    assert r.steps == 100 and r.time[-1] == pytest.approx(0.1) and len(r.time) == 101


# ------------------------------------------------------------------------------ FMI 3.0
needs_pythonfmu3 = pytest.mark.skipif(
    __import__("importlib").util.find_spec("pythonfmu3") is None, reason="FMI 3 export needs pythonfmu3")


@pytest.fixture(scope="module")
def fmi3_mass(tmp_path_factory) -> Path:
    """CoupledMass exported as an FMI 3.0 FMU (as ``cosim build --fmi 3`` does)."""
    from components.oscillator import CoupledMass
    from fmus.adapter import build_fmu

    return build_fmu(CoupledMass, tmp_path_factory.mktemp("fmi3mass"), fmi=3)


def _fmi3_oscillator(fmu: Path, isolate: bool) -> System:
    s = System(stop_time=0.3, macro_step=1e-3, algorithm="gauss-seidel")
    s.add("mass1", fmu=fmu, parameters={"x0": 0.1, "kc": 5.0}, isolate=isolate)
    s.add("mass2", fmu=fmu, parameters={"m": 2.0, "kc": 5.0}, isolate=isolate)
    return s.connect("mass1.x", "mass2.x_other").connect("mass2.x", "mass1.x_other")


@needs_pythonfmu3
def test_an_isolated_fmi3_fmu_runs_in_its_worker_with_the_same_values(fmi3_mass):
    from cosim.slaves.fmi3 import FMU3Slave

    with _fmi3_oscillator(fmi3_mass, False).build(master="fmu") as ex:
        assert all(type(s) is FMU3Slave for s in ex.slaves.values())
        ref = ex.run()
    with _fmi3_oscillator(fmi3_mass, True).build(master="fmu") as ex:
        pids = {}
        for name, s in ex.slaves.items():
            assert isinstance(s, IsolatedSlave) and type(s.inner) is FMU3Slave and s.overlaps_steps
            pids[name] = s.worker_pid
        got = ex.run()
        assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
        if Path("/proc/self/maps").exists():  # the FMU's library is mapped in its worker, not here
            ident = ex.slaves["mass1"].inner.md.coSimulation.modelIdentifier
            worker = Path(f"/proc/{pids['mass1']}/maps").read_text()
            assert any(line.endswith(f"/{ident}.so") for line in worker.splitlines())
            assert ex.slaves["mass1"].inner._fmu is None  # the master-side slave was never set up
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.values, ref.values)
    assert got.calls == ref.calls


@needs_pythonfmu3
def test_a_killed_fmi3_worker_is_a_one_line_slave_died_with_the_rows_before_kept(fmi3_mass):
    killer = KillWorkerAt("mass2", 100)
    with _fmi3_oscillator(fmi3_mass, True).build(master="fmu", observers=[killer]) as ex:
        killer.execution = ex
        r = ex.run(raise_errors=False)
    assert isinstance(r.error, SlaveDied) and r.error.slave == "mass2" and r.error.exitcode == -signal.SIGKILL
    assert "\n" not in str(r.error)
    assert str(r.error).startswith("slave 'mass2': its worker process died while stepping at t=0.1 s")
    assert "killed by SIGKILL" in str(r.error)
    assert r.steps == 100 and len(r.time) == 101


# ------------------------------------------------------------------------------ slaves that are not FMUs
def _held_system(model: str, **isolate) -> System:
    s = System(stop_time=0.05, macro_step=1e-2, algorithm="jacobi", **isolate.get("system", {}))
    s.add("h", model=model, **isolate.get("member", {}))
    s.add("mass", model="CoupledMass")
    return s.connect("h.y", "mass.x_other")


def test_a_slave_that_cannot_be_reopened_is_refused_only_when_its_own_isolation_was_asked():
    resolvers = (HeldResolver(), *DEFAULT_RESOLVERS)
    with pytest.raises(ConfigurationError) as e:
        _held_system("Held", member={"isolate": True}).build(master="fmu", resolvers=resolvers)
    assert str(e.value).count("\n") == 0
    assert "h: isolate = true, but its slave (HeldSlave) cannot run in a worker process" in str(e.value)
    # isolation of every FMU slave (system, CLI, parallel): a user's slave stays here, as a component does
    for kw in ({"system": {"isolate": True}}, {"system": {"parallel": True}}):
        with _held_system("Held", **kw).build(master="fmu", resolvers=resolvers) as ex:
            assert type(ex.slaves["h"]).__name__ == "HeldSlave" and isinstance(ex.slaves["mass"], IsolatedSlave)
            assert ex.run().steps == 5
    # a component object asked to be isolated stays in process, as before
    from components.oscillator import CoupledMass

    s = System(stop_time=0.05, macro_step=1e-2)
    s.add("m", component=CoupledMass(), isolate=True)
    with s.build(master="fmu") as ex:
        assert type(ex.slaves["m"]).__name__ == "InProcessSlave"


def test_a_user_slave_with_a_reopen_spec_runs_in_a_worker_with_the_same_values():
    resolvers = (HeldResolver(), *DEFAULT_RESOLVERS)
    with _held_system("ReopenableHeld").build(master="fmu", resolvers=resolvers) as ex:
        ref = ex.run()
    with _held_system("ReopenableHeld", member={"isolate": True}).build(master="fmu", resolvers=resolvers) as ex:
        h = ex.slaves["h"]
        assert isinstance(h, IsolatedSlave) and h.kind == "user" and h.worker_pid != os.getpid()
        got = ex.run()
    np.testing.assert_array_equal(got.values, ref.values)


def _zombie(pid: int, timeout: float = 10.0) -> None:
    """Wait until process ``pid`` has died (a zombie: its pipes are closed, it is not yet reaped)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with open(f"/proc/{pid}/stat") as f:
            if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                return
        time.sleep(0.01)
    raise AssertionError(f"process {pid} did not die")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_step_begun_on_a_dead_worker_and_its_finish_both_say_slave_died():
    """The worker dies between two steps and is gone before the next is sent: the send fails (broken pipe),
    and the finish of that step, which parallel Jacobi used to call anyway, must not touch the closed pipe
    (it once raised ``ValueError: file descriptor cannot be a negative integer``)."""
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave
    from cosim.slaves.isolation import isolated

    s = isolated(FMUSlave("m", fmu_for("CoupledMass")))
    assert isinstance(s, IsolatedSlave)
    try:
        s.setup(0.0, 1.0)
        s.set_parameters({})
        s.exit_initialization()
        s.do_step(0.0, 1e-3)
        os.kill(s.worker_pid, signal.SIGKILL)
        _zombie(s.worker_pid)
        # the send fails at once (broken pipe) unless another process still holds the pipe's far end
        # (a fork elsewhere between pipe() and close()); then the finish sees the EOF: either way
        # SlaveDied, never an error of the closed pipe
        with pytest.raises(SlaveDied, match=r"slave 'm': its worker process died while .* \(killed by SIGKILL\)"):
            s.begin_step(1e-3, 1e-3)
            s.finish_step()
        for again in (s.finish_step, lambda: s.do_step(2e-3, 1e-3), lambda: s.reader(["x"])()):
            with pytest.raises(SlaveDied):
                again()
    finally:
        s.terminate()
    assert s.worker_pid is None
