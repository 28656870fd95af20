"""FMI 3.0 co-simulation import (cosim.slaves.fmi3) with an FMU of our own (tests/data/fmi3, C, compiled
here with gcc against fmpy's FMI 3 headers): every FMI 3 type, direct feedthrough, arrays, a
termination request, start values with min/max, FMU state; and the same run in fmpy."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components.base import Component, output_port, parameter
from cosim.errors import ConfigurationError, FMUError
from cosim.slaves.fmi3 import FMU3Slave, element_names, fmi_version, open_fmu
from cosim.slaves.fmi2 import FMUSlave
from cosim.system.system import System

from .fmi3_fixtures import compile_alltypes, have_gcc, pack, variant

pytestmark = pytest.mark.skipif(not have_gcc(), reason="gcc is needed to compile the test FMI 3 FMU")

ROOT = Path(__file__).resolve().parent.parent
INTS = ["i8", "u8", "i16", "u16", "i32", "u32", "i64", "u64"]


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> Path:
    return compile_alltypes(tmp_path_factory.mktemp("alltypes3"))


@pytest.fixture(scope="module")
def fmu(lib, tmp_path_factory) -> Path:
    return pack(lib, tmp_path_factory.mktemp("fmu") / "AllTypes3.fmu")


def test_element_names_follow_the_structured_convention_in_row_major_order():
    assert element_names("x", ()) == ["x"]
    assert element_names("u", (3,)) == ["u[1]", "u[2]", "u[3]"]
    assert element_names("A", (2, 3)) == ["A[1,1]", "A[1,2]", "A[1,3]", "A[2,1]", "A[2,2]", "A[2,3]"]
    # numpy's C order is FMI 3's serialisation order
    a = np.arange(24).reshape(2, 3, 4)
    names = element_names("a", a.shape)
    assert names[int(a[1, 2, 3])] == "a[2,3,4]"


def test_the_fmu_is_valid_for_fmpy(fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []
    assert fmi_version(fmu) == "3.0"


def test_variables_types_and_ports(fmu):
    s = open_fmu("a", fmu)
    assert isinstance(s, FMU3Slave)
    for t in INTS:
        assert s.variables[f"{t}_in"].type == "Integer"
        assert s.fmi_types[f"{t}_in"] == {"i": "Int", "u": "UInt"}[t[0]] + t[1:]
    assert s.fmi_types["f32_out"] == "Float32" and s.variables["f32_out"].type == "Real"
    assert s.variables["e_in"].type == "Enumeration" and (s.variables["e_in"].min, s.variables["e_in"].max) == (1, 3)
    assert s.ports["s_out"].type == "String"
    assert s.ports["u"].scalars == ["u[1]", "u[2]", "u[3]"] and s.ports["u"].size == 3
    assert s.ports["y"].unit == "m"
    assert s.ports["A"].scalars == element_names("A", (2, 3))
    assert [s.variables[n].start for n in s.ports["A"].scalars] == [1.0, 2, 3, 4, 5, 6]
    assert "bin_in" in s.variables and "bin_in" not in s.ports and "bin_out" not in s.ports
    assert s.ports["n"].causality == "parameter" and s.variables["n"].causality == "structuralParameter"
    # feedthrough from the model structure
    assert not s.no_feedthrough(["f64_out"]) and not s.no_feedthrough(["y[2]"])
    assert s.no_feedthrough(["x", "counter", "Asum"])
    # an FMI 2 file still gets the FMI 2 slave
    fmi2 = next((ROOT / "tests" / "data").rglob("*.fmu"), None)
    if fmi2 is not None and fmi_version(fmi2) == "2.0":
        assert isinstance(open_fmu("b", fmi2), FMUSlave)


START = {"f32_in": 0.75, "f64_in": 1.5, "i8_in": -100, "u8_in": 200, "i16_in": -30000, "u16_in": 60000,
         "i32_in": -7, "u32_in": 4_000_000_000, "i64_in": -2**40, "u64_in": 2**40, "b_in": True,
         "e_in": 3, "s_in": "hello", "u": [1.0, -2.0, 0.5], "k": 3.0, "A": [[1, 2, 3], [4, 5, 7]]}


def _system(fmu, algorithm="jacobi", **extra) -> System:
    s = System(macro_step=0.1, stop_time=1.0, algorithm=algorithm, name="chain")
    s.add("src", fmu=fmu, parameters=dict(START, **extra))
    s.add("dst", fmu=fmu, parameters={"k": 2.0})
    for t in INTS + ["f64", "b", "e", "s"]:
        s.connect(f"src.{t}_out", f"dst.{t}_in")
    s.connect("src.y", "dst.u")  # a whole array
    return s


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_every_type_through_two_fmus_with_direct_feedthrough(fmu, algorithm):
    ex = _system(fmu, algorithm).build(master="fmu")
    with ex:
        r = ex.run()
    assert r.time[-1] == pytest.approx(1.0) and len(r.time) == 11
    # dst's inputs come from src's direct-feedthrough outputs (= src's inputs), at every row
    for t in INTS + ["e"]:
        assert np.all(r.column(f"dst.{t}_out") == START[f"{t}_in"]), t
    # b_out = not b_in: src gives False, dst negates it back
    assert np.all(r.column("src.b_out") == 0.0) and np.all(r.column("dst.b_out") == 1.0)
    assert np.all(r.column("src.f32_out") == 1.5)  # 2 * 0.75 in float32, exact
    # f64: src.f64_out = 3 * 1.5, dst.f64_out = 2 * 4.5; y = k u through both FMUs
    assert np.all(r.column("dst.f64_out") == 9.0)
    for i, ui in enumerate(START["u"], 1):
        assert np.all(r.column(f"dst.y[{i}]") == 2.0 * 3.0 * ui)
    # Asum from the nested-list matrix parameter
    assert np.all(r.column("src.Asum") == 22.0) and np.all(r.column("dst.Asum") == 21.0)
    # the state integrates its (connected) input: x(t) = 4.5 t for dst (held input, Euler is exact)
    assert np.allclose(r.column("dst.x"), 4.5 * r.time, rtol=0, atol=1e-12)
    assert np.all(r.column("dst.counter") == np.arange(11))
    assert r.text_column("dst.s_out") == ["hello!!"] * 11
    assert "dst.bin_out" not in r.columns


def test_uint64_beyond_float_precision_is_read_exactly_up_to_2_53(fmu):
    ex = _system(fmu, u64_in=2**53).build(master="fmu")
    with ex:
        r = ex.run()
    assert r.column("dst.u64_out")[-1] == float(2**53)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_same_result_as_fmpy_on_the_same_grid(fmu, algorithm):
    from fmpy import simulate_fmu

    starts = {"f64_in": 1.25, "i16_in": -3, "u": [1, 2, 4], "k": 0.5, "b_in": True}
    s = System(algorithm=algorithm, name="one")  # times from the DefaultExperiment: 0..2, step 0.1
    s.add("m", fmu=fmu, parameters=starts)
    ex = s.build(master="fmu")
    with ex:
        r = ex.run()
    ref = simulate_fmu(str(fmu), start_values={k: (np.array(v, float) if isinstance(v, list) else v)
                                               for k, v in starts.items()},
                       output_interval=0.1, stop_time=2.0)
    assert len(ref) == len(r.time) == 21
    assert np.max(np.abs(ref["time"] - r.time)) <= 1e-12
    compared = 0
    for name in ref.dtype.names[1:]:
        shape = ref.dtype[name].shape
        col = ref[name].reshape(len(ref), -1)
        for k, elem in enumerate(element_names(name, shape)):
            np.testing.assert_allclose(r.column(f"m.{elem}"), col[:, k].astype(float), rtol=0, atol=1e-9)
            compared += 1
    assert compared == 18  # every numeric output, array elements one by one


def test_termination_request_ends_the_run_normally_keeping_the_row(fmu):
    s = System(macro_step=0.1, stop_time=2.0, name="stops")
    s.add("m", fmu=fmu, parameters={"stop_after": 0.5, "f64_in": 1.0})
    ex = s.build(master="fmu")
    with ex:
        r = ex.run()
    assert r.error is None and r.terminated is not None
    assert r.terminated.slave == "m" and r.terminated.time == pytest.approx(0.5)
    assert "requested termination at t=0.5 s" in str(r.terminated)
    assert r.time[-1] == pytest.approx(0.5) and r.column("m.x")[-1] == pytest.approx(0.5)
    assert r.column("m.counter")[-1] == 5


def test_cli_runs_the_fmu_with_default_settings_and_reports_the_termination(fmu, tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(f'[components.m]\nfmu = "{fmu}"\nparameters = {{ stop_after = 1.2 }}\n')
    p = subprocess.run([sys.executable, "-m", "cosim", "run", str(toml), "--csv", str(tmp_path / "o.csv")],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "requested termination at t=1.2 s" in p.stderr and "DefaultExperiment" in p.stderr
    head = (tmp_path / "o.csv").read_text().splitlines()
    assert head[0].split(",")[:4] == ["time", "m.f32_out", "m.f64_out", "m.i8_out"]
    assert "m.y[3]" in head[0] and "m.s_out" in head[0]
    assert head[-1].startswith("1.2")


@pytest.mark.parametrize("params,expected", [
    ({"k": 20.0}, r"m \(AllTypes3\.fmu\): start value k = 20\.0 is outside its range \[0, 10\]"),
    ({"i32_in": 1000}, r"start value i32_in = 1000 is outside its range \[-100, 100\]"),
    ({"kk": 1.0}, r"m: no parameter 'kk'; parameters are: k, n, stop_after"),
    ({"x": 1.0}, r"m: x cannot take a start value \(output"),
])
def test_bad_start_values_are_one_line_errors_naming_the_variable(fmu, params, expected):
    s = System(name="bad")
    s.add("m", fmu=fmu, parameters=params)
    with pytest.raises(ConfigurationError, match=expected) as e:
        s.build(master="fmu")
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("params,expected", [
    ({"i8_in": 300}, r"slave 'm': parameter i8_in = 300 does not fit Int8 \[-128, 127\]"),
    ({"u8_in": -1}, r"parameter u8_in = -1 does not fit UInt8"),
    ({"n": 4}, r"slave 'm': n is a structural parameter \(it fixes array sizes\); changing it from 3 is not supported"),
    ({"u": [1.0, 2.0]}, r"slave 'm': parameter u = \[1\.0, 2\.0\]: expected 3 values \(shape \(3,\)\)"),
    ({"b_in": 2}, r"parameter b_in = 2: expected a Boolean"),
    ({"s_in": 5}, r"parameter s_in = 5: expected a String"),
    ({"i16_in": 1.5}, r"parameter i16_in = 1\.5: expected an Int16"),
    ({"bin_in": "zz"}, r"parameter bin_in = 'zz': expected bytes or a hex string"),
])
def test_values_the_fmi3_type_cannot_hold_are_one_line_errors(fmu, params, expected):
    s = System(name="bad")
    s.add("m", fmu=fmu, parameters=params)
    ex = s.build(master="fmu")
    with pytest.raises(ConfigurationError, match=expected) as e:
        ex.start()
    assert "\n" not in str(e.value)


def test_binary_and_structural_start_values_that_fit_are_set(fmu):
    s = System(macro_step=0.1, stop_time=0.2, name="ok")
    s.add("m", fmu=fmu, parameters={"bin_in": "0a0b0c", "n": 3, "A[2,3]": 10.0})
    ex = s.build(master="fmu", isolate=False)  # in process: the test reads the FMU's Binary directly
    with ex:
        r = ex.run()
        m = ex.slaves["m"]
        assert m._fmu.getBinary([17]) == [b"\x0a\x0b\x0c"]
    assert r.column("m.Asum")[-1] == 1 + 2 + 3 + 4 + 5 + 10


def test_element_connections_and_unit_checks(fmu):
    s = System(macro_step=0.1, stop_time=0.3, name="elem")
    s.add("src", fmu=fmu, parameters={"u": [1.0, 2.0, 3.0], "k": 1.0})
    s.add("dst", fmu=fmu)
    s.connect("src.y[2]", "dst.f64_in")  # m to m
    s.connect("src.y[3]", "dst.u[1]")  # one element of an array input: the others keep their values
    ex = s.build(master="fmu")
    with ex:
        r = ex.run()
    assert np.all(r.column("dst.f64_out") == 2.0 * 2.0)
    assert [r.column(f"dst.y[{i}]")[-1] for i in (1, 2, 3)] == [6.0, 4.0, 6.0]
    bad = System(name="units")
    bad.add("src", fmu=fmu)
    bad.add("dst", fmu=fmu)
    bad.connect("src.x", "dst.f64_in")  # m.s to m
    bad.connect("src.s_out", "dst.f64_in")
    with pytest.raises(ConfigurationError, match=r"src.x -> dst.f64_in: unit mismatch, m.s to m.*"
                                                 r"src.s_out -> dst.f64_in: type mismatch, String to Real"):
        bad.build(master="fmu")


def test_fmu_state_round_trip_reruns_identically(fmu):
    s = System(macro_step=0.1, stop_time=1.0, name="state")
    s.add("m", fmu=fmu, parameters={"f64_in": 2.0})
    ex = s.build(master="fmu")
    with ex:
        ex.start()
        ex.run(until_step=4)
        snap = ex.save_state()
        first = ex.run().values
        ex.restore_state(snap)
        again = ex.run().values
    assert ex.slaves["m"].can_get_set_state
    np.testing.assert_array_equal(first[-1], again[-1])
    assert again[-1][list(ex.columns).index("m.counter")] == 10


@pytest.mark.parametrize("edit,expected", [
    ({r'<Float64 name="Asum"[^>]*/>': '<Float64 name="Asum" valueReference="37" causality="output"/>'
      '<Clock name="tick" valueReference="38" causality="input" intervalVariability="constant" '
      'intervalDecimal="0.1"/>'},
     r"slave 'm': AllTypes3\.fmu declares Clock variable 'tick'; FMI 3 clocks .* are not supported"),
    ({r"<CoSimulation [^>]*/>": '<ModelExchange modelIdentifier="AllTypes3"/>'},
     r"slave 'm': AllTypes3\.fmu has no co-simulation interface \(model exchange only\)"),
])
def test_unsupported_fmus_are_refused_with_one_line(lib, tmp_path, edit, expected):
    bad = pack(lib, tmp_path / "AllTypes3.fmu", variant(edit))
    with pytest.raises(FMUError, match=expected) as e:
        FMU3Slave("m", bad)
    assert "\n" not in str(e.value)
    toml = tmp_path / "s.toml"
    toml.write_text(f'[components.m]\nfmu = "{bad}"\n')
    p = subprocess.run([sys.executable, "-m", "cosim", "run", str(toml), "--quiet"], capture_output=True,
                       text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_a_failing_step_names_the_fmu_and_time(lib, tmp_path):
    # a step size <= 0 is refused by the FMU; the error carries the FMU's own message
    s = FMU3Slave("m", pack(lib, tmp_path / "AllTypes3.fmu"))
    s.setup(0.0, 1.0)
    s.set_parameters({})
    s.exit_initialization()
    from cosim.errors import SlaveStepError

    with pytest.raises(SlaveStepError, match=r"slave 'm': step at t=0 s failed: step size must be > 0"):
        s.do_step(0.0, 0.0)
    s.terminate()


# ====================================================================== FMI 3.0 export (pythonfmu3)
MIXED = '''
"""A component with every port type and vector ports (FMI 3 export tests)."""
import numpy as np

from components.base import Component, input_port, output_port, parameter


class Mixed(Component):
    """Vector and scalar ports of every type."""

    model_name = "Mixed"
    model_description = "every port type, vectors (cosim FMI 3 export tests)"

    def declare_ports(self):
        return [parameter("gain", [1.0, 2.0, 3.0], "1/s", "rates", size=3),
                parameter("label", "tag", "", "a label", type="String"),
                parameter("every", 2, "", "count every n-th step", type="Integer"),
                input_port("u", "m", "input vector", size=3),
                input_port("flag", "", "a switch", type="Boolean", start=False),
                input_port("n_in", "", "an integer", type="Integer", start=0),
                output_port("x", "m.s", "integrals", size=3),
                output_port("y", "m", "u scaled", size=3),
                output_port("counts", "", "counts", type="Integer", size=2, start=0),
                output_port("on", "", "flag echoed", type="Boolean", start=False),
                output_port("text", "", "label and step", type="String", start="")]

    def on_initialize(self, t0):
        self.state = {"x": np.zeros(3), "k": 0}
        self._outputs()

    def _outputs(self):
        self["x"] = self.state["x"].copy()
        self["y"] = self["gain"] * self["u"]
        self["counts"] = np.array([self.state["k"], self.state["k"] // self["every"]])
        self["on"] = bool(self["flag"])
        self["text"] = f"{self['label']}:{self.state['k'] + self['n_in']}"

    def on_step(self, t, h):
        # x' = gain * u with u held: exact over the step
        self.state["x"] = self.state["x"] + h * self["gain"] * self["u"]
        self.state["k"] += 1
        self._outputs()
'''

needs_pythonfmu3 = pytest.mark.skipif(
    __import__("importlib").util.find_spec("pythonfmu3") is None, reason="FMI 3 export needs pythonfmu3")


@pytest.fixture(scope="module")
def mixed_cls(tmp_path_factory):
    import importlib

    site = tmp_path_factory.mktemp("site")
    pkg = site / "fmi3userpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('"""Test package."""\n')
    (pkg / "mixed.py").write_text(MIXED)
    sys.path.insert(0, str(site))
    try:
        yield importlib.import_module("fmi3userpkg.mixed").Mixed
    finally:
        sys.path.remove(str(site))


@pytest.fixture(scope="module")
def exported(tmp_path_factory, mixed_cls):
    if __import__("importlib").util.find_spec("pythonfmu3") is None:
        pytest.skip("FMI 3 export needs pythonfmu3")
    from components.oscillator import CoupledMass
    from fmus.adapter import build_fmu

    out = tmp_path_factory.mktemp("fmi3fmus")
    return {"CoupledMass": build_fmu(CoupledMass, out, fmi=3), "Mixed": build_fmu(mixed_cls, out, fmi=3),
            "MixedArrays": build_fmu(mixed_cls, out, fmi=3, arrays=True, fmu_name="Mixed_arrays.fmu"),
            "CoupledMass2": build_fmu(CoupledMass, out, fmi=2, fmu_name="CoupledMass_fmi2.fmu")}


@needs_pythonfmu3
def test_exported_fmi3_fmus_validate_with_arrays_units_and_state(exported):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for f in ("CoupledMass", "Mixed", "MixedArrays"):
        assert validate_fmu(str(exported[f])) == [], f
    md = read_model_description(str(exported["MixedArrays"]))
    assert md.fmiVersion == "3.0" and md.generationTool.startswith("hooptruss-cosim")
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    v = {x.name: x for x in md.modelVariables}
    assert v["time"].causality == "independent"
    assert (v["u"].type, v["u"].shape, v["u"].unit) == ("Float64", (3,), "m")
    assert (v["counts"].type, v["counts"].shape) == ("Int32", (2,))
    assert v["gain"].start.split() == ["1", "2", "3"] and v["gain"].unit == "1/s"
    assert v["x"].unit == "m.s" and v["x"].description == "integrals"
    assert {u.name for u in md.unitDefinitions} >= {"m", "m.s", "1/s"}
    assert all(o.dependencies == [] for o in md.outputs)
    # our FMI 3 import sees the same scalar names and ports as the FMI 2 FMU of the same component
    s3 = open_fmu("a", exported["CoupledMass"])
    s2 = open_fmu("a", exported["CoupledMass2"])
    assert isinstance(s3, FMU3Slave) and isinstance(s2, FMUSlave)
    assert {n: (p.causality, p.type, p.unit, p.scalars) for n, p in s3.ports.items()} == \
        {n: (p.causality, p.type, p.unit, p.scalars) for n, p in s2.ports.items()}
    for f in ("Mixed", "MixedArrays"):  # the same ports from scalars and from arrays
        mixed = open_fmu("m", exported[f])
        assert mixed.ports["y"].scalars == ["y[1]", "y[2]", "y[3]"] and mixed.ports["counts"].type == "Integer"


def _oscillator(members: dict, algorithm: str) -> System:
    s = System(macro_step=0.01, stop_time=3.0, algorithm=algorithm, name="osc")
    for name, spec in members.items():
        s.add(name, **spec)
    s.connect("mass1.x", "mass2.x_other")
    s.connect("mass2.x", "mass1.x_other")
    return s


@needs_pythonfmu3
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_exported_fmi3_fmus_in_our_master_equal_the_in_process_run_bit_for_bit(exported, algorithm):
    p1 = {"m": 1.0, "k": 10.0, "c": 0.1, "kc": 5.0, "x0": 0.1}
    p2 = {"m": 2.0, "k": 20.0, "c": 0.2, "kc": 5.0}
    fmu = exported["CoupledMass"]
    runs = {}
    for label, members in (("fmi3", {"mass1": {"fmu": fmu, "parameters": p1}, "mass2": {"fmu": fmu, "parameters": p2}}),
                           ("inprocess", {"mass1": {"model": "CoupledMass", "parameters": p1},
                                          "mass2": {"model": "CoupledMass", "parameters": p2}})):
        with _oscillator(members, algorithm).build(master="inprocess") as ex:
            runs[label] = ex.run()
    assert runs["fmi3"].columns == runs["inprocess"].columns
    np.testing.assert_array_equal(runs["fmi3"].values, runs["inprocess"].values)
    assert np.ptp(runs["fmi3"].column("mass2.x")) > 0.01  # the coupling moved mass 2


@needs_pythonfmu3
@pytest.mark.parametrize("form", ["Mixed", "MixedArrays"])
def test_every_port_type_and_vectors_through_fmi3_equal_in_process(exported, mixed_cls, form):
    params = {"gain": [0.5, -1.0, 2.0], "label": "run", "every": 3, "u": [1.0, 2.0, 4.0], "flag": True, "n_in": 7}
    runs = {}
    for label, spec in (("fmi3", {"fmu": exported[form]}), ("inprocess", {"component": mixed_cls()})):
        s = System(macro_step=0.1, stop_time=1.0, name="mixed")
        s.add("m", parameters=params, **spec)
        with s.build(master="inprocess") as ex:
            runs[label] = ex.run()
    a, b = runs["fmi3"], runs["inprocess"]
    assert a.columns == b.columns and "m.counts[2]" in a.columns
    np.testing.assert_array_equal(a.values, b.values)
    assert a.text_column("m.text") == b.text_column("m.text") and a.text_column("m.text")[-1] == "run:17"
    np.testing.assert_allclose(a.column("m.x[3]"), 8.0 * a.time, rtol=0, atol=1e-12)


@needs_pythonfmu3
def test_exported_fmi3_fmu_in_fmpy_equals_the_in_process_run(exported, tmp_path):
    from .conftest import simulate_in_subprocess

    starts = {"x0": 0.2, "k": 3.0, "kc": 1.0, "m": 1.0}
    ref = simulate_in_subprocess(exported["CoupledMass"], tmp_path, stop_time=2.0, output_interval=0.01,
                                 start_values=starts)
    s = System(macro_step=0.01, stop_time=2.0, name="alone")
    s.add("m", model="CoupledMass", parameters=starts)
    with s.build(master="inprocess") as ex:
        r = ex.run()
    assert len(ref) == len(r.time)
    for name in ("x", "v", "F_coupling"):
        np.testing.assert_allclose(ref[name], r.column(f"m.{name}"), rtol=0, atol=1e-15, err_msg=name)
    np.testing.assert_allclose(ref["x"], 0.2 * np.cos(2.0 * ref["time"]), atol=1e-12)


@needs_pythonfmu3
def test_fmi3_fmu_state_save_restore_reruns_identically(exported):
    s = System(macro_step=0.1, stop_time=1.0, name="state")
    s.add("m", fmu=exported["Mixed"], parameters={"u": [1.0, 1.0, 1.0]})
    with s.build(master="fmu") as ex:
        ex.start()
        ex.run(until_step=3)
        snap = ex.save_state()
        first = ex.run()
        ex.restore_state(snap)
        again = ex.run()
    np.testing.assert_array_equal(first.values[-1], again.values[-1])
    assert first.text[-1] == again.text[-1]


@needs_pythonfmu3
def test_cosim_build_fmi3_and_run_with_fmu_dir(tmp_path):
    from cosim.cli.main import main as cosim_main

    assert cosim_main(["build", "--fmi", "3", "--out", str(tmp_path), "--model", "CoupledMass"]) == 0
    assert fmi_version(tmp_path / "CoupledMass.fmu") == "3.0"
    p = subprocess.run([sys.executable, "-m", "cosim", "run", str(ROOT / "examples" / "oscillator.toml"),
                        "--fmu-dir", str(tmp_path), "--stop-time", "0.5", "--csv", str(tmp_path / "o.csv"),
                        "--quiet"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    q = subprocess.run([sys.executable, "-m", "cosim", "run", str(ROOT / "examples" / "oscillator.toml"),
                        "--master", "inprocess", "--stop-time", "0.5", "--csv", str(tmp_path / "i.csv"),
                        "--quiet"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert q.returncode == 0, q.stderr
    assert (tmp_path / "o.csv").read_text() == (tmp_path / "i.csv").read_text()


def test_build_refuses_an_unknown_fmi_version_and_string_vectors(tmp_path):
    from components.errors import ComponentError
    from components.oscillator import CoupledMass
    from fmus.adapter import build_fmu

    with pytest.raises(ComponentError, match=r"FMI version 4 cannot be exported; versions are: 2, 3"):
        build_fmu(CoupledMass, tmp_path, fmi=4)
    if __import__("importlib").util.find_spec("pythonfmu3") is None:
        return
    with pytest.raises(ComponentError, match=r"Words: String vector port\(s\) \['names'\] cannot be exported "
                                             r"to FMI 3 as arrays \(pythonfmu3 has no String arrays\); export "
                                             r"them as scalars"):
        build_fmu(Words, tmp_path, fmi=3, arrays=True)
    assert not list(tmp_path.iterdir())
    # as scalars (the default) they are String variables names[1], names[2]
    s = open_fmu("w", build_fmu(Words, tmp_path, fmi=3))
    assert s.ports["names"].scalars == ["names[1]", "names[2]"] and s.variables["names[2]"].start == "b"


class Words(Component):
    """A String vector port (FMI 3 export as arrays refuses it)."""

    model_name = "Words"

    def declare_ports(self):
        return [parameter("names", ["a", "b"], "", "names", type="String", size=2),
                output_port("n", "", "count", type="Integer", start=0)]


def test_a_failing_get_or_set_is_a_one_line_error_naming_the_variables(fmu):
    s = FMU3Slave("m", fmu)
    s.setup(0.0, 1.0)
    s.set_parameters({})
    s.exit_initialization()
    # value reference 99 is unknown to the FMU: its own message comes back, with our names
    s._vars_by_vr[99] = "ghost"
    s._where["ghost"] = (type(s._where["x"][0])("ghost", 99, "Float64", 1, ["ghost"], None), 0)
    s.variables["ghost"] = s.variables["x"]
    with pytest.raises(FMUError, match=r"slave 'm': fmi3GetFloat64 of ghost failed: fmi3GetFloat64 failed with "
                                       r"status 3 \(error\): unknown value reference 99$"):
        s.reader(["ghost"])()
    with pytest.raises(FMUError, match=r"slave 'm': fmi3SetFloat64 of ghost failed: fmi3SetFloat64 failed with "
                                       r"status 3 \(error\): value reference 99 is not settable$"):
        s.writer(["ghost"])(np.array([1.0]))
    s.terminate()
    with pytest.raises(FMUError, match=r"slave 'm': values read or set while the FMU is not instantiated"):
        s.reader(["x"])()


def _with_logging_vr(s: FMU3Slave) -> None:
    """Value reference 98 of the test FMU answers fmi3OK but logs an error (alltypes.c): as variable 'noisy'."""
    s._vars_by_vr[98] = "noisy"
    s._where["noisy"] = (type(s._where["x"][0])("noisy", 98, "Float64", 1, ["noisy"], None), 0)
    s.variables["noisy"] = s.variables["x"]


def test_an_error_logged_by_a_get_or_set_that_returned_ok_fails_it(fmu):
    """The error rule of both FMI versions (cosim.slaves.fmu): status above warning or an error logged."""
    s = FMU3Slave("m", fmu)
    s.setup(0.0, 1.0)
    s.set_parameters({})
    s.exit_initialization()
    _with_logging_vr(s)
    read, write = s.reader(["noisy"]), s.writer(["noisy"])
    with pytest.raises(FMUError, match=r"^slave 'm': fmi3GetFloat64 of noisy failed: fmi3GetFloat64 logged an "
                                       r"error: value reference 98 is read with fmi3OK but logs this error$") as e:
        read()
    assert "\n" not in str(e.value)
    with pytest.raises(FMUError, match=r"^slave 'm': fmi3SetFloat64 of noisy failed: fmi3SetFloat64 logged an "
                                       r"error: value reference 98 is set with fmi3OK but logs this error$"):
        write(np.array([1.0]))
    # the error was reported once: the next call is judged on its own
    assert s.reader(["x", "f64_out"])().shape == (2,)
    # a read of several types, the logging one among them, names only its own type's variables
    with pytest.raises(FMUError, match=r"fmi3GetFloat64 of .*noisy.* failed: fmi3GetFloat64 logged an error"):
        s.reader(["counter", "noisy"])()
    s.terminate()


@needs_pythonfmu3
def test_fmi3_serialised_state_is_the_safe_layout_and_a_pickle_is_refused(exported, tmp_path):
    """FMI 3 FMU states use fmus/statecodec.py as FMI 2 ones do: never unpickled."""
    import pickle
    import shutil as _shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    from fmus import statecodec

    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    path = exported["CoupledMass"]
    md = read_model_description(str(path))
    where = extract(str(path))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=where, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="m")
    try:
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 0.1)
        state = fmu.getFMUState()
        blob = bytes(fmu.serializeFMUState(state))
        assert blob.startswith(statecodec.MAGIC) and statecodec.read_key(blob).startswith("CoupledMass:")
        fmu.freeFMUState(state)
        evil = fmu.deserializeFMUState(pickle.dumps({"component": Evil()}))
        if (Path(where) / "resources" / "cosim_native.txt").exists():  # our own binary: the error status now
            with pytest.raises(Exception, match="fmi3SetFMUState failed with status 3"):
                fmu.setFMUState(evil)  # logged as an error; the instance keeps its state ...
        else:  # pythonfmu3's binary returns OK with the error logged
            fmu.setFMUState(evil)
        assert not marker.exists()
        with pytest.raises(Exception, match="fmi3DoStep"):
            fmu.doStep(0.1, 0.1)  # ... and refuses to step on
        assert not marker.exists()
    finally:
        try:
            fmu.terminate()
        except Exception:
            pass
        fmu.freeInstance()
        _shutil.rmtree(where, ignore_errors=True)


def test_fmi3_import_refuses_an_unsafe_model_identifier(tmp_path, fmu):
    """The FMI 3 slave gets the archive checks of the FMI 2 one (tests/test_hostile_fmu.py)."""
    import zipfile as _zip

    bad = tmp_path / "bad.fmu"
    with _zip.ZipFile(fmu) as src, _zip.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = re.sub(rb'modelIdentifier="[^"]*"', b'modelIdentifier="../../evil"', data)
            dst.writestr(info, data)
    with pytest.raises(FMUError, match=r"modelIdentifier '\.\./\.\./evil' is not a C identifier") as exc:
        open_fmu("x", bad)
    assert "\n" not in str(exc.value)
