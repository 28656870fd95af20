"""SIGINT (once or repeatedly, at start-up or mid-run), SIGTERM and SIGHUP under the FMU master.

Every run must end cleanly: exit 128 + signum (130, 143, 129), or 0 when the run had
finished; one line on stderr, no traceback; the CSV complete (whole rows) up to
the time the message names; a message that names a file only if it was written.
The checker is :func:`check_run` of ``tools/signal_storm.py``, the script that
reproduced the failures (3/10 oscillator and 5/6 paper runs before the fix).
Signal moments are drawn with a fixed seed; every subprocess is bounded.
"""

from __future__ import annotations

import importlib.util
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.observers.rrd import read_scalars
from cosim.core.signals import deferral, deferred

ROOT = Path(__file__).resolve().parent.parent
OSC = ROOT / "examples" / "oscillator.toml"
PAPER = ROOT / "examples" / "paper" / "paper.toml"
_spec = importlib.util.spec_from_file_location("signal_storm", ROOT / "tools" / "signal_storm.py")
storm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(storm)

# The interpreter's own start-up (before the first line of cosim/__main__.py runs) keeps
# Python's default SIGINT (the process dies by the signal, nothing written; 80-300 ms on a
# busy machine): signal moments count from when cosim has caught SIGTERM (its first line),
# read from /proc by tools/signal_storm.py's wait_until_caught.


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT), "RERUN": "on"}


def _cmd(system: Path, csv: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "cosim", "run", str(system), "--quiet", "--csv", str(csv), *extra]


def _wall(system: Path, tmp: Path, *extra: str) -> float:
    t0 = time.monotonic()
    subprocess.run(_cmd(system, tmp / "warm.csv", *extra), check=True, timeout=300, capture_output=True, env=_env())
    return time.monotonic() - t0


def _signalled_run(cmd: list[str], delay: float, signums: list[int], gap: float = 0.1,
                   timeout: float = 120) -> tuple[int, str]:
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env(),
                            preexec_fn=storm.default_signals)
    try:
        storm.wait_until_caught(proc)
        time.sleep(delay)
        for k, s in enumerate(signums):
            if proc.poll() is not None:
                break
            proc.send_signal(s)
            if k + 1 < len(signums):
                time.sleep(gap)
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err


def _storm(tmp: Path, system: Path, runs: int, seed: int, extra: tuple[str, ...] = (), repeat: tuple[int, ...] = (1,)):
    """``extra`` arguments with RRD in them name each run's own recording."""
    wall = _wall(system, tmp, *(a.replace("RRD", str(tmp / "warm.rrd")) for a in extra))
    rng = random.Random(seed)
    problems = []
    for i in range(runs):
        d = tmp / f"run{i}"
        d.mkdir()
        csv = d / "out.csv"
        rrd_args = tuple(a.replace("RRD", str(d / "out.rrd")) for a in extra)
        delay = rng.uniform(0.0, 1.1 * wall)
        n = rng.choice(repeat)
        rc, err = _signalled_run(_cmd(system, csv, *rrd_args), delay, [signal.SIGINT] * n,
                                 gap=rng.uniform(0.02, 0.3))
        problem = storm.check_run(rc, err, csv, signal.SIGINT)
        if problem:
            problems.append(f"run {i} (SIGINT x{n} at {delay:.3f} s): {problem}")
    assert not problems, "\n".join(problems)


def test_five_interrupted_oscillator_runs_all_clean(tmp_path):
    _storm(tmp_path, OSC, 5, seed=11, repeat=(1, 2))


@pytest.mark.slow
def test_fifty_interrupted_runs_at_random_moments_all_clean(tmp_path):
    """The acceptance test: 30 oscillator and 20 paper runs (with a recording), SIGINT once or twice."""
    (tmp_path / "osc").mkdir()
    (tmp_path / "paper").mkdir()
    _storm(tmp_path / "osc", OSC, 30, seed=50, repeat=(1, 1, 2))
    _storm(tmp_path / "paper", PAPER, 20, seed=51, extra=("--stop-time", "2", "--rrd", "RRD"), repeat=(1, 2))


def _mid_run(tmp: Path, signums: list[int], *extra: str) -> tuple[int, str, Path, Path]:
    """Signal once the CSV exists (the run is stepping), recording to an .rrd too."""
    csv, rrd = tmp / "out.csv", tmp / "out.rrd"
    proc = subprocess.Popen(_cmd(OSC, csv, "--rrd", str(rrd), *extra), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=_env(), preexec_fn=storm.default_signals)
    try:
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline and not (
                csv.exists() and csv.read_text().count("\n") > 2):  # rows are flushed every 200
            time.sleep(0.02)
        for s in signums:
            proc.send_signal(s)
            time.sleep(0.05)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err, csv, rrd


@pytest.mark.parametrize("signums,code,words", [
    ([signal.SIGTERM], 143, "stopped by SIGTERM at t="),
    ([signal.SIGHUP], 129, "stopped by SIGHUP at t="),
    ([signal.SIGINT, signal.SIGINT, signal.SIGINT], 130, "interrupted at t="),
    ([signal.SIGTERM, signal.SIGINT], 143, "stopped by SIGTERM at t="),
])
def test_signal_mid_run_keeps_csv_and_recording(tmp_path, signums, code, words):
    rc, err, csv, rrd = _mid_run(tmp_path, signums)
    assert rc == code, err
    assert storm.check_run(rc, err, csv, code - 128) is None
    assert words in err and f"saved in {csv}, {rrd}" in err
    t = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)[:, 0]
    assert 0 < t[-1] < 10.0  # stopped mid-run
    rt, x = read_scalars(rrd)["mass1/x"]  # the recording has the same rows, none lost
    np.testing.assert_array_equal(rt, np.round(t * 1e9).astype(np.int64))
    np.testing.assert_array_equal(x[:, 0], np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)[:, 1])


def test_sigint_mid_run_with_isolated_slaves(tmp_path):
    rc, err, csv, rrd = _mid_run(tmp_path, [signal.SIGINT], "--isolate")
    assert rc == 130 and storm.check_run(rc, err, csv, signal.SIGINT) is None, err


def test_sigint_at_start_up_claims_only_files_that_exist(tmp_path):
    """Early signals (imports, FMU loading): one line, 130, a file named only if it was written."""
    for i, delay in enumerate((0.0, 0.1, 0.3)):
        csv = tmp_path / f"s{i}.csv"
        rc, err = _signalled_run(_cmd(OSC, csv), delay, [signal.SIGINT, signal.SIGINT], gap=0.05)
        assert storm.check_run(rc, err, csv, signal.SIGINT) is None, (delay, rc, err)
        if "nothing was written" in err:
            assert not csv.exists()


# ------------------------------------------------------------------------------ the deferral itself
needs_default_sigint = pytest.mark.usefixtures("default_sigint")  # tests/conftest.py


@needs_default_sigint
def test_deferred_signals_never_raise_inside_and_arrive_at_the_outermost_exit():
    caught = []
    with pytest.raises(KeyboardInterrupt):
        with deferred():
            with deferred() as sig:
                for _ in range(3):  # repeated: still no raise in here
                    os.kill(os.getpid(), signal.SIGINT)
                caught.append(sig.pending)
            caught.append(sig.count)
    assert caught == [signal.SIGINT, 3]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert deferral.pending is None


@needs_default_sigint
def test_a_taken_signal_is_not_delivered_again():
    with deferred() as sig:
        os.kill(os.getpid(), signal.SIGINT)
        with pytest.raises(KeyboardInterrupt) as info:
            sig.check("between steps")
        assert info.value.signum == signal.SIGINT and "interrupted between steps" in str(info.value)
        assert sig.take() == signal.SIGINT
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_deferred_blocks_in_other_threads_leave_the_main_threads_handlers_alone():
    import threading

    before = signal.getsignal(signal.SIGINT)
    with deferred():
        inside = signal.getsignal(signal.SIGINT)

        def other():
            with deferred():
                pass
        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert signal.getsignal(signal.SIGINT) is inside  # the thread's block did not uninstall it
    assert signal.getsignal(signal.SIGINT) is before


def test_a_finished_command_ignores_late_signals_through_the_interpreters_teardown(tmp_path):
    """``cosim`` ends by ignoring the signals it handles (Deferral.ignore_from_now), not by os._exit:
    SIGINT, SIGTERM and SIGHUP sent while the interpreter tears down (from an exit handler, after
    everything was written) leave the exit status the command's own, and the teardown runs."""
    done = tmp_path / "teardown-ran"
    script = f"""
import atexit, os, signal, sys
from cosim.core.signals import HANDLED, deferral
deferral.hold()
os.kill(os.getpid(), signal.SIGINT)  # noted by the held deferral, then dropped: the work was saved
deferral.ignore_from_now()
assert all(signal.getsignal(s) == signal.SIG_IGN for s in HANDLED)
assert not deferral.active and not deferral.held and deferral.pending is None
def late():
    for s in HANDLED:
        os.kill(os.getpid(), s)
    open({str(done)!r}, "w").write("ok")
atexit.register(late)
sys.exit(7)
"""
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 7, r.stderr
    assert done.read_text() == "ok" and "Traceback" not in r.stderr
