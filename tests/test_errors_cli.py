"""Bad input gets one clear line naming the culprit; results up to a failure are kept."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from components.base import Component, input_port, output_port
from cosim.cli.main import main as cosim_main
from cosim.errors import ConfigurationError, Interrupted, SlaveStepError
from cosim.observers.base import CSVWriter
from cosim.observers.rerun import RerunRecorder
from cosim.observers.rrd import read_scalars
from cosim.system.system import System

ROOT = Path(__file__).resolve().parent.parent


def write_system(tmp_path: Path, c_fmu: Path, connections: list[tuple[str, str]], extra: str = "",
                 src_fmu: str | None = None, lag_params: str = "k = 2.0") -> Path:
    conns = "\n".join(f'[[connections]]\nfrom = "{a}"\nto = "{b}"\n' for a, b in connections)
    text = f"""
[system]
stop_time = 1.0
macro_step = 0.01
{extra}

[components.src]
fmu = "{src_fmu or c_fmu}"
parameters = {{ y0 = 300.0, k = 1e-9 }}

[components.lag]
fmu = "{c_fmu}"
parameters = {{ {lag_params} }}

{conns}
"""
    p = tmp_path / "sys.toml"
    p.write_text(text)
    return p


def run_cli(args: list[str], capsys) -> tuple[int, str]:
    code = cosim_main(args)
    err = capsys.readouterr().err.strip()
    return code, err


def one_line(err: str) -> str:
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("cosim: ")
    return lines[0]


def test_missing_fmu_file(tmp_path, c_fmu, capsys):
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.u")], src_fmu=str(tmp_path / "nothere.fmu"))
    code, err = run_cli(["run", str(p), "--quiet"], capsys)
    assert code == 2
    assert "slave 'src': FMU file not found" in one_line(err)


def test_file_that_is_not_a_zip(tmp_path, c_fmu, capsys):
    bad = tmp_path / "bad.fmu"
    bad.write_text("not a zip")
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.u")], src_fmu=str(bad))
    code, err = run_cli(["run", str(p), "--quiet"], capsys)
    assert code == 2 and "is not an FMU (not a zip archive)" in one_line(err)


def test_fmu_without_cosimulation_is_model_exchange_and_its_missing_binary_is_named(tmp_path, c_fmu, capsys):
    me = tmp_path / "me.fmu"
    md = (ROOT / "tests/data/cfmu/modelDescription.xml").read_text()
    md = md.replace('<CoSimulation modelIdentifier="lag"', '<ModelExchange modelIdentifier="lag"')
    with zipfile.ZipFile(me, "w") as z:
        z.writestr("modelDescription.xml", md)
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.u")], src_fmu=str(me))
    code, err = run_cli(["run", str(p), "--quiet"], capsys)
    assert code == 2 and "slave 'src': cannot load the binary of" in one_line(err)


@pytest.mark.parametrize("conn, message", [
    (("nope.y", "lag.u"), r"no component 'nope'; components are: src, lag"),
    (("src.yy", "lag.u"), r"src has no port 'yy'; its outputs are: y, v"),
    (("src.y", "lag.y"), r"connection target 'lag.y' is an output, expected an input"),
    (("src.y", "lag.count"), r"src.y -> lag.count: type mismatch, Real to Integer"),
    (("src.y", "lag.T_degC"), r"src.y -> lag.T_degC: unit mismatch, K to degC"),
    (("src.v", "lag.u"), r"src.v -> lag.u: size mismatch, 2 value\(s\) to 1"),
])
def test_bad_connections(tmp_path, c_fmu, capsys, conn, message):
    p = write_system(tmp_path, c_fmu, [conn])
    code, err = run_cli(["run", str(p), "--quiet"], capsys)
    assert code == 2
    import re

    assert re.search(message, one_line(err)), err


def test_input_with_two_sources(tmp_path, c_fmu, capsys):
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.u"), ("src.v[1]", "lag.u")])
    code, err = run_cli(["run", str(p), "--quiet"], capsys)
    assert code == 2 and "input lag.u has two sources: src.y and src.v[1]" in one_line(err)


def test_every_problem_listed_at_once(tmp_path, c_fmu, capsys):
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.T_degC"), ("src.v", "lag.u"), ("x.y", "lag.u")],
                     lag_params="k = 2.0, kk = 1.0")
    code, err = run_cli(["run", str(p), "--quiet"], capsys)
    line = one_line(err)
    assert code == 2 and "4 problems" in line
    assert "no parameter 'kk'" in line and "unit mismatch" in line and "size mismatch" in line and "no component 'x'" in line


@pytest.mark.parametrize("args, message", [
    (["--macro-step", "0"], "macro step must be a number > 0 s"),
    (["--macro-step", "-0.1"], "macro step must be a number > 0 s"),
    (["--stop-time", "-1"], "stop time -1.0 s must be after start time 0.0 s"),
    (["--macro-step", "0.3"], "is not a whole number of macro steps"),
])
def test_bad_times(tmp_path, c_fmu, capsys, args, message):
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.u")])
    code, err = run_cli(["run", str(p), "--quiet", *args], capsys)
    assert code == 2 and message in one_line(err)


def test_unknown_model_and_parameter(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text('[system]\nstop_time=1.0\n[components.a]\nmodel="Nope"\n[components.b]\nmodel="CoupledMass"\nparameters={mass=1.0}\n')
    code, err = run_cli(["run", str(p), "--quiet", "--master", "inprocess"], capsys)
    line = one_line(err)
    assert code == 2 and "no component model 'Nope'; models are: CoupledMass" in line


def test_bad_parameter_value(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text('[system]\nstop_time=1.0\n[components.b]\nmodel="CoupledMass"\nparameters={m=-2.0, mass=1}\n')
    for master in ("inprocess", "fmu"):
        code, err = run_cli(["run", str(p), "--quiet", "--master", master], capsys)
        line = one_line(err)
        assert code == 2 and "no parameter 'mass'; parameters are: m, k, c, kc, x0, v0" in line


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_step_failure_names_slave_and_time_and_keeps_results(tmp_path, c_fmu, capsys):
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.u")], lag_params="k = 2.0, fail_time = 0.5")
    a, rrd = tmp_path / "a.csv", tmp_path / "a.rrd"
    code, err = run_cli(["run", str(p), "--quiet", "--csv", str(a), "--rrd", str(rrd)], capsys)
    line = one_line(err)
    assert code == 1
    assert "slave 'lag': step at t=0.5 s failed: lag: deliberate failure" in line
    assert f"results up to t=0.5 s saved in {a}" in line
    head, v = read_csv(a)
    assert v[-1, 0] == pytest.approx(0.5) and len(v) == 51
    rec = read_scalars(rrd)
    t, y = rec["lag/y"]
    assert t[-1] == 500_000_000 and len(t) == 51
    np.testing.assert_array_equal(y[:, 0], v[:, head.index("lag.y")])


def test_nan_output_stops_with_slave_port_and_time(tmp_path, c_fmu, capsys):
    p = write_system(tmp_path, c_fmu, [("src.y", "lag.u")], lag_params="k = 2.0, nan_time = 0.3")
    a = tmp_path / "a.csv"
    code, err = run_cli(["run", str(p), "--quiet", "--csv", str(a)], capsys)
    line = one_line(err)
    assert code == 1 and "slave 'lag': output y is nan at t=0.3 s" in line
    _, v = read_csv(a)
    assert v[-1, 0] == pytest.approx(0.29)


def test_rrd_reads_back_same_values_as_csv(oscillator_toml, tmp_path, capsys):
    a, rrd = tmp_path / "a.csv", tmp_path / "a.rrd"
    assert cosim_main(["run", str(oscillator_toml), "--master", "inprocess", "--csv", str(a),
                       "--rrd", str(rrd), "--quiet", "--stop-time", "2"]) == 0
    head, v = read_csv(a)
    rec = read_scalars(rrd)
    for col in head[1:]:
        comp, var = col.split(".")
        t, y = rec[f"{comp}/{var}"]
        np.testing.assert_array_equal(t, np.round(v[:, 0] * 1e9).astype(np.int64))
        np.testing.assert_array_equal(y[:, 0], v[:, head.index(col)])


class Bomb(Component):
    """Raises an exception (or a KeyboardInterrupt) when stepped at t >= t_fail."""

    model_name = "Bomb"

    def __init__(self, t_fail, exc, **kw):
        super().__init__(**kw)
        self.t_fail, self.exc = t_fail, exc

    def declare_ports(self):
        return [input_port("u", "m"), output_port("y", "m")]

    def on_step(self, t, h):
        if t >= self.t_fail - 1e-12:
            raise self.exc
        self["y"] = 2.0 * self["u"]


@pytest.mark.parametrize("exc, expected", [(RuntimeError("boom"), SlaveStepError), (KeyboardInterrupt(), Interrupted)])
def test_exception_leaves_readable_recording_and_csv(tmp_path, exc, expected):
    s = System(stop_time=2.0, macro_step=0.01)
    s.add("m", model="CoupledMass", parameters={"x0": 0.1})
    s.add("b", component=Bomb(0.7, exc))
    s.connect("m.x", "b.u")
    a, rrd = tmp_path / "a.csv", tmp_path / "a.rrd"
    ex = s.build("inprocess", observers=[CSVWriter(a), RerunRecorder(rrd, batch=7)])
    with pytest.raises(expected) as info:
        ex.run()
    if expected is SlaveStepError:
        assert "slave 'b': step at t=0.7 s failed: RuntimeError: boom" in str(info.value)
    head, v = read_csv(a)
    assert v[-1, 0] == pytest.approx(0.7)
    t, y = read_scalars(rrd)["b/y"]
    assert t[-1] == 700_000_000
    np.testing.assert_array_equal(y[:, 0], v[:, head.index("b.y")])


def test_ctrl_c_on_cli_keeps_results(tmp_path, oscillator_toml):
    a, rrd = tmp_path / "a.csv", tmp_path / "a.rrd"
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(oscillator_toml), "--master", "inprocess",
                             "--stop-time", "10000", "--csv", str(a), "--rrd", str(rrd)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            # a background job may inherit SIGINT ignored; a user's terminal does not
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    while time.time() < deadline and (not a.exists() or a.stat().st_size < 50_000):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 130, err
    assert "interrupted at t=" in err and "Traceback" not in err
    head, v = read_csv(a)
    t, y = read_scalars(rrd)["mass1/x"]
    assert len(v) > 100 and len(t) == len(v)
    np.testing.assert_array_equal(y[:, 0], v[:, head.index("mass1.x")])


@pytest.mark.parametrize("master", ["fmu", "inprocess"])
def test_initialisation_failure_names_component_and_parameters(master):
    """A check that needs two parameters runs at initialisation; over FMI it still reads as one line."""
    s = System(stop_time=0.1, macro_step=0.01)
    s.add("t", model="Thermal", parameters={"r_inner": 0.02})
    with pytest.raises(ConfigurationError, match=r"t.r_inner = 0.02, r_outer = 0.009733: expected r_inner < r_outer"):
        s.build(master).run()


def test_fmu_rejects_bad_parameter_and_keeps_working(tmp_path):
    """A rejected value (logged error, no exception across pythonfmu) leaves the process healthy."""
    import gc

    from cosim.errors import FMUError
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave

    for _ in range(3):
        s = FMUSlave("m", fmu_for("CoupledMass"))
        s.setup(0.0, 1.0)
        with pytest.raises(FMUError, match=r"m.m = -1.0: expected a finite number in \(0, inf\)"):
            s.set_parameters({"m": -1.0})
        s.terminate()
        gc.collect()


@pytest.mark.parametrize("params, message", [
    ('x0 = "abc"', r"x0( = 'abc')?: expected a Real"),
    ("x0 = [0.1, 0.2]", r"x0.*: expected a (scalar )?Real"),
    ("m = -1.0", r"m = -1.0: expected a finite number in \(0, inf\)"),
])
@pytest.mark.parametrize("master", ["fmu", "inprocess"])
def test_bad_parameter_values_both_masters(tmp_path, capsys, params, message, master):
    import re

    p = tmp_path / "s.toml"
    p.write_text(f'[system]\nstop_time=1.0\n[components.b]\nmodel="CoupledMass"\nparameters={{{params}}}\n')
    code, err = run_cli(["run", str(p), "--quiet", "--master", master, "--csv", str(tmp_path / "a.csv")], capsys)
    assert code == 2 and re.search(message, one_line(err)), err
    assert not (tmp_path / "a.csv").exists()  # nothing written for a rejected system


def test_boolean_parameter_rejects_strings(c_fmu, tmp_path):
    from cosim.errors import FMUError
    from cosim.slaves.fmi2 import FMUSlave

    s = FMUSlave("lag", c_fmu)
    s.setup(0.0, 1.0)
    with pytest.raises(FMUError, match=r"parameter k = 'false': expected a Real"):
        s.set_parameters({"k": "false"})
    with pytest.raises(FMUError, match=r"parameter k = True: expected a Real"):
        s.set_parameters({"k": True})
    s.terminate()


@pytest.mark.parametrize("text, message", [
    ("system = 5\n[components.a]\nmodel='CoupledMass'\n", "'system' must be a table"),
    ("[system]\nstop_time=1.0\n[components]\nmass1 = 3\n", "components.mass1: must be a table"),
    ("[system]\nstop_time=1.0\n[components.a]\nmodel='CoupledMass'\nparameters = 5\n", "'parameters' must be a table"),
    ("[system]\nstop_time=1.0\nrecord = 5\n[components.a]\nmodel='CoupledMass'\n", "record must be 'outputs', 'connected' or a list"),
    ("[system]\nstop_time=1.0\nrecord = 'all'\n[components.a]\nmodel='CoupledMass'\n", "record must be 'outputs', 'connected' or a list"),
    ("[system]\nstop_time=1.0\norder = 'a'\n[components.a]\nmodel='CoupledMass'\n", "order must be a list of component names"),
    ("[system]\nstop_time=1.0\nmacro_step = true\n[components.a]\nmodel='CoupledMass'\n", "macro step must be a number > 0 s"),
    ("connections = [1]\n[system]\nstop_time=1.0\n[components.a]\nmodel='CoupledMass'\n", "connections[0]: expected a table"),
    ("[system\nstop_time=1.0\n", "not valid TOML"),
])
def test_malformed_system_files(tmp_path, capsys, text, message):
    p = tmp_path / "s.toml"
    p.write_text(text)
    code, err = run_cli(["run", str(p), "--quiet", "--master", "inprocess"], capsys)
    assert code == 2 and message in one_line(err), err


def test_fmu_dir_must_hold_the_fmus(oscillator_toml, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the last run writes the default oscillator.csv in the current folder
    code, err = run_cli(["run", str(oscillator_toml), "--quiet", "--fmu-dir", str(tmp_path / "none")], capsys)
    assert code == 2 and "--fmu-dir" in one_line(err) and "no such folder" in err
    code, err = run_cli(["run", str(oscillator_toml), "--quiet", "--fmu-dir", str(tmp_path)], capsys)
    assert code == 2 and "no CoupledMass.fmu" in one_line(err)
    assert cosim_main(["build", "--out", str(tmp_path), "--model", "CoupledMass"]) == 0
    capsys.readouterr()
    code, err = run_cli(["run", str(oscillator_toml), "--quiet", "--fmu-dir", str(tmp_path), "--stop-time", "0.1"], capsys)
    assert code == 0 and err == ""
