"""FMI 3 export writes vector ports as scalar variables ``x[1]`` .. ``x[n]`` by default (what every FMI 3
host reads), FMI 3 arrays only on request: the declarations equal the FMI 2 FMU's, the runs equal
FMI 3 arrays, FMI 2 and the in-process run bit for bit, fmpy simulates the FMU, SSP archives of FMI 3
members round-trip, and the two forms never share a cache entry."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from components.errors import ComponentError
from cosim.registry import registry
from cosim.slaves.fmi3 import FMU3Slave, open_fmu
from cosim.system.ssp import SSPError, read_ssp, write_ssp
from cosim.system.system import System

pytestmark = pytest.mark.skipif(__import__("importlib").util.find_spec("pythonfmu3") is None,
                                reason="FMI 3 export needs pythonfmu3")

ROOT = Path(__file__).resolve().parent.parent
OSC = ROOT / "examples" / "oscillator.toml"
PAPER = ROOT / "examples" / "paper" / "paper.toml"
MODELS = registry.model_names(fmu=True)
#: the oscillator's model and the paper's four: built in every form
RUN_MODELS = ("CoupledMass", "Thermal", "Structure", "Attitude", "SlidingModeController")
#: FMI 2 type of each FMI 3 type our export writes
FMI2_TYPE = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    """Folders of FMUs: ``fmi3`` (the default, every model), ``fmi2`` (every model), ``fmi3arrays``
    (the oscillator's and the paper's models)."""
    from fmus.adapter import build_fmu

    out = {}
    for form, fmi, arrays, models in (("fmi3", 3, False, MODELS), ("fmi2", 2, False, MODELS),
                                      ("fmi3arrays", 3, True, RUN_MODELS)):
        folder = out[form] = tmp_path_factory.mktemp(form)
        for m in models:
            entry = registry.model(m)
            build_fmu(entry.load(), folder, model_name=entry.name, fmi=fmi, arrays=arrays)
    return out


def _md_text(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read("modelDescription.xml").decode()


def _number(text):
    """A start value as a number where it is one (FMI 2 and 3 may write 1 and 1.0)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


@pytest.mark.parametrize("model", MODELS)
def test_default_fmi3_fmu_declares_one_scalar_per_element_with_the_fmi2_names(built, model):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    f3, f2 = built["fmi3"] / f"{model}.fmu", built["fmi2"] / f"{model}.fmu"
    assert validate_fmu(str(f3)) == []
    assert "<Dimension" not in _md_text(f3)
    md3, md2 = read_model_description(str(f3)), read_model_description(str(f2))
    assert md3.fmiVersion == "3.0" and md3.variableNamingConvention == "structured"
    v3 = [v for v in md3.modelVariables if v.causality != "independent"]
    assert all(not v.shape for v in v3)
    assert [v.name for v in v3] == [v.name for v in md2.modelVariables]
    assert any("[" in v.name for v in v3) or model == "CoupledMass"  # vector ports became scalars
    for a, b in zip(v3, md2.modelVariables):
        assert (FMI2_TYPE[a.type], a.causality, a.variability, a.initial, a.description, a.unit) == \
            (b.type, b.causality, b.variability, b.initial, b.description, b.unit), a.name
        assert _number(a.start) == _number(b.start), a.name
    element = next((v for v in v3 if v.name.endswith("[2]")), None)
    if element is not None and element.description:
        assert re.search(r" \(element 2 of \d+\)$", element.description), element.description
    # our import reads the same ports as from the FMI 2 FMU and from the FMI 3 arrays
    s3, s2 = open_fmu("a", f3), open_fmu("a", f2)
    assert isinstance(s3, FMU3Slave)
    ports = {n: (p.causality, p.type, p.unit, p.scalars) for n, p in s3.ports.items()}
    assert ports == {n: (p.causality, p.type, p.unit, p.scalars) for n, p in s2.ports.items()}
    if model in RUN_MODELS:
        fa = built["fmi3arrays"] / f"{model}.fmu"
        assert validate_fmu(str(fa)) == []
        assert ("<Dimension" in _md_text(fa)) == (model != "CoupledMass")
        sa = open_fmu("a", fa)
        assert {n: (p.causality, p.type, p.unit, p.scalars) for n, p in sa.ports.items()} == ports


def _runs(toml: Path, stop: float, built: dict[str, Path]) -> dict:
    out = {}
    for form in ("fmi3", "fmi3arrays", "fmi2", "inprocess"):
        s = System.from_toml(toml)
        s.stop_time = stop
        with s.build(master="inprocess" if form == "inprocess" else "fmu",
                     fmu_dir=None if form == "inprocess" else built[form]) as ex:
            if form != "inprocess":
                kinds = {type(m.slave).__name__ for m in ex.members.values()}
                assert kinds <= ({"FMUSlave"} if form == "fmi2" else {"FMU3Slave"}) | {"IsolatedSlave"}, kinds
            out[form] = ex.run()
    return out


@pytest.mark.parametrize("toml,stop", [(OSC, 2.0), (PAPER, 0.05)], ids=["oscillator", "paper"])
def test_fmi3_scalars_equal_fmi3_arrays_fmi2_and_in_process_bit_for_bit(built, toml, stop):
    runs = _runs(toml, stop, built)
    ref = runs["inprocess"]
    system = System.from_toml(toml)
    assert ref.values.shape[0] == round(stop / system.macro_step / system.record_every) + 1
    for form in ("fmi3", "fmi3arrays", "fmi2"):
        assert runs[form].columns == ref.columns, form
        np.testing.assert_array_equal(runs[form].time, ref.time, err_msg=form)
        np.testing.assert_array_equal(runs[form].values, ref.values, err_msg=form)
    assert any("[" in c for c in ref.columns) == (toml == PAPER)  # the paper's vector ports, element by element
    assert np.ptp(ref.values, axis=0).max() > 0  # something moved


def test_element_connections_through_fmi3_scalars_and_arrays(built):
    """The paper with ``attitude.w -> structure.w`` as three element connections ``attitude.w[i] ->
    structure.w[i]``: the same run as the whole-port connection, with either FMI 3 form and in process."""
    runs = {}
    for form in ("whole", "fmi3", "fmi3arrays", "inprocess"):
        s = System.from_toml(PAPER)
        s.stop_time = 0.02
        if form != "whole":
            s.connections = [c for c in s.connections if (c.source, c.target) != ("attitude.w", "structure.w")]
            assert len(s.connections) == len(System.from_toml(PAPER).connections) - 1
            for i in (1, 2, 3):
                s.connect(f"attitude.w[{i}]", f"structure.w[{i}]")
        with s.build(master="inprocess" if form in ("whole", "inprocess") else "fmu",
                     fmu_dir=built[form] if form.startswith("fmi3") else None) as ex:
            runs[form] = ex.run()
    for form in ("fmi3", "fmi3arrays", "inprocess"):
        assert runs[form].columns == runs["whole"].columns, form
        np.testing.assert_array_equal(runs[form].values, runs["whole"].values, err_msg=form)


def test_fmpy_simulates_our_fmi3_scalar_fmu(built, tmp_path):
    """A host reading scalars only: fmpy sets an element parameter and records element outputs."""
    from .conftest import simulate_in_subprocess

    fmu = built["fmi3"] / "SlewCommand.fmu"
    starts = {"euler_end[2]": 0.2, "duration": 1.0}
    ref = simulate_in_subprocess(fmu, tmp_path, stop_time=2.0, output_interval=0.01, start_values=starts,
                                 output=["euler_cmd[2]", "rate_cmd[2]", "torque_ff[2]"])
    s = System(macro_step=0.01, stop_time=2.0, name="alone")
    s.add("c", model="SlewCommand", parameters={"euler_end[2]": 0.2, "duration": 1.0})
    with s.build(master="inprocess") as ex:
        r = ex.run()
    assert len(ref) == len(r.time)
    for name in ("euler_cmd[2]", "rate_cmd[2]", "torque_ff[2]"):
        np.testing.assert_allclose(ref[name], r.column(f"c.{name}"), rtol=0, atol=1e-15, err_msg=name)
    assert ref["euler_cmd[2]"][0] == 0.0 and ref["euler_cmd[2]"][-1] == pytest.approx(0.2, abs=1e-12)


@pytest.mark.parametrize("toml,stop", [(OSC, 2.0), (PAPER, 0.05)], ids=["oscillator", "paper"])
def test_ssp_of_fmi3_members_runs_as_the_toml_bit_for_bit(built, toml, stop, tmp_path):
    from lxml import etree

    s = System.from_toml(toml)
    s.stop_time = stop
    with s.build(master="fmu", fmu_dir=built["fmi3"]) as ex:
        ref = ex.run()
    out = tmp_path / "x.ssp"
    write_ssp(s, out, fmu_dir=built["fmi3"])
    with zipfile.ZipFile(out) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
        for n in fmus:
            with zipfile.ZipFile(z.open(n)) as f:
                assert b'fmiVersion="3.0"' in f.read("modelDescription.xml")
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    connectors = ssd.findall(".//ssd:Connector", ns)
    assert connectors and all(len(c) == 1 and etree.QName(c[0]).localname in ("Real", "Integer", "Boolean", "String")
                              for c in connectors)
    back = read_ssp(out)
    with back.build(master="fmu") as ex:
        assert {type(m.slave).__name__ for m in ex.members.values()} <= {"FMU3Slave", "IsolatedSlave"}
        got = ex.run()
    assert got.columns == ref.columns
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.values, ref.values)


def test_ssp_export_refuses_fmi3_array_ports_with_one_line(built, tmp_path):
    s = System.from_toml(PAPER)
    with pytest.raises(SSPError, match=r"thermal: Thermal\.fmu declares FMI 3 array variable\(s\) .*; SSP 1\.0 "
                                       r"connectors and parameters are scalar variables") as exc:
        write_ssp(s, tmp_path / "p.ssp", fmu_dir=built["fmi3arrays"])
    assert "\n" not in str(exc.value) and not list(tmp_path.iterdir())


def test_fmi3_arrays_with_fmi2_is_one_line(tmp_path, capsys):
    from cosim.cli.main import main as cosim_main
    from fmus.adapter import build_fmu

    assert cosim_main(["build", "--fmi", "2", "--fmi3-arrays", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == "cosim: error: --fmi3-arrays is for FMI 3 FMUs (--fmi 3); FMI 2 FMUs always have scalars\n"
    assert not list(tmp_path.iterdir())
    from components.oscillator import CoupledMass

    with pytest.raises(ComponentError, match=r"^vector ports as arrays are an FMI 3 form; FMI 2 FMUs always have "
                                             r"scalars x\[1\]\.\.x\[n\] \(build with fmi=3, or without arrays\)$"):
        build_fmu(CoupledMass, tmp_path, fmi=2, arrays=True)


def test_cache_never_serves_one_form_for_the_other(tmp_path, monkeypatch):
    from cosim.slaves.cache import fmu_for

    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "cache"))
    scalars = fmu_for("SlewCommand", fmi=3)
    arrays = fmu_for("SlewCommand", fmi=3, arrays=True)
    fmi2 = fmu_for("SlewCommand")
    assert len({scalars, arrays, fmi2}) == 3 and len({scalars.parent, arrays.parent, fmi2.parent}) == 3
    assert scalars.name.endswith("_fmi3.fmu") and arrays.name.endswith("_fmi3arrays.fmu")
    assert "<Dimension" not in _md_text(scalars) and "<Dimension" in _md_text(arrays)
    # asked again, in any order: the same entries, not rebuilt
    stamps = {p: p.stat().st_mtime_ns for p in (scalars, arrays)}
    assert fmu_for("SlewCommand", fmi=3, arrays=True) == arrays and fmu_for("SlewCommand", fmi=3) == scalars
    assert {p: p.stat().st_mtime_ns for p in (scalars, arrays)} == stamps
    # a state of one form is refused by the other (the state key names the form)
    from fmus.adapter import code_hash

    cls = registry.model("SlewCommand").load()
    assert code_hash(cls, fmi=3) != code_hash(cls, fmi=3, arrays=True)
    with pytest.raises(ComponentError, match="FMI 3 form"):
        fmu_for("SlewCommand", fmi=2, arrays=True)
