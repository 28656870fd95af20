"""FMI conformance of our FMUs and of the master's FMU import."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli.main import main as cosim_main
from cosim.slaves.fmi2 import FMUSlave


@pytest.fixture(scope="module")
def mass_fmu(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fmus13")
    assert cosim_main(["build", "--out", str(out), "--model", "CoupledMass"]) == 0
    return out / "CoupledMass.fmu"


def test_outputs_are_computed_in_initialization_mode(mass_fmu):
    """Outputs are InitialUnknowns: in Initialization Mode they follow the parameters and inputs set."""
    s = FMUSlave("mass", mass_fmu)
    try:
        s.setup(0.0, 1.0)
        s.set_parameters({"x0": 0.1, "kc": 5.0})
        s.enter_initialization()
        s.writer(["x_other"])(np.array([0.3]))
        read = s.reader(["x", "F_coupling"])
        np.testing.assert_allclose(read(), [0.1, 1.0], rtol=1e-15)
        s.writer(["x_other"])(np.array([0.5]))  # an input set again in Initialization Mode
        np.testing.assert_allclose(read(), [0.1, 2.0], rtol=1e-15)
        s.exit_initialization()
        np.testing.assert_allclose(read(), [0.1, 2.0], rtol=1e-15)
        s.do_step(0.0, 0.01)
        assert read()[0] != 0.1
    finally:
        s.terminate()


def _csv(path: Path) -> tuple[list[str], list[list[str]]]:
    import csv

    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def test_termination_request_ends_the_run_normally(types_fmu, tmp_path, capsys):
    """fmi2Discard with fmi2Terminated (Reference FMU Stair at t = 9): a normal end, last row kept."""
    from fmpy import simulate_fmu

    toml = tmp_path / "stop.toml"
    toml.write_text(f'[system]\nstop_time = 2.0\nmacro_step = 0.1\n[components.m]\nfmu = "{types_fmu}"\n'
                    '[components.m.parameters]\nstop_at = 1.05\n')
    out = tmp_path / "stop.csv"
    assert cosim_main(["run", str(toml), "--csv", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "slave 'm' requested termination at t=1.05 s" in err and "ended there normally" in err
    head, rows = _csv(out)
    t = np.array([float(r[0]) for r in rows])
    assert t[-1] == 1.05 and len(t) == 12
    ref = simulate_fmu(str(types_fmu), start_values={"stop_at": 1.05}, output_interval=0.1)
    np.testing.assert_allclose(t, ref["time"], rtol=0, atol=1e-12)
    for name in ("x", "count", "colour", "after_event"):
        col = np.array([float(r[head.index(f"m.{name}")]) for r in rows])
        np.testing.assert_allclose(col, ref[name].astype(float), rtol=1e-12, atol=0, err_msg=name)


# ---------------------------------------------------------------- 13.4 types, 13.5 start values
def _types_system(types_fmu, **kw):
    from cosim.system.system import System

    s = System(stop_time=0.3, macro_step=0.1, **kw)
    s.add("a", fmu=types_fmu)
    s.add("b", fmu=types_fmu, parameters={"b_in": True, "k": 3.0})
    return s


def test_enumeration_and_string_outputs_are_recorded(types_fmu, tmp_path):
    from cosim.observers.base import CSVWriter

    s = _types_system(types_fmu)
    out = tmp_path / "t.csv"
    with s.build("fmu", observers=[CSVWriter(out)]) as ex:
        r = ex.run()
    assert "a.colour" in r.columns and "a.count" in r.columns
    np.testing.assert_array_equal(r.column("a.count"), [3, 4, 5, 6])
    np.testing.assert_array_equal(r.column("a.colour"), [1, 2, 3, 1])
    assert r.text_columns == ["a.s_out", "b.s_out"]
    assert r.text_column("a.s_out") == ["step:3", "step:4", "step:5", "step:6"]
    head, rows = _csv(out)
    assert head[-2:] == ["a.s_out", "b.s_out"] and [row[-2] for row in rows] == r.text_column("a.s_out")


def test_string_to_string_connection_moves_text(types_fmu):
    s = _types_system(types_fmu)
    s.connect("a.s_out", "b.s_in")
    with s.build("fmu") as ex:
        r = ex.run()
    # b passes its String input through (b_in = true, set as an input start value)
    assert r.text_column("b.s_out") == r.text_column("a.s_out")


def test_integer_and_boolean_to_real_need_an_explicit_conversion(types_fmu):
    from cosim.errors import ConfigurationError

    s = _types_system(types_fmu)
    s.connect("a.count", "b.u")
    with pytest.raises(ConfigurationError, match=r'a.count -> b.u: type mismatch, Integer to Real '
                                                 r'\(ask for a conversion with convert = "real"\)'):
        s.build("fmu")
    s = _types_system(types_fmu)
    s.connect("a.count", "b.u", convert="real")
    with s.build("fmu") as ex:
        r = ex.run()
    np.testing.assert_array_equal(r.column("b.y"), 3.0 * r.column("a.count"))  # y = k u, feedthrough
    s = _types_system(types_fmu)
    s.connect("a.after_event", "b.u", convert="real").connect("a.x", "b.i_in", convert="integer")
    with s.build("fmu") as ex:
        r = ex.run(until_step=1)
    assert r.column("b.y")[-1] == 0.0 and r.column("b.count")[-1] == 3 + 1 + 1  # round(x=0.905) = 1
    s = _types_system(types_fmu)
    s.connect("a.s_out", "b.u", convert="real")
    with pytest.raises(ConfigurationError, match=r"convert = 'real' takes a numeric source to a Real input, "
                                                 r"not String to Real"):
        s.build("fmu")


def test_convert_key_in_a_system_file(types_fmu, tmp_path):
    from cosim.system.system import System

    toml = tmp_path / "c.toml"
    toml.write_text(f'[system]\nstop_time = 0.2\nmacro_step = 0.1\n[components.a]\nfmu = "{types_fmu}"\n'
                    f'[components.b]\nfmu = "{types_fmu}"\n'
                    '[[connections]]\nfrom = "a.count"\nto = "b.u"\nconvert = "real"\n')
    with System.from_toml(toml).build("fmu") as ex:
        r = ex.run()
    np.testing.assert_array_equal(r.column("b.y"), 2.0 * r.column("a.count"))


def test_a_variable_without_unit_connects_to_one_with_a_unit(types_fmu, c_fmu):
    """FMI: no unit means not declared (not dimensionless): compatible with any unit."""
    from cosim.system.system import System

    s = System(stop_time=0.2, macro_step=0.1)
    s.add("lag", fmu=c_fmu, parameters={"y0": 2.0})
    s.add("t", fmu=types_fmu)
    s.connect("lag.y", "t.u")  # K -> (no unit)
    with s.build("fmu") as ex:
        r = ex.run()
    assert r.column("t.y")[0] == pytest.approx(4.0)


def test_start_values_on_inputs_and_approx_variables(types_fmu):
    from cosim.system.system import System

    s = System(stop_time=0.1, macro_step=0.1)
    s.add("m", fmu=types_fmu, parameters={"u": 0.5, "x": 2.0, "i_in": 1})  # input, initial="approx", input
    with s.build("fmu") as ex:
        r = ex.run()
    assert r.column("m.y")[0] == 1.0 and r.column("m.x")[0] == 2.0 and r.column("m.count")[0] == 4


def test_start_value_outside_min_max_is_an_error(types_fmu):
    from cosim.errors import ConfigurationError
    from cosim.system.system import System

    for name, value, rng in (("k", 11.0, r"\[0, 10\]"), ("n", -1, r"\[0, 5\]")):
        s = System(stop_time=0.1, macro_step=0.1)
        s.add("m", fmu=types_fmu, parameters={name: value})
        with pytest.raises(ConfigurationError, match=rf"m \(Types.fmu\): start value {name} = {value} is "
                                                     rf"outside its range {rng}"):
            s.build("fmu")
    s = System(stop_time=0.1, macro_step=0.1)
    s.add("m", fmu=types_fmu, parameters={"y": 1.0})
    with pytest.raises(ConfigurationError, match=r"m: y cannot take a start value \(output, variability "
                                                 r"continuous, initial calculated\)"):
        s.build("fmu")


# ---------------------------------------------------------------- 13.6 DefaultExperiment
def test_default_experiment_gives_the_times_of_a_single_fmu_system(types_fmu, tmp_path, capsys):
    toml = tmp_path / "one.toml"
    toml.write_text(f'[components.m]\nfmu = "{types_fmu}"\n')
    out = tmp_path / "one.csv"
    assert cosim_main(["run", str(toml), "--csv", str(out)]) == 0
    err = capsys.readouterr().err
    assert "start time 0 s, stop time 2 s, macro step 0.1 s from the DefaultExperiment of Types.fmu" in err
    _, rows = _csv(out)
    assert len(rows) == 21 and float(rows[-1][0]) == 2.0
    # the file's times win; with two members the master's defaults are used, and it says so
    toml.write_text(f'[system]\nstop_time = 0.5\n[components.m]\nfmu = "{types_fmu}"\n'
                    f'[components.n]\nfmu = "{types_fmu}"\n')
    assert cosim_main(["run", str(toml), "--csv", str(out)]) == 0
    err = capsys.readouterr().err
    assert ("no start time, macro step given (DefaultExperiments are used for single-FMU systems only): "
            "using the master's default start time 0 s, macro step 0.001 s") in err
    assert len(_csv(out)[1]) == 501


def test_inspect_notes_undeclared_units(types_fmu, capsys):
    assert cosim_main(["inspect", str(types_fmu)]) == 0
    out = capsys.readouterr().out
    assert "| `u` | input | Real | 1 | (none) |" in out and "connects to any unit" in out
    assert "| `x` | output | Real | 1 | m |" in out
