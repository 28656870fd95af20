"""Hostile and clumsy input to ``cosim run``: every case runs the real CLI in a
subprocess with a timeout and must end with ONE line on stderr naming the culprit, exit 2 for a
user mistake or 1 for a fault, no traceback, no hang, and the files already written kept and
readable. The Python API cases at the end run in process."""

from __future__ import annotations

import csv
import os
import resource
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.base import Component, input_port, output_port
from cosim.errors import ArgumentTypeError, ConfigurationError, CosimError, ExecutionClosed
from cosim.observers.base import CSVWriter
from cosim.system.system import MAX_SYSTEM_FILE_BYTES, System

ROOT = Path(__file__).resolve().parent.parent
OSC = ROOT / "examples" / "oscillator.toml"
TIMEOUT = 120  # seconds for any one CLI run (a hang fails the test, it never blocks the suite)


def cosim(args: list, cwd: Path, env: dict | None = None, limit_file_bytes: int | None = None,
          timeout: float = TIMEOUT) -> tuple[int, str, str]:
    """``python -m cosim ARGS`` in ``cwd``: ``(exit status, stdout, stderr)``, bounded in time."""
    def pre() -> None:
        if limit_file_bytes is not None:  # a file that cannot grow: ENOSPC's deterministic cousin (EFBIG)
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_file_bytes, limit_file_bytes))

    full_env = dict(os.environ, **(env or {}))
    full_env["PYTHONPATH"] = os.pathsep.join([str(ROOT), full_env.get("PYTHONPATH", "")])
    p = subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], cwd=cwd, env=full_env,
                       capture_output=True, text=True, timeout=timeout, preexec_fn=pre)
    return p.returncode, p.stdout, p.stderr


def one_line(err: str, *culprits: str) -> str:
    """The single stderr line, checked: no traceback, starts with ``cosim:``, names every culprit."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    assert lines[0].startswith("cosim: "), err
    for c in culprits:
        assert c in lines[0], (c, lines[0])
    return lines[0]


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.fixture
def osc(tmp_path) -> Path:
    """A copy of the oscillator system in a fresh folder (the cwd of the run)."""
    p = tmp_path / "osc.toml"
    p.write_text(OSC.read_text())
    return p


# ----------------------------------------------------------------------------- system files
def _make_system_path(kind: str, tmp: Path) -> Path:
    if kind == "directory":
        (tmp / "d.toml").mkdir()
        return tmp / "d.toml"
    if kind == "fifo":
        os.mkfifo(tmp / "f.toml")
        return tmp / "f.toml"
    if kind == "dev_zero":
        return Path("/dev/zero")
    if kind == "huge":
        p = tmp / "huge.toml"
        with open(p, "wb") as f:  # sparse: costs no disk
            f.truncate(MAX_SYSTEM_FILE_BYTES + 1)
        return p
    if kind == "not_utf8":
        p = tmp / "latin1.toml"
        p.write_bytes("[system]\nname = 'caf\u00e9'\n".encode("latin-1"))
        return p
    if kind == "missing":
        return tmp / "nothere.toml"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind, message", [
    ("directory", "is a directory"),
    ("fifo", "is not a regular file"),
    ("dev_zero", "is not a regular file"),
    ("huge", "bytes; a system file may have at most"),
    ("not_utf8", "is not UTF-8 text"),
    ("missing", "system file not found"),
])
def test_system_path(tmp_path, kind, message):
    path = _make_system_path(kind, tmp_path)
    code, _, err = cosim(["run", path, "--master", "inprocess", "--quiet"], tmp_path)
    assert code == 2
    one_line(err, str(path), message)
    assert not list(tmp_path.glob("*.csv"))


# ----------------------------------------------------------------------------- times and limits
@pytest.mark.parametrize("args, message", [
    (["--stop-time", "1e306"], "more than max_steps = 100000000"),
    (["--macro-step", "5e-324"], "more than max_steps"),
    (["--stop-time", "1e12"], "1e+15 steps, more than max_steps"),
    (["--macro-step", "1e300"], "macro step 1e+300 s is longer than the run"),
    (["--macro-step", "nan"], "macro step must be a number > 0 s, got nan"),
    (["--macro-step", "inf"], "macro step must be a number > 0 s, got inf"),
    (["--macro-step=-1e-3"], "macro step must be a number > 0 s"),
    (["--macro-step", "-1e-3"], "cosim run: argument --macro-step: expected one argument"),
    (["--macro-step", "abc"], "argument --macro-step: invalid float value: 'abc'"),
    (["--max-steps", "1e3"], "argument --max-steps: invalid int value: '1e3'"),
    (["--macro-step", "0"], "macro step must be a number > 0 s"),
    (["--stop-time", "nan"], "start and stop time must be finite numbers"),
    (["--stop-time=-inf"], "start and stop time must be finite numbers"),
    (["--stop-time", "0"], "stop time 0.0 s must be after start time 0.0 s"),
    (["--stop-time=-5"], "must be after start time"),
    (["--max-steps", "100"], "1e+04 steps, more than max_steps = 100"),
    (["--max-steps", "0"], "--max-steps must be >= 1"),
])
def test_times(osc, tmp_path, args, message):
    code, _, err = cosim(["run", osc, "--master", "inprocess", "--quiet", "--csv", "a.csv", *args], tmp_path)
    assert code == 2
    one_line(err, message)
    assert not (tmp_path / "a.csv").exists()


def system_text(**settings) -> str:
    """The oscillator's components under a [system] table with these settings (TOML values as text)."""
    base = {"name": '"oscillator"', "stop_time": "10.0", "macro_step": "1e-3", "algorithm": '"gauss-seidel"'}
    base.update(settings)
    comps = OSC.read_text()[OSC.read_text().index("[components."):]
    return "[system]\n" + "".join(f"{k} = {v}\n" for k, v in base.items()) + "\n" + comps


@pytest.mark.parametrize("settings, message", [
    ({"max_steps": "10"}, "more than max_steps = 10 "),
    ({"max_steps": "0"}, "max_steps must be an integer >= 1, got 0"),
    ({"max_steps": "'many'"}, "max_steps must be an integer >= 1"),
    ({"start_time": "1e20", "stop_time": "1.00000000000001e20", "macro_step": "1000.0"},
     "macro step 1000.0 s is too small to advance the time near 1.00000000000001e+20 s"),
    ({"stop_time": "1e300", "macro_step": "1e299", "start_time": "-1e308"}, "more than max_steps"),
    ({"order": '["mass1", "mass1", "mass2"]'}, "order lists ['mass1'] more than once"),
    ({"order": '["mass1", "mass3"]'}, "order names unknown component(s) ['mass3']"),
    ({"allow_algebraic_loops": "'yes'"}, "allow_algebraic_loops must be true or false"),
    ({"stop_time": "true"}, "start and stop time must be finite numbers"),
])
def test_system_settings(tmp_path, settings, message):
    p = tmp_path / "sys.toml"
    p.write_text(system_text(**settings))
    code, _, err = cosim(["run", p, "--master", "inprocess", "--quiet", "--csv", "a.csv"], tmp_path)
    assert code == 2
    one_line(err, message)
    assert not (tmp_path / "a.csv").exists()


def test_max_steps_raised_in_the_system_file_lets_the_run_go(tmp_path):
    """The limit is a setting, not a wall: a run just at it goes through."""
    p = tmp_path / "sys.toml"
    p.write_text(system_text(max_steps="200"))
    code, _, err = cosim(["run", p, "--master", "inprocess", "--quiet", "--csv", "a.csv", "--stop-time", "0.2"],
                         tmp_path)
    assert code == 0, err
    assert len(read_csv(tmp_path / "a.csv")[1]) == 201


# ----------------------------------------------------------------------------- algebraic loops
def _types_pair(tmp_path: Path, types_fmu: Path, conns: list[tuple[str, str]], extra: str = "") -> Path:
    text = (f'[system]\nstop_time = 0.3\nmacro_step = 0.1\n{extra}\n'
            f'[components.a]\nfmu = "{types_fmu}"\n[components.b]\nfmu = "{types_fmu}"\n'
            + "".join(f'[[connections]]\nfrom = "{s}"\nto = "{d}"\n' for s, d in conns))
    p = tmp_path / "loop.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_algebraic_loop_is_refused_with_the_loop_named(tmp_path, types_fmu, algorithm):
    """Types.y = k u depends directly on u (ModelStructure), so a.y -> b.u, b.y -> a.u is an algebraic
    loop; both algorithms refuse it (docs/cosim.md says why Jacobi's delay does not make it safe)."""
    p = _types_pair(tmp_path, types_fmu, [("a.y", "b.u"), ("b.y", "a.u")])
    code, _, err = cosim(["run", p, "--quiet", "--algorithm", algorithm, "--csv", "a.csv"], tmp_path)
    assert code == 2
    one_line(err, "algebraic loop: a.y -> b.u, b.y -> a.u (direct feedthrough)")
    assert not (tmp_path / "a.csv").exists()


def test_loop_through_an_output_without_feedthrough_runs(tmp_path, types_fmu):
    """Types.x depends on no input: a.x -> b.u, b.y -> a.u is a loop of the graph but not algebraic."""
    p = _types_pair(tmp_path, types_fmu, [("a.x", "b.u"), ("b.y", "a.u")])
    code, _, err = cosim(["run", p, "--quiet", "--csv", "a.csv", "--record", "a.x,a.y,b.y"], tmp_path)
    assert code == 0, err
    head, v = read_csv(tmp_path / "a.csv")
    # b.y = k u depends directly on u: it is 2 a.x of the same communication point in every row
    np.testing.assert_allclose(v[:, head.index("b.y")], 2.0 * v[:, head.index("a.x")], rtol=1e-12)
    assert len(v) == 4


def test_algebraic_loop_allowed_on_request(tmp_path, types_fmu):
    p = _types_pair(tmp_path, types_fmu, [("a.y", "b.u"), ("b.y", "a.u")], "allow_algebraic_loops = true")
    code, _, err = cosim(["run", p, "--quiet", "--csv", "a.csv", "--record", "a.y,b.y"], tmp_path)
    assert code == 0, err
    assert len(read_csv(tmp_path / "a.csv")[1]) == 4


# ----------------------------------------------------------------------------- outputs
TABLE_SYSTEM = """
[system]
stop_time = 1.0
macro_step = 0.1
[components.tab]
model = "Table"
parameters = { file = "tab.csv" }
[components.m]
model = "CoupledMass"
[[connections]]
from = "tab.u"
to = "m.x_other"
"""


@pytest.mark.parametrize("case", ["system_file", "fmu_of_system", "table_input", "csv_is_rrd"])
def test_output_that_is_an_input_is_refused_and_the_input_kept(tmp_path, types_fmu, case):
    fmu = tmp_path / "T.fmu"
    fmu.write_bytes(types_fmu.read_bytes())
    if case == "table_input":
        sys_path = tmp_path / "tab.toml"
        sys_path.write_text(TABLE_SYSTEM)
        (tmp_path / "tab.csv").write_text("t,u\n0,0.1\n1,0.2\n")
        args, victim, culprit = ["--csv", "./tab.csv"], tmp_path / "tab.csv", "tab.file"
    else:
        sys_path = tmp_path / "one.toml"
        sys_path.write_text('[system]\nstop_time = 0.3\nmacro_step = 0.1\n[components.a]\nfmu = "T.fmu"\n')
        if case == "system_file":
            args, victim, culprit = ["--csv", sys_path.name], sys_path, "the system file"
        elif case == "fmu_of_system":
            args, victim, culprit = ["--rrd", "T.fmu"], fmu, "the FMU of a"
        else:
            args, victim, culprit = ["--csv", "out.x", "--rrd", "./out.x"], None, "name the same file"
    before = victim.read_bytes() if victim else None
    code, _, err = cosim(["run", sys_path, "--master", "inprocess", "--quiet", *args], tmp_path)
    assert code == 2
    one_line(err, culprit)
    if victim is not None:
        assert victim.read_bytes() == before
    else:
        assert not (tmp_path / "out.x").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("case, message", [
    ("empty_csv", "--csv: empty path"),
    ("empty_rrd", "--rrd: empty path"),
    ("csv_dir", "is a directory"),
    ("rrd_dir", "is a directory"),
    ("under_file", "is a file, not a folder"),
    ("fifo", "is a FIFO or socket"),
    ("unwritable", "cannot write the CSV file /proc/nothere/a.csv"),
    ("rrd_and_connect", "--rrd and --connect: give one of them"),
    ("bad_url", "--connect 'garbage': expected rerun+http://HOST:PORT/proxy"),
    ("bad_port", "--connect 'rerun+http://127.0.0.1:99999/proxy': not a URL"),
    ("no_viewer", "no Rerun viewer there"),
    ("bad_name", "cannot name the default CSV file"),
])
def test_output_paths(osc, tmp_path, case, message):
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("keep me")
    if case == "fifo":
        os.mkfifo(tmp_path / "out.fifo")
    args = {
        "empty_csv": ["--csv", ""], "empty_rrd": ["--rrd", ""], "csv_dir": ["--csv", "adir"],
        "rrd_dir": ["--rrd", "adir"], "under_file": ["--csv", "afile/a.csv"], "fifo": ["--csv", "out.fifo"],
        "unwritable": ["--csv", "/proc/nothere/a.csv"],
        "rrd_and_connect": ["--rrd", "a.rrd", "--connect", "rerun+http://127.0.0.1:9876/proxy"],
        "bad_url": ["--connect", "garbage"], "bad_port": ["--connect", "rerun+http://127.0.0.1:99999/proxy"],
        "no_viewer": ["--connect", f"rerun+http://127.0.0.1:{_free_port()}/proxy"],
        "bad_name": [],
    }[case]
    system = osc
    if case == "bad_name":
        system = tmp_path / "n.toml"
        system.write_text(OSC.read_text().replace('name = "oscillator"', 'name = "../escape"'))
    code, _, err = cosim(["run", system, "--master", "inprocess", "--quiet", *args], tmp_path)
    assert code == 2
    one_line(err, message)
    assert (tmp_path / "afile").read_text() == "keep me"
    assert not list(tmp_path.glob("*.csv")) and not list(tmp_path.glob("*.rrd"))
    assert not (tmp_path.parent / "escape.csv").exists()


def test_viewer_that_accepts_but_never_answers_is_a_bounded_fault(osc, tmp_path):
    """A TCP port that accepts and says nothing (not a Rerun viewer): rerun connects lazily, so the
    failure comes at the first flush, which waits at most 10 s; one line, the CSV kept."""
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    srv.settimeout(0.5)
    stop, conns = threading.Event(), []

    def accept() -> None:
        while not stop.is_set():
            try:
                conns.append(srv.accept()[0])
            except OSError:
                pass

    th = threading.Thread(target=accept, daemon=True)
    th.start()
    try:
        url = f"rerun+http://127.0.0.1:{srv.getsockname()[1]}/proxy"
        code, _, err = cosim(["run", osc, "--master", "inprocess", "--quiet", "--stop-time", "0.1", "--csv", "a.csv",
                              "--connect", url], tmp_path, timeout=90)
    finally:
        stop.set()
        th.join(5)
        for c in conns:
            c.close()
        srv.close()
    assert code == 1
    # the recorder fails at its first flush: as it starts (the CSV then holds no rows and says so),
    # or, on a loaded machine where the start-up flush went through, at a later one (the line then
    # names the time of the CSV's last row); either way the CSV is a valid table of what it says
    line = one_line(err, f"cannot write the recording to the viewer at {url}")
    head, rows = read_csv(tmp_path / "a.csv")
    assert head[0] == "time"
    if len(rows):
        assert f"results up to t={rows[-1][0]:.9g} s saved in a.csv" in line, line
    else:
        assert "a.csv holds no rows" in line, line


@pytest.mark.parametrize("flag", ["--csv", "--rrd"])
def test_full_device_is_a_fault_with_one_line(osc, tmp_path, flag):
    """/dev/full: every write fails with ENOSPC; one line saying nothing was saved there, exit 1."""
    code, _, err = cosim(["run", osc, "--master", "inprocess", "--quiet", "--stop-time", "0.1", flag, "/dev/full"],
                         tmp_path, timeout=60)
    assert code == 1
    one_line(err, "/dev/full", "No space left on device", "holds no rows")


def test_file_that_cannot_grow_is_cut_to_its_last_whole_block_and_said_partial(osc, tmp_path):
    """A file size limit (EFBIG, like a disk that fills mid-run): the CSV stays a valid table up to the
    time the message names; the other output keeps everything up to the stop."""
    code, _, err = cosim(["run", osc, "--master", "inprocess", "--quiet", "--csv", "a.csv"], tmp_path,
                         limit_file_bytes=200_000)
    assert code == 1
    line = one_line(err, "cannot write the CSV file a.csv", "a.csv is partial: rows up to t=")
    t_saved = float(line.split("rows up to t=")[1].split(" s")[0])
    head, v = read_csv(tmp_path / "a.csv")
    assert head[0] == "time" and v[-1, 0] == pytest.approx(t_saved, abs=1e-9)
    assert len(v) == round(t_saved / 1e-3) + 1
    np.testing.assert_allclose(np.diff(v[:, 0]), 1e-3, rtol=0, atol=1e-12)


def test_full_disk_under_rrd_does_not_hang(osc, tmp_path):
    code, _, err = cosim(["run", osc, "--master", "inprocess", "--quiet", "--rrd", "a.rrd"], tmp_path,
                         limit_file_bytes=200_000, timeout=90)
    assert code == 1
    one_line(err, "cannot write the recording to a.rrd")


def test_rerun_off_with_rrd_says_no_recording_and_keeps_the_results(osc, tmp_path):
    code, out, err = cosim(["run", osc, "--master", "inprocess", "--stop-time", "0.1", "--rrd", "a.rrd"], tmp_path,
                           env={"RERUN": "off"})
    assert code == 0
    one_line(err, "RERUN=off", "no recording written to a.rrd")
    assert not (tmp_path / "a.rrd").exists() and "wrote a.rrd" not in out
    assert "wrote oscillator.csv" in out and len(read_csv(tmp_path / "oscillator.csv")[1]) == 101


# ----------------------------------------------------------------------------- CSV quoting
@settings(max_examples=40, deadline=None, derandomize=True)
@given(names=st.lists(st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
                              min_size=1, max_size=12), min_size=1, max_size=5, unique=True),
       values=st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=5, max_size=5),
       text=st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12))
def test_csv_round_trips_any_name_and_value(tmp_path_factory, names, values, text):
    """RFC 4180 quoting: commas, quotes, newlines, spaces in names or String values read back the same;
    numbers read back to the same double."""
    from cosim.core.description import RunDescription

    FakeEx = RunDescription("q", 0.0, 1.0, 0.1, 10, 1, "jacobi", tuple(names), ("m.s",))

    path = tmp_path_factory.mktemp("q") / "q.csv"
    w = CSVWriter(path, flush_every=3)
    w.start(FakeEx)
    rows = [np.array(values[:len(names)] + [0.0] * (len(names) - len(values[:len(names)])))
            for _ in range(4)]
    for k, r in enumerate(rows):
        w.record(k, 0.1 * k, r, (text,))
    w.finish(FakeEx, None)
    with open(path, newline="", encoding="utf-8") as f:
        back = list(csv.reader(f))
    assert back[0] == ["time", *names, "m.s"]
    assert len(back) == 5
    for k, (r, b) in enumerate(zip(rows, back[1:])):
        assert float(b[0]) == 0.1 * k and [float(x) for x in b[1:-1]] == r.tolist() and b[-1] == text


# ----------------------------------------------------------------------------- recording flush
def test_sigkill_mid_run_leaves_the_time_series_up_to_the_last_batch(osc, tmp_path):
    """The recorder flushes every 2000 rows (or 2 s): a SIGKILL loses at most the last batch."""
    from cosim.observers.rrd import read_scalars

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    a, rrd = tmp_path / "a.csv", tmp_path / "a.rrd"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(osc), "--master", "inprocess", "--quiet",
                             "--stop-time", "10000", "--csv", str(a), "--rrd", str(rrd)], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and (not a.exists() or a.stat().st_size < 1_500_000):
            time.sleep(0.1)
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.kill()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    head, v = read_csv(a)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "RRD file has no footer": expected after a kill
        t, x = read_scalars(rrd)["mass1/x"]
    assert len(v) > 8000
    # every batch of 2000 rows was flushed: at most one batch (plus the CSV's last block) is missing
    assert len(t) >= len(v) - 2000 - 200
    np.testing.assert_array_equal(t, np.round(v[:len(t), 0] * 1e9).astype(np.int64))
    np.testing.assert_array_equal(x[:, 0], v[:len(t), head.index("mass1.x")])


# ----------------------------------------------------------------------------- Python API
class Gain(Component):
    """y = 2 u after each step (no direct feedthrough)."""

    model_name = "Gain"

    def declare_ports(self):
        return [input_port("u", "m"), output_port("y", "m")]

    def on_step(self, t, h):
        self["y"] = 2.0 * self["u"] + 1.0


def _pair(**kw) -> System:
    s = System(stop_time=kw.pop("stop_time", 0.1), macro_step=kw.pop("macro_step", 0.01), **kw)
    s.add("m", model="CoupledMass", parameters={"x0": 0.1})
    s.add("g", component=Gain())
    s.connect("m.x", "g.u")
    return s


@pytest.mark.parametrize("master", ["inprocess", "fmu"])
def test_run_after_terminate_is_a_clear_error(master):
    ex = _pair().build(master)
    ex.run()
    ex.terminate()
    for call in (ex.run, ex.start, ex.save_state):
        with pytest.raises(ExecutionClosed, match=r"execution 'system' is terminated .* build the system again"):
            call()


def test_run_twice_is_an_error_not_one_row_and_continuing_works():
    ex = _pair().build("inprocess")
    r1 = ex.run(until_step=4)
    r2 = ex.run()
    assert len(r1.time) == 5 and r2.time[0] == pytest.approx(0.04) and len(r2.time) == 7
    with pytest.raises(ConfigurationError, match=r"the run already reached its end at t=0.1 s"):
        ex.run()
    with pytest.raises(ConfigurationError, match=r"until_step must be an integer"):
        _pair().build("inprocess").run(until_step=2.5)


@pytest.mark.parametrize("call, message", [
    (lambda s: s.add(5, model="CoupledMass"), r"System.add: name must be a component name string, got int 5"),
    (lambda s: s.add("c", model="CoupledMass", parameters=[("m", 1.0)]),
     r"System.add: parameters must be a dict of parameter names to values, got list"),
    (lambda s: s.add("c", model="CoupledMass", parameters={1: 2.0}), r"parameter names must be strings, got 1"),
    (lambda s: s.add("c", model=3), r"System.add: model must be a model name string, got int 3"),
    (lambda s: s.add("c", model="CoupledMass", step_multiple=1.5), r"step_multiple must be an integer, got 1.5"),
    (lambda s: s.connect(("m", "x"), "g.u"), r"System.connect: source must be 'component.output'"),
    (lambda s: s.connect("m.x", None), r"System.connect: target must be 'component.input'"),
])
def test_wrong_argument_types(call, message):
    with pytest.raises(ArgumentTypeError, match=message) as info:
        call(_pair())
    assert isinstance(info.value, TypeError) and isinstance(info.value, CosimError)


def test_numpy_numbers_are_accepted_as_times_and_multiples():
    ref = _pair(stop_time=0.1, macro_step=0.01).build("inprocess").run()
    s = _pair(stop_time=np.float32(0.1), macro_step=np.float32(0.01), record_every=np.int64(1))
    s.components["g"].step_multiple = np.int32(1)
    r = s.build("inprocess").run()
    np.testing.assert_array_equal(r.time, ref.time)  # float32 0.01 taken as 0.01, not 0.00999999977
    np.testing.assert_array_equal(r.values, ref.values)
    assert len(_pair(stop_time=np.int64(1), macro_step=np.float16(0.5)).build("inprocess").run().time) == 3


def test_restoring_another_executions_snapshot_is_a_clear_error():
    a, b = _pair().build("inprocess"), _pair().build("inprocess")
    a.run(until_step=3)
    b.run(until_step=3)
    snap = a.save_state()
    with pytest.raises(ConfigurationError, match=r"the snapshot is of execution 'system' \(another build\)"):
        b.restore_state(snap)
    with pytest.raises(ConfigurationError, match=r"expected a snapshot from save_state\(\), got dict"):
        b.restore_state({"n": 3})
    a.restore_state(snap)  # its own: fine
    assert a.n == 3


def test_run_without_table_keeps_no_rows_but_feeds_the_observers(tmp_path):
    out = tmp_path / "a.csv"
    r = _pair().build("inprocess", observers=[CSVWriter(out)]).run(table=False)
    assert r.values.shape == (0, len(r.columns)) and r.steps == 10
    assert len(read_csv(out)[1]) == 11


def test_order_object_listing_a_slave_twice_is_refused():
    from cosim.algorithms import GaussSeidel

    s = _pair(algorithm=GaussSeidel(order=["m", "g", "m"]))
    with pytest.raises(ConfigurationError, match=r"order lists \['m'\] more than once"):
        s.build("inprocess")
