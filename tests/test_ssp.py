"""SSP 1.0 import and export (cosim.system.ssp): round trips bit for bit, the SSP schemas, fmpy's SSP
reader, an archive written by hand the way other tools write them, nested systems, hostile
archives (all in one bounded subprocess)."""

from __future__ import annotations

import io
import json
import math
import os
import posixpath
import re
import struct
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.system.ssp import NS, SSPError, archive_path, format_double, identifier, read_ssp, validate, write_ssp
from cosim.system.system import System

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper" / "paper.toml"
OSC = ROOT / "examples" / "oscillator.toml"


_CI = os.environ.get("CI") == "true" and not os.environ.get("HYPOTHESIS_RANDOM")
FAST = settings(max_examples=200, deadline=None, database=None, derandomize=_CI)
#: the lexical space of xs:double (XML Schema 1.0, 3.2.5)
XS_DOUBLE = re.compile(r"(\+|-)?([0-9]+(\.[0-9]*)?|\.[0-9]+)([Ee](\+|-)?[0-9]+)?|(\+|-)?INF|NaN")


# ------------------------------------------------------------------ pure helpers (properties)
@FAST
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_format_double_reads_back_bit_for_bit(x):
    text = format_double(x)
    assert XS_DOUBLE.fullmatch(text), text
    assert struct.pack("<d", float(text)) == struct.pack("<d", x) or (math.isnan(x) and math.isnan(float(text)))


@FAST
@given(st.text(max_size=20))
def test_identifier_is_always_an_identifier(name):
    out = identifier(name)
    assert out.isidentifier()
    if name.isidentifier():
        assert out == name  # our own names survive a round trip unchanged


@FAST
@given(st.text(alphabet=st.sampled_from(list("ab./%2e5cC:#?\\ ")), max_size=24))
def test_archive_path_never_leaves_the_archive(uri):
    try:
        p = archive_path(uri)
    except ValueError:
        return
    assert p == posixpath.normpath(p) and not p.startswith("/") and p != "."
    assert ".." not in p.split("/") and "\\" not in p


def test_archive_path_examples():
    assert archive_path("resources/Lag%20FMU.fmu") == "resources/Lag FMU.fmu"
    assert archive_path("./resources/../resources/a.fmu") == "resources/a.fmu"
    for bad in ("", "../a.fmu", "resources/%2e%2e/%2e%2e/a.fmu", "/etc/passwd", "file:///etc/passwd",
                "http://example.org/a.fmu", "a.ssp#b.ssd", "resources\\a.fmu"):
        with pytest.raises(ValueError):
            archive_path(bad)


def _run(system: System):
    with system.build(master="fmu") as ex:
        return ex.run()


def _shortened(path: Path, stop: float) -> System:
    s = System.from_toml(path)
    s.stop_time = stop
    return s


# ------------------------------------------------------------------ round trips
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("toml,stop", [(OSC, 2.0), (PAPER, 0.3)], ids=["oscillator", "paper"])
def test_export_import_same_run_bit_for_bit(toml, stop, algorithm, tmp_path):
    """TOML run with FMUs == run of the exported archive, every value of every row."""
    s = _shortened(toml, stop)
    s.algorithm = algorithm
    ref = _run(s)
    out = tmp_path / "x.ssp"
    s2 = _shortened(toml, stop)
    s2.algorithm = algorithm
    write_ssp(s2, out)
    back = read_ssp(out)
    assert (back.algorithm, back.macro_step, back.stop_time, back.record_every) == \
        (algorithm, s.macro_step, stop, s.record_every)
    assert {n: c.step_multiple for n, c in back.components.items()} == \
        {n: c.step_multiple for n, c in s.components.items()}
    got = _run(back)
    assert got.columns == ref.columns
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.values, ref.values)
    assert got.values.shape[0] == round(stop / s.macro_step / s.record_every) + 1


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_round_trip_every_type_third_party_fmu(types_fmu, tmp_path, algorithm):
    """A C FMU of ours given as a file: Integer, Boolean and String parameter values and input
    start values through the SSV, String and Enumeration-to-Integer connections, an explicit
    conversion (annotation), a recording list: the same run, text columns included."""
    def system() -> System:
        s = System(stop_time=0.5, macro_step=0.1, algorithm=algorithm, record=["a.count", "b.y", "b.s_out"])
        s.add("a", fmu=types_fmu, parameters={"n": 4, "label": "hello world", "k": 3.0, "b_in": False})
        s.add("b", fmu=types_fmu, parameters={"b_in": True, "x": 0.5}, step_multiple=2)
        s.connect("a.s_out", "b.s_in")
        s.connect("a.colour", "b.i_in")
        s.connect("a.count", "b.u", convert="real")
        return s
    with system().build("fmu") as ex:
        ref = ex.run()
    out = tmp_path / "types.ssp"
    write_ssp(system(), out)
    back = read_ssp(out)
    assert back.components["a"].parameters == {"n": 4, "label": "hello world", "k": 3.0, "b_in": False}
    assert back.components["b"].step_multiple == 2
    assert ("a.count", "b.u", "real") in [(c.source, c.target, c.convert) for c in back.connections]
    with back.build("fmu") as ex:
        got = ex.run()
    assert got.columns == ref.columns == ["a.count", "b.y"]
    np.testing.assert_array_equal(got.values, ref.values)
    assert got.text == ref.text and got.text_column("b.s_out")[-1].startswith("hello world:")
    assert not np.all(ref.column("b.y") == 0)  # the conversion moved the count


def test_export_is_reproducible(tmp_path):
    """Two exports of the same system are the same bytes (fixed dates, no time stamps)."""
    a, b = tmp_path / "a.ssp", tmp_path / "b.ssp"
    write_ssp(System.from_toml(OSC), a)
    write_ssp(System.from_toml(OSC), b)
    assert a.read_bytes() == b.read_bytes()


def test_cli_export_then_run(tmp_path, capsys):
    """The documented commands: `cosim export-ssp` then `cosim run x.ssp` give the CSV of the TOML run."""
    from cosim.cli.main import main

    a, b, ssp = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "sub" / "osc.ssp"
    assert main(["export-ssp", str(OSC), "-o", str(ssp)]) == 0
    assert f"wrote {ssp} (2 components, 1 FMUs, 2 connections, 12 parameters)" in capsys.readouterr().out
    assert main(["run", str(ssp), "--quiet", "--stop-time", "1", "--csv", str(a)]) == 0
    assert main(["run", str(OSC), "--quiet", "--stop-time", "1", "--csv", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    # a folder as the output: one line, exit 2, nothing written
    capsys.readouterr()
    assert main(["export-ssp", str(OSC), "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a directory" in err[0]
    assert not list(tmp_path.glob(".*.part"))


def _strip(archive: Path, out: Path, level: str, rename: bool = False) -> Path:
    """A copy of ``archive`` without the parameter bindings of the system (``level="system"``) or
    of the components (``"components"``); ``rename``: each component's set named after it."""
    ssd = _xml(archive, "SystemStructure.ssd")
    tag = f"{{{NS['ssd']}}}ParameterBindings"
    for pb in list(ssd.iter(tag)):
        on_system = pb.getparent().tag == f"{{{NS['ssd']}}}System"
        if on_system == (level == "system"):
            pb.getparent().remove(pb)
    with zipfile.ZipFile(archive) as zin, zipfile.ZipFile(out, "w") as zout:
        for n in zin.namelist():
            data = etree.tostring(ssd) if n == "SystemStructure.ssd" else zin.read(n)
            if rename and n.endswith(".ssv"):
                x = etree.fromstring(data)
                x.set("name", Path(n).stem)
                data = etree.tostring(x)
            zout.writestr(n, data)
    return out


def test_one_parameter_set_name_bound_on_the_system_and_on_each_component(tmp_path):
    """Every set of the archive has the system's name (ECOS applies one named set to every
    component); the system's set is the components' values with qualified names."""
    out = tmp_path / "osc.ssp"
    write_ssp(System.from_toml(OSC), out)
    with zipfile.ZipFile(out) as z:
        ssvs = sorted(n for n in z.namelist() if n.endswith(".ssv"))
    assert ssvs == ["resources/mass1.ssv", "resources/mass2.ssv", "resources/oscillator.ssv"]
    sets = {n: _xml(out, n) for n in ssvs}
    assert {x.get("name") for x in sets.values()} == {"oscillator"}

    def params(x):
        return {p.get("name"): p[0].get("value") for p in x.iter(f"{{{NS['ssv']}}}Parameter")}

    qualified = {f"{Path(n).stem}.{k}": v for n in ssvs[:2] for k, v in params(sets[n]).items()}
    assert params(sets["resources/oscillator.ssv"]) == qualified
    assert qualified["mass2.m"] == "2.0" and qualified["mass1.x0"] == "0.1"
    ssd = _xml(out, "SystemStructure.ssd")
    system = ssd.find(f"{{{NS['ssd']}}}System")
    assert [c.tag.split("}")[1] for c in system][:2] == ["ParameterBindings", "Elements"]
    assert system.find(f"{{{NS['ssd']}}}ParameterBindings")[0].get("source") == "resources/oscillator.ssv"


def test_a_component_named_like_the_system_keeps_its_own_set(tmp_path):
    s = System(name="m", stop_time=0.01, macro_step=1e-3)
    s.add("m", model="CoupledMass", parameters={"x0": 0.2})
    out = tmp_path / "m.ssp"
    write_ssp(s, out)
    with zipfile.ZipFile(out) as z:
        assert sorted(n for n in z.namelist() if n.endswith(".ssv")) == ["resources/m.ssv", "resources/m_system.ssv"]
    assert read_ssp(out).components["m"].parameters == {"x0": 0.2}


@pytest.mark.parametrize("level,rename", [("system", False), ("system", True), ("components", False)],
                         ids=["component-sets-only", "old-archive-sets-named-by-component", "omsimulator-system-set"])
def test_either_binding_alone_gives_the_same_run_bit_for_bit(tmp_path, level, rename):
    """Our older archives (a set per component, named after it) and OMSimulator's (one system set,
    qualified names) read to the same values and the same run as the archive with both."""
    s = _shortened(OSC, 0.5)
    out = tmp_path / "both.ssp"
    write_ssp(s, out)
    ref = _run(read_ssp(out))
    alone = read_ssp(_strip(out, tmp_path / "alone.ssp", level, rename))
    assert {n: c.parameters for n, c in alone.components.items()} == \
        {n: c.parameters for n, c in s.components.items()}
    got = _run(alone)
    np.testing.assert_array_equal(got.values, ref.values)


@pytest.fixture(scope="module")
def paper_ssp(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("paper_ssp") / "paper.ssp"
    write_ssp(System.from_toml(PAPER), out)
    return out


def _xml(archive: Path, name: str):
    with zipfile.ZipFile(archive) as z:
        return etree.fromstring(z.read(name))


def test_exported_files_valid_against_ssp_schemas(paper_ssp):
    with zipfile.ZipFile(paper_ssp) as z:
        ssvs = sorted(n for n in z.namelist() if n.endswith(".ssv"))
    # the members with values, and the system's set of them all
    assert ssvs == ["resources/controller.ssv", "resources/paper.ssv", "resources/thermal.ssv"]
    ssd = _xml(paper_ssp, "SystemStructure.ssd")
    assert validate(ssd, "ssd") == []
    for n in ssvs:
        assert validate(_xml(paper_ssp, n), n) == []
    # the validator is not blind: a Connection without its required endConnector, a Real value
    # that is no number
    bad = _xml(paper_ssp, "SystemStructure.ssd")
    conn = bad.find(f".//{{{NS['ssd']}}}Connection")
    del conn.attrib["endConnector"]
    assert any("endConnector" in p for p in validate(bad, "ssd"))
    bad = _xml(paper_ssp, "resources/thermal.ssv")
    bad.find(f".//{{{NS['ssv']}}}Real").set("value", "abc")
    assert any("abc" in p for p in validate(bad, "ssv"))


def test_fmpy_reads_exported_paper_system(paper_ssp):
    """fmpy's SSP reader (with its own schema validation) sees our components, connections and
    parameter values."""
    from fmpy.ssp.ssd import read_ssd

    toml = System.from_toml(PAPER)
    ssd = read_ssd(str(paper_ssp), validate=True)
    comps = {c.name: c for c in ssd.system.elements}
    assert set(comps) == set(toml.components)
    assert comps["thermal"].source == "resources/Thermal.fmu"
    with zipfile.ZipFile(paper_ssp) as z:
        names = set(z.namelist())
    assert {c.source for c in comps.values()} <= names
    # every connection of the TOML file, element by element, and nothing else
    with System.from_toml(PAPER).build(master="fmu") as ex:
        want = {(lk.source, a, lk.target, b) for lk in ex.links
                for a, b in zip(lk.source_scalars, lk.target_scalars)}
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert got == want and ("thermal", "T_mean[64]", "structure", "T_mean[64]") in got
    # the parameter values, bound on their components
    values = {}
    for name, c in comps.items():
        for b in c.parameterBindings:
            assert b.source == f"resources/{name}.ssv"
            values.update({f"{name}.{p.name}": (p.type, p.value) for p in b.parameterValues[0].parameters})
    assert values["thermal.mode"] == ("String", "paper")
    assert values["thermal.beta0_deg"] == ("Real", "60.0")
    assert values["thermal.T0"] == ("Real", "330.0")
    assert values["controller.sample_time"] == ("Real", "0.001")
    flat = {f"{c}.{k}" for c, spec in toml.components.items() for k in spec.parameters}
    assert set(values) == flat
    # the same values once more, bound on the system with qualified names
    (b,) = ssd.system.parameterBindings
    assert b.source == "resources/paper.ssv"
    assert {p.name: (p.type, p.value) for p in b.parameterValues[0].parameters} == values


def test_osp_annotations_for_libcosim(paper_ssp, tmp_path):
    """The base step and the step multiples also where libcosim reads them (osp:FixedStepAlgorithm,
    osp:StepSizeHint); without our annotations the import takes them from there."""
    osp = "{http://opensimulationplatform.com/SSP/OSPAnnotations}"
    ssd = _xml(paper_ssp, "SystemStructure.ssd")
    fs = ssd.find(f".//{osp}FixedStepAlgorithm")
    assert float(fs.get("baseStepSize")) == 1e-3
    hints = {c.get("name"): float(c.find(f".//{osp}StepSizeHint").get("value"))
             for c in ssd.iter(f"{{{NS['ssd']}}}Component")}
    assert hints == {"thermal": 1e-2, "structure": 1e-3, "attitude": 1e-3, "controller": 1e-3}
    # strip ours: what an OSP tool would have written
    for a in list(ssd.iter(f"{{{NS['ssc']}}}Annotation")):
        if a.get("type") == "org.hooptruss-cosim":
            a.getparent().remove(a)
    for anns in list(ssd.iter(f"{{{NS['ssd']}}}Annotations")):
        if not len(anns):
            anns.getparent().remove(anns)
    out = tmp_path / "osp.ssp"
    with zipfile.ZipFile(paper_ssp) as zin, zipfile.ZipFile(out, "w") as zout:
        for n in zin.namelist():
            zout.writestr(n, etree.tostring(ssd) if n == "SystemStructure.ssd" else zin.read(n))
    s = read_ssp(out)
    assert s.macro_step == 1e-3 and s.algorithm == "jacobi" and s.order is None
    assert {n: c.step_multiple for n, c in s.components.items()} == \
        {"thermal": 10, "structure": 1, "attitude": 1, "controller": 1}


def test_export_refuses_in_process_only_models(tmp_path):
    toml = tmp_path / "t.toml"
    (tmp_path / "u.csv").write_text("time,u\n0,1\n1,2\n")
    toml.write_text(textwrap.dedent("""
        [system]
        stop_time = 1.0
        [components.src]
        model = "Table"
        parameters = { file = "u.csv" }
        [components.lag]
        model = "CoupledMass"
        """))
    with pytest.raises(SSPError, match=r"\['src'\] run in process only"):
        write_ssp(System.from_toml(toml), tmp_path / "t.ssp")
    assert not list(tmp_path.glob("*.ssp*"))


# ------------------------------------------------------------------ archives written by hand
SSD_HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
            'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
            'version="1.0" name="{name}" generationTool="written by hand">\n')
SSV_HEAD = ('<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
            'version="1.0" name="{name}">\n')


def _lag_component(name: str, connectors: str, extra: str = "") -> str:
    return (f'<ssd:Component name="{name}" source="resources/Lag%20FMU.fmu">'
            f'<ssd:Connectors>{connectors}</ssd:Connectors>{extra}</ssd:Component>\n')


def _params(pairs: dict[str, float]) -> str:
    return "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>' for k, v in pairs.items())


LAG_IN = '<ssd:Connector name="u" kind="input"><ssc:Real unit="K"/></ssd:Connector>'
LAG_K = '<ssd:Connector name="k" kind="parameter"><ssc:Real/></ssd:Connector>'
LAG_OUT = '<ssd:Connector name="y" kind="output"><ssc:Real unit="K"/></ssd:Connector>'


def _flat_ssd() -> str:
    """Two instances of one FMU with a space in its file name and in their names; system-level
    connectors (a parameter that reaches ``Lag 1.k`` through a connection, an input bound to a
    value, an output); a binding with a prefix; a component binding; no step size (other tools
    keep it in their own annotations)."""
    return (SSD_HEAD.format(name="Lag chain")
            + '<ssd:System name="Lag chain"><ssd:Connectors>'
            '<ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>'
            '<ssd:Connector name="u_sys" kind="input"><ssc:Real unit="K"/></ssd:Connector>'
            '<ssd:Connector name="y_out" kind="output"><ssc:Real unit="K"/></ssd:Connector>'
            '</ssd:Connectors><ssd:ParameterBindings>'
            '<ssd:ParameterBinding source="resources/system%20values.ssv"/>'
            '<ssd:ParameterBinding prefix="Lag 2."><ssd:ParameterValues>'
            + SSV_HEAD.format(name="second") + "<ssv:Parameters>" + _params({"k": 0.5, "y0": 0.25})
            + "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
            '</ssd:ParameterBindings><ssd:Elements>'
            + _lag_component("Lag 1", LAG_K + LAG_IN + LAG_OUT,
                             '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                             + SSV_HEAD.format(name="first") + "<ssv:Parameters>" + _params({"y0": 0.1})
                             + "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>"
                             "</ssd:ParameterBinding></ssd:ParameterBindings>")
            + _lag_component("Lag 2", LAG_IN + LAG_OUT)
            + '</ssd:Elements><ssd:Connections>'
            '<ssd:Connection startConnector="gain" endElement="Lag 1" endConnector="k"/>'
            '<ssd:Connection startConnector="u_sys" endElement="Lag 1" endConnector="u"/>'
            '<ssd:Connection startElement="Lag 1" startConnector="y" endElement="Lag 2" endConnector="u"/>'
            '<ssd:Connection startElement="Lag 2" startConnector="y" endConnector="y_out"/>'
            '</ssd:Connections></ssd:System>'
            '<ssd:DefaultExperiment startTime="0" stopTime="1"/></ssd:SystemStructureDescription>\n')


def _nested_ssd() -> str:
    """The same chain with ``Lag 2`` inside a subsystem reached through its connectors."""
    sub = ('<ssd:System name="Sub"><ssd:Connectors>'
           '<ssd:Connector name="in" kind="input"/><ssd:Connector name="out" kind="output"/>'
           '</ssd:Connectors><ssd:ParameterBindings><ssd:ParameterBinding prefix="Lag 2."><ssd:ParameterValues>'
           + SSV_HEAD.format(name="second") + "<ssv:Parameters>" + _params({"k": 0.5, "y0": 0.25})
           + "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
           '</ssd:ParameterBindings><ssd:Elements>' + _lag_component("Lag 2", LAG_IN + LAG_OUT)
           + '</ssd:Elements><ssd:Connections>'
           '<ssd:Connection startConnector="in" endElement="Lag 2" endConnector="u"/>'
           '<ssd:Connection startElement="Lag 2" startConnector="y" endConnector="out"/>'
           '</ssd:Connections></ssd:System>')
    return (SSD_HEAD.format(name="Lag chain")
            + '<ssd:System name="Lag chain"><ssd:Connectors>'
            '<ssd:Connector name="gain" kind="parameter"/><ssd:Connector name="u_sys" kind="input"/>'
            '</ssd:Connectors><ssd:ParameterBindings>'
            '<ssd:ParameterBinding source="resources/system%20values.ssv"/></ssd:ParameterBindings>'
            + '<ssd:Elements>'
            + _lag_component("Lag 1", LAG_K + LAG_IN + LAG_OUT,
                             '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                             + SSV_HEAD.format(name="first") + "<ssv:Parameters>" + _params({"y0": 0.1})
                             + "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>"
                             "</ssd:ParameterBinding></ssd:ParameterBindings>")
            + sub + '</ssd:Elements><ssd:Connections>'
            '<ssd:Connection startConnector="gain" endElement="Lag 1" endConnector="k"/>'
            '<ssd:Connection startConnector="u_sys" endElement="Lag 1" endConnector="u"/>'
            '<ssd:Connection startElement="Lag 1" startConnector="y" endElement="Sub" endConnector="in"/>'
            '</ssd:Connections></ssd:System>'
            '<ssd:DefaultExperiment startTime="0" stopTime="1"/></ssd:SystemStructureDescription>\n')


SYSTEM_SSV = ('<?xml version="1.0" encoding="UTF-8"?>\n' + SSV_HEAD.format(name="system values") + "<ssv:Parameters>"
              '<ssv:Parameter name="gain"><ssv:Real value="2.0"/></ssv:Parameter>'
              '<ssv:Parameter name="u_sys"><ssv:Real value="1.0" unit="K"/></ssv:Parameter>'
              "</ssv:Parameters></ssv:ParameterSet>\n")


def _archive(path: Path, ssd: str, fmu: Path | None, extra: dict[str, bytes] | None = None) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.writestr("resources/system values.ssv", SYSTEM_SSV)
        if fmu is not None:
            z.write(fmu, "resources/Lag FMU.fmu")
        for k, v in (extra or {}).items():
            z.writestr(k, v)
    return path


def _lag_reference(c_fmu: Path, algorithm: str) -> tuple[System, object]:
    s = System(stop_time=1.0, macro_step=1e-3, algorithm=algorithm, name="Lag_chain")
    s.add("Lag_1", fmu=c_fmu, parameters={"y0": 0.1, "k": 2.0, "u": 1.0})
    s.add("Lag_2", fmu=c_fmu, parameters={"k": 0.5, "y0": 0.25})
    s.connect("Lag_1.y", "Lag_2.u")
    return s, _run(s)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_hand_written_ssp(c_fmu, tmp_path, algorithm):
    """Names with spaces, a prefixed binding, system connectors: the same run as the system built
    by hand; the first lag follows its closed form y = u + (y0 - u) exp(-k t) with the values that
    reached it through the system's parameter and input connectors."""
    s = read_ssp(_archive(tmp_path / "chain.ssp", _flat_ssd(), c_fmu))
    assert s.name == "Lag_chain" and list(s.components) == ["Lag_1", "Lag_2"]
    assert s.components["Lag_1"].parameters == {"y0": 0.1, "k": 2.0, "u": 1.0}
    assert s.components["Lag_2"].parameters == {"k": 0.5, "y0": 0.25}
    s.algorithm = algorithm
    got = _run(s)
    _, ref = _lag_reference(c_fmu, algorithm)
    assert got.columns == ref.columns and "Lag_2.y" in got.columns
    np.testing.assert_array_equal(got.values, ref.values)
    t = got.time
    np.testing.assert_allclose(got.column("Lag_1.y"), 1.0 + (0.1 - 1.0) * np.exp(-2.0 * t), rtol=0, atol=1e-12)
    assert "macro step" in s.times_note  # no step size in the archive: the default, said so


def test_omsimulator_style_step_and_empty_end_element(c_fmu, tmp_path):
    """OMSimulator keeps the step size in an org.openmodelica annotation of the system and writes
    ``endElement=""`` for a connection to a system connector."""
    oms = ('<ssd:Annotations><ssc:Annotation type="org.openmodelica">'
           '<oms:Annotations xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd">'
           '<oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="0.010000"/>'
           "</oms:SimulationInformation></oms:Annotations></ssc:Annotation></ssd:Annotations>")
    ssd = _flat_ssd().replace("</ssd:Connections></ssd:System>", "</ssd:Connections>" + oms + "</ssd:System>")
    ssd = ssd.replace('startConnector="y" endConnector="y_out"', 'startConnector="y" endElement="" endConnector="y_out"')
    s = read_ssp(_archive(tmp_path / "oms.ssp", ssd, c_fmu))
    assert s.macro_step == 0.01
    got = _run(s)
    assert got.values.shape[0] == 101 and s.times_note == ""  # every time given: nothing to say
    np.testing.assert_allclose(got.column("Lag_1.y"), 1.0 + (0.1 - 1.0) * np.exp(-2.0 * got.time), rtol=0, atol=1e-12)


def test_nested_system_flattens_to_the_same_run(c_fmu, tmp_path):
    s = read_ssp(_archive(tmp_path / "nested.ssp", _nested_ssd(), c_fmu))
    assert list(s.components) == ["Lag_1", "Sub_Lag_2"]
    assert [(c.source, c.target) for c in s.connections] == [("Lag_1.y", "Sub_Lag_2.u")]
    got = _run(s)
    _, ref = _lag_reference(c_fmu, "jacobi")
    np.testing.assert_array_equal(got.values, ref.values)


def test_damaged_extracted_fmu_is_replaced(c_fmu, tmp_path):
    """The extracted FMU is content-addressed; a damaged copy in the cache is written again."""
    from cosim.slaves.cache import cache_dir

    arc = _archive(tmp_path / "chain.ssp", _flat_ssd(), c_fmu)
    fmu = read_ssp(arc).components["Lag_1"].fmu
    assert fmu.is_relative_to(cache_dir() / "ssp") and fmu.read_bytes() == c_fmu.read_bytes()
    fmu.write_bytes(b"damaged")
    assert read_ssp(arc).components["Lag_1"].fmu == fmu and fmu.read_bytes() == c_fmu.read_bytes()


def test_higher_level_binding_wins(c_fmu, tmp_path):
    """SSP 1.0: a binding at a higher level of the hierarchy takes precedence over a lower one."""
    ssd = _flat_ssd().replace(_params({"y0": 0.1}), _params({"y0": 0.1, "k": 7.0}))
    ssd = ssd.replace('<ssd:Connection startConnector="gain" endElement="Lag 1" endConnector="k"/>', "")
    ssd = ssd.replace(_params({"k": 0.5, "y0": 0.25}), _params({"k": 0.5, "y0": 0.25}) + _params({"Lag 1.k": 3.0})) \
        .replace('prefix="Lag 2."', 'prefix=""').replace('name="k"><ssv:Real value="0.5"', 'name="Lag 2.k"><ssv:Real value="0.5"') \
        .replace('name="y0"><ssv:Real value="0.25"', 'name="Lag 2.y0"><ssv:Real value="0.25"')
    s = read_ssp(_archive(tmp_path / "prec.ssp", ssd, c_fmu))
    assert s.components["Lag_1"].parameters["k"] == 3.0
    assert s.components["Lag_2"].parameters == {"k": 0.5, "y0": 0.25}


# ------------------------------------------------------------------ hostile archives
def _zip(path: Path, entries: list[tuple[zipfile.ZipInfo | str, bytes]]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in entries:
            z.writestr(info, data)
    return path


def _symlink_info(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.external_attr = (0o120777 << 16)
    return info


def _fmu_with(fmu: bytes, name: str, data: bytes) -> bytes:
    """A copy of an FMU (zip bytes) with ``name`` replaced by or added as ``data``."""
    buf = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(fmu)) as zin, zipfile.ZipFile(buf, "w") as zout:
        for info in zin.infolist():
            if info.filename != name:
                zout.writestr(info, zin.read(info))
        zout.writestr(name, data)
    return buf.getvalue()


def _hostile_cases(tmp: Path, c_fmu: Path) -> dict[str, tuple[Path, str]]:
    """name -> (archive, what the one-line error must say)."""
    good = _flat_ssd()
    lag = c_fmu.read_bytes()
    bomb = zipfile.ZipInfo("resources/zeros.bin")
    bomb.compress_type = zipfile.ZIP_DEFLATED
    billion = ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
               '<!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">'
               '<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>'
               '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"'
               ' version="1.0" name="&lol3;"><ssd:System name="s"/></ssd:SystemStructureDescription>')
    cases = {
        "dotdot": (_zip(tmp / "dotdot.ssp", [("SystemStructure.ssd", good.encode()), ("../evil.txt", b"x")]),
                   "'../evil.txt' leaves the archive"),
        "absolute": (_zip(tmp / "absolute.ssp", [("SystemStructure.ssd", good.encode()), ("/etc/evil", b"x")]),
                     "'/etc/evil' has an absolute"),
        "symlink": (_zip(tmp / "symlink.ssp", [("SystemStructure.ssd", good.encode()),
                                              (_symlink_info("resources/Lag FMU.fmu"), b"/etc/passwd")]),
                    "is a symbolic link"),
        "bomb": (_zip(tmp / "bomb.ssp", [("SystemStructure.ssd", good.encode()), (bomb, bytes(8 << 20))]),
                 "'resources/zeros.bin' expands"),
        "not_zip": (tmp / "not_zip.ssp", "not an SSP archive"),
        "no_ssd": (_zip(tmp / "no_ssd.ssp", [("resources/x.txt", b"x")]), "no SystemStructure.ssd"),
        "malformed": (_zip(tmp / "malformed.ssp", [("SystemStructure.ssd", good[:300].encode())]),
                      "SystemStructure.ssd: not well-formed XML"),
        "entities": (_zip(tmp / "entities.ssp", [("SystemStructure.ssd", billion.encode())]),
                     "DOCTYPE declaration"),
        "schema": (_archive(tmp / "schema.ssp", good.replace('startTime="0"', 'startTime="soon"'), c_fmu),
                   "SystemStructure.ssd line"),
        "version": (_archive(tmp / "version.ssp", good.replace('version="1.0" name="Lag chain"',
                                                                 'version="3.0" name="Lag chain"'), c_fmu),
                    "SystemStructure.ssd: version '3.0'; this master reads SSP 1.0 (version 1.x) and SSP 2.0"),
        "missing_fmu": (_archive(tmp / "missing_fmu.ssp", good, None),
                        "component Lag 1: source 'resources/Lag%20FMU.fmu' is not in the archive"),
        "escaping_source": (_archive(tmp / "escaping_source.ssp",
                                     good.replace("resources/Lag%20FMU.fmu", "../Lag.fmu"), c_fmu),
                            "'../Lag.fmu' leaves the archive"),
        "remote_source": (_archive(tmp / "remote_source.ssp",
                                   good.replace("resources/Lag%20FMU.fmu", "http://example.org/Lag.fmu"), c_fmu),
                          "is not a relative reference inside the archive"),
        "unknown_connector": (_archive(tmp / "unknown_connector.ssp", good.replace(
            '<ssd:Connector name="u" kind="input"><ssc:Real unit="K"/></ssd:Connector>'
            '<ssd:Connector name="y" kind="output"><ssc:Real unit="K"/></ssd:Connector></ssd:Connectors>'
            '</ssd:Component>\n</ssd:Elements>',
            '<ssd:Connector name="nope" kind="input"/></ssd:Connectors></ssd:Component>\n</ssd:Elements>'), c_fmu),
            "connector 'nope' of component Lag 2: Lag FMU.fmu has no variable 'nope'"),
        "connection_to_nothing": (_archive(tmp / "connection_to_nothing.ssp", good.replace(
            'endElement="Lag 2" endConnector="u"', 'endElement="Lag 3" endConnector="u"'), c_fmu),
            "endElement 'Lag 3' is not an element of system Lag chain"),
        "bad_type": (_archive(tmp / "bad_type.ssp", good.replace(
            '<ssd:Connector name="k" kind="parameter"><ssc:Real/>', '<ssd:Connector name="k" kind="parameter">'
            '<ssc:Integer/>'), c_fmu), "connector 'k' of component Lag 1: declared Integer but the FMU variable is Real"),
        "unit_conversion": (_archive(tmp / "unit_conversion.ssp", good.replace(
            '<ssd:Connector name="y" kind="output"><ssc:Real unit="K"/>',
            '<ssd:Connector name="y" kind="output"><ssc:Real unit="degC"/>', 1), c_fmu),
            "unit conversions are not supported"),
        "unit_definition": (_archive(tmp / "unit_definition.ssp", good.replace(
            "</ssd:System>", '</ssd:System><ssd:Units><ssc:Unit name="K"><ssc:BaseUnit K="1" offset="273.15"/>'
            "</ssc:Unit></ssd:Units>"), c_fmu), "unit 'K' is K^1 + 273.15 here but K^1 in Lag FMU.fmu"),
        "unknown_parameter": (_archive(tmp / "unknown_parameter.ssp", good.replace(
            _params({"y0": 0.1}), _params({"y_zero": 0.1})), c_fmu),
            "parameter 'y_zero': component Lag 1 (Lag FMU.fmu) has no variable 'y_zero'"),
        "transformation": (_archive(tmp / "transformation.ssp", good.replace(
            'endElement="Lag 2" endConnector="u"/>',
            'endElement="Lag 2" endConnector="u"><ssc:LinearTransformation factor="2"/></ssd:Connection>'), c_fmu),
            "<LinearTransformation> is not supported"),
        "parameter_mapping": (_archive(tmp / "parameter_mapping.ssp", good.replace(
            '<ssd:ParameterBinding source="resources/system%20values.ssv"/>',
            '<ssd:ParameterBinding source="resources/system%20values.ssv">'
            '<ssd:ParameterMapping source="resources/map.ssm"/></ssd:ParameterBinding>'), c_fmu),
            "ParameterMapping source 'resources/map.ssm' is not in the archive"),
        "signal_dictionary": (_archive(tmp / "signal_dictionary.ssp", good.replace(
            "</ssd:Connections></ssd:System>",
            '</ssd:Connections><ssd:SignalDictionaries><ssd:SignalDictionary name="d" source="d.ssb"/>'
            "</ssd:SignalDictionaries></ssd:System>"), c_fmu),
            "signal dictionary 'd' of system Lag chain: source 'd.ssb' is not in the archive"),
        "model_exchange": (_archive(tmp / "model_exchange.ssp", good.replace(
            'name="Lag 2" source', 'name="Lag 2" implementation="ModelExchange" source'), c_fmu),
            "implementation 'ModelExchange' but Lag FMU.fmu has no ModelExchange interface (it has: co-simulation)"),
        "corrupt_fmu": (_archive(tmp / "corrupt_fmu.ssp", good, None, {"resources/Lag FMU.fmu": lag[:2000]}),
                        "resources/Lag FMU.fmu is not a readable FMU"),
        "fmu_dotdot": (_archive(tmp / "fmu_dotdot.ssp", good, None, {"resources/Lag FMU.fmu": _fmu_with(
            lag, "../../escape.txt", b"x")}), "fmu_dotdot.ssp: resources/Lag FMU.fmu: entry '../../escape.txt' leaves"),
        "fmu_entities": (_archive(tmp / "fmu_entities.ssp", good, None, {"resources/Lag FMU.fmu": _fmu_with(
            lag, "modelDescription.xml", billion.encode())}),
            "resources/Lag FMU.fmu: modelDescription.xml: has a DOCTYPE declaration"),
    }
    (tmp / "not_zip.ssp").write_text("hello")
    # a Real that is no number, in the SSV a binding points at
    bad_ssv = tmp / "unparsable_value.ssp"
    with zipfile.ZipFile(bad_ssv, "w") as z:
        z.writestr("SystemStructure.ssd", good)
        z.writestr("resources/system values.ssv", SYSTEM_SSV.replace('value="2.0"', 'value="two"'))
        z.write(c_fmu, "resources/Lag FMU.fmu")
    cases["unparsable_value"] = (bad_ssv, "resources/system values.ssv line")
    return cases


_BATCH = """
import contextlib, io, json, os, sys
from cosim.cli.main import main
out = {}
for name, path in json.loads(sys.argv[1]).items():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            rc = main(["run", path, "--quiet", "--csv", path + ".csv"])
        except SystemExit as exc:
            rc = exc.code
    out[name] = [rc, err.getvalue()]
print(json.dumps(out))
sys.stdout.flush()
os._exit(0)
"""


@pytest.fixture(scope="module")
def hostile(tmp_path_factory, c_fmu):
    tmp = tmp_path_factory.mktemp("hostile")
    cache = tmp / "cache"
    cases = _hostile_cases(tmp, c_fmu)
    env = {**os.environ, "COSIM_FMU_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-c", _BATCH, json.dumps({k: str(v[0]) for k, v in cases.items()})],
                       capture_output=True, text=True, timeout=300, env=env, cwd=tmp)
    assert p.returncode == 0, p.stderr[-3000:]
    return cases, json.loads(p.stdout.strip().splitlines()[-1]), cache


@pytest.mark.parametrize("case", ["dotdot", "absolute", "symlink", "bomb", "not_zip", "no_ssd", "malformed",
                                  "entities", "schema", "missing_fmu", "escaping_source", "remote_source",
                                  "unknown_connector", "connection_to_nothing", "bad_type", "unit_conversion",
                                  "unparsable_value", "unknown_parameter", "transformation", "parameter_mapping",
                                  "signal_dictionary", "model_exchange", "corrupt_fmu", "unit_definition",
                                  "fmu_dotdot", "fmu_entities", "version"])
def test_hostile_archive_one_line_error(hostile, case):
    cases, results, _ = hostile
    path, expected = cases[case]
    rc, err = results[case]
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cosim: error: "), err
    assert "Traceback" not in err
    assert path.name in lines[0] or case == "not_zip" and str(path.name) in lines[0], lines[0]
    assert expected in lines[0], lines[0]
    assert not Path(str(path) + ".csv").exists()  # refused before anything ran


def test_hostile_archives_leave_no_files(hostile, c_fmu):
    """No partial extraction is left behind, no refused FMU enters the cache (the only FMU there
    is the sound one, extracted by the cases refused later), nothing was written outside it."""
    cases, _, cache = hostile
    assert not list(cache.rglob("*.part"))
    assert [p.read_bytes() == c_fmu.read_bytes() for p in cache.rglob("*.fmu")] == [True]
    assert not (cache.parent.parent / "evil.txt").exists() and not Path("/etc/evil").exists()
