"""SSP 2.0 import and export and SSP parameter mappings (cosim.system.ssp.ssp2, .mapping): archives
written by hand per the standard, round trips bit for bit, the mappings' transformations and unit
conversions against the values computed here, and hostile archives (one line each).

The SSP 2.0 schemas are not shipped with this package: :func:`test_export_valid_against_ssp2_schemas`
runs when ``$COSIM_SSP2_SCHEMAS`` names a folder holding them (the standard's ``schema/`` folder)
and skips otherwise; our own structural checks (the SSP 1.0 schema on the 2.0 file read as 1.0,
the refusals) always run.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from cosim.system.ssp import NS, SSPError, read_ssp, write_ssp
from cosim.system.ssp.ssp2 import as_ssp1, check, schema2_dir
from tests.test_ssp import OSC, PAPER, SYSTEM_SSV, _flat_ssd, _lag_reference, _run, _shortened

SSM_HEAD = ('<ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
            'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="2.0">')


def _as_ssp2(text: str) -> str:
    """An SSP 1.0 file of the tests as SSP 2.0: its version, FMI 3 type names, file metadata."""
    text = text.replace('version="1.0" name=', 'version="2.0" name=')
    text = text.replace("<ssc:Real", "<ssc:Float64").replace("<ssv:Real", "<ssv:Float64")
    return text.replace("</ssd:SystemStructureDescription>",
                        '<ssc:MetaData kind="general" type="text/plain" source="resources/notes.txt"/>'
                        "</ssd:SystemStructureDescription>")


def _ssp2_archive(path: Path, ssd: str, fmu: Path, ssv: str = SYSTEM_SSV, extra: dict | None = None) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.writestr("resources/system values.ssv", ssv)
        z.write(fmu, "resources/Lag FMU.fmu")
        for k, v in (extra or {}).items():
            z.writestr(k, v)
    return path


# ------------------------------------------------------------------ SSP 2.0 import
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_hand_written_ssp2_same_run_as_ssp1(c_fmu, tmp_path, algorithm):
    """The hand-written chain of the SSP 1.0 tests as SSP 2.0 (Float64 connectors and values,
    MetaData, version 2.0 in SSD and SSV): the same system and the same run, bit for bit."""
    ssd = _as_ssp2(_flat_ssd())
    assert 'version="2.0"' in ssd and "ssc:Float64" in ssd and "ssv:Float64" in ssd
    s = read_ssp(_ssp2_archive(tmp_path / "chain2.ssp", ssd, c_fmu, _as_ssp2(SYSTEM_SSV)))
    assert s.components["Lag_1"].parameters == {"y0": 0.1, "k": 2.0, "u": 1.0}
    assert s.components["Lag_2"].parameters == {"k": 0.5, "y0": 0.25}
    s.algorithm = algorithm
    got = _run(s)
    _, ref = _lag_reference(c_fmu, algorithm)
    assert got.columns == ref.columns
    np.testing.assert_array_equal(got.values, ref.values)


def test_ssp2_read_as_ssp1_keeps_lines_and_drops_metadata():
    """Structural check: the 1.0 form of a 2.0 file renames the FMI 3 types, drops MetaData, keeps
    every line number (the messages name the line of the original file)."""
    root = etree.fromstring(_as_ssp2(_flat_ssd()).encode())
    one = as_ssp1(root, "x.ssd")
    assert one.get("version") == "1.0" and root.get("version") == "2.0"
    assert not one.findall(f".//{{{NS['ssc']}}}Float64") and not one.findall(f".//{{{NS['ssc']}}}MetaData")
    assert len(one.findall(f".//{{{NS['ssc']}}}Real")) == len(root.findall(f".//{{{NS['ssc']}}}Float64")) > 0
    assert [e.sourceline for e in one.iter(f"{{{NS['ssd']}}}Connector")] == \
        [e.sourceline for e in root.iter(f"{{{NS['ssd']}}}Connector")]
    assert check(root, "x.ssd") == [] or schema2_dir() is not None


# ------------------------------------------------------------------ parameter mappings
def _mapped_ssd(mapping: str) -> str:
    """The chain with the system's binding through ``mapping`` (an ``ssd:ParameterMapping``)."""
    return _flat_ssd().replace('<ssd:ParameterBinding source="resources/system%20values.ssv"/>',
                               f'<ssd:ParameterBinding source="resources/system%20values.ssv">{mapping}'
                               "</ssd:ParameterBinding>")


MAP_SSV = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet '
           'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
           'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="system values">'
           "<ssv:Parameters>"
           '<ssv:Parameter name="G"><ssv:Real value="4.0"/></ssv:Parameter>'
           '<ssv:Parameter name="T_in"><ssv:Real value="-250.0" unit="degC"/></ssv:Parameter>'
           '<ssv:Parameter name="unused"><ssv:Real value="7.0"/></ssv:Parameter>'
           "</ssv:Parameters><ssv:Units>"
           '<ssc:Unit name="degC"><ssc:BaseUnit K="1" offset="273.15"/></ssc:Unit>'
           "</ssv:Units></ssv:ParameterSet>\n")
#: ``G`` (4.0) -> ``gain`` halved; ``T_in`` in degC -> ``u_sys`` in K (273.15 - 250 = 23.15 K).
ENTRIES = ('<ssm:MappingEntry source="G" target="gain"><ssc:LinearTransformation factor="0.5" offset="0"/>'
           '</ssm:MappingEntry><ssm:MappingEntry source="T_in" target="u_sys"/>')


@pytest.mark.parametrize("where", ["inline", "file"])
def test_parameter_mapping_linear_and_unit_conversion(c_fmu, tmp_path, where):
    """A mapping, inline or in an .ssm file: renamed parameters, a linear transformation, a degC
    value converted into the K of its target, an unmapped parameter not applied; the run equals
    the system built by hand with the values computed here."""
    if where == "inline":
        mapping = f"<ssd:ParameterMapping>{SSM_HEAD}{ENTRIES}</ssm:ParameterMapping></ssd:ParameterMapping>"
        extra = {}
    else:
        mapping = '<ssd:ParameterMapping source="resources/map.ssm"/>'
        extra = {"resources/map.ssm": f'<?xml version="1.0" encoding="UTF-8"?>\n{SSM_HEAD}{ENTRIES}'
                                      "</ssm:ParameterMapping>\n"}
    s = read_ssp(_ssp2_archive(tmp_path / "map.ssp", _mapped_ssd(mapping), c_fmu, MAP_SSV, extra))
    u_kelvin = -250.0 + 273.15
    assert s.components["Lag_1"].parameters == {"y0": 0.1, "k": 4.0 * 0.5, "u": u_kelvin}
    got = _run(s)
    ref_sys, _ = _lag_reference(c_fmu, "jacobi")
    ref_sys.components["Lag_1"].parameters["u"] = u_kelvin
    ref = _run(ref_sys)
    np.testing.assert_array_equal(got.values, ref.values)
    t = got.time  # the first lag's closed form with the mapped values
    np.testing.assert_allclose(got.column("Lag_1.y"), u_kelvin + (0.1 - u_kelvin) * np.exp(-2.0 * t),
                               rtol=1e-12, atol=1e-12)


def test_suppressed_unit_conversion_and_swap(c_fmu, tmp_path):
    """suppressUnitConversion: the degC number goes to K unchanged; a -> b, b -> a swaps (entries are
    applied once, they do not chain)."""
    ssv = MAP_SSV.replace('name="unused"><ssv:Real value="7.0"/>', 'name="G2"><ssv:Real value="3.0"/>')
    ssm = (f'{SSM_HEAD}<ssm:MappingEntry source="G" target="G2"/><ssm:MappingEntry source="G2" target="G"/>'
           '<ssm:MappingEntry source="G" target="gain"/>'
           '<ssm:MappingEntry source="T_in" target="u_sys" suppressUnitConversion="true"/></ssm:ParameterMapping>')
    ssd = _mapped_ssd('<ssd:ParameterMapping source="resources/map.ssm"/>').replace(
        '<ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>',
        '<ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="G" kind="parameter"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="G2" kind="parameter"><ssc:Real/></ssd:Connector>')
    from cosim.system.ssp.archive import SSPArchive
    from cosim.system.ssp.elements import components, element_tree
    from cosim.system.ssp.parameters import parameter_sets
    from cosim.system.ssp.reader import read_ssd
    from cosim.system.ssp.schema import q
    path = _ssp2_archive(tmp_path / "swap.ssp", ssd, c_fmu, ssv, {"resources/map.ssm": ssm})
    with SSPArchive(path) as ssp:
        top = element_tree(ssp, read_ssd(ssp).find(q("ssd", "System")), (), True)
        assert list(components(top))
        (prefix, params, _), _inline = parameter_sets(ssp, top)
    got = {p[0]: float(p[2]) for p in params}
    assert got == {"G2": 4.0, "G": 3.0, "gain": 4.0, "u_sys": -250.0}
    s = read_ssp(path)
    assert s.components["Lag_1"].parameters["u"] == -250.0


def test_template_entries_with_empty_source_map_nothing(c_fmu, tmp_path):
    """Entries with ``source=""`` (the template entries OMSimulator's ``exportSSMTemplate`` writes, one
    per parameter still to be mapped, left in its test-suite ``.ssm`` files) name no parameter: the
    archive runs, the filled entries apply as without the templates, and a template to a target that
    a filled entry also names is no second entry to that target."""
    templates = ('<ssm:MappingEntry source="" target="gain"/><ssm:MappingEntry source="" target="Lag 1.y0"/>'
                 '<ssm:MappingEntry source="" target="nope.nothing"/>')
    ssm = (f'<?xml version="1.0" encoding="UTF-8"?>\n{SSM_HEAD}{templates}{ENTRIES}{templates}'
           "</ssm:ParameterMapping>\n")
    path = _ssp2_archive(tmp_path / "template.ssp", _mapped_ssd('<ssd:ParameterMapping source="resources/map.ssm"/>'),
                         c_fmu, MAP_SSV, {"resources/map.ssm": ssm})
    plain = _ssp2_archive(tmp_path / "plain.ssp", _mapped_ssd('<ssd:ParameterMapping source="resources/map.ssm"/>'),
                          c_fmu, MAP_SSV, {"resources/map.ssm": f"{SSM_HEAD}{ENTRIES}</ssm:ParameterMapping>"})
    s, ref = read_ssp(path), read_ssp(plain)
    u_kelvin = -250.0 + 273.15
    assert s.components["Lag_1"].parameters == {"y0": 0.1, "k": 4.0 * 0.5, "u": u_kelvin}
    assert s.components["Lag_1"].parameters == ref.components["Lag_1"].parameters
    np.testing.assert_array_equal(_run(s).values, _run(ref).values)
    only = _ssp2_archive(tmp_path / "only.ssp", _mapped_ssd('<ssd:ParameterMapping source="resources/map.ssm"/>'),
                         c_fmu, MAP_SSV, {"resources/map.ssm": f"{SSM_HEAD}{templates}</ssm:ParameterMapping>"})
    # only templates: a mapping that applies nothing (the set's parameters are not applied unmapped)
    assert read_ssp(only).components["Lag_1"].parameters == {"y0": 0.1}  # y0: the component's own binding


@pytest.mark.parametrize("kind,table,bound,expected", [
    ("IntegerMappingTransformation", '<ssc:MapEntry source="3" target="30"/>', "3", 30),
    ("IntegerMappingTransformation", '<ssc:MapEntry source="4" target="40"/>', "3", 3),  # unmapped: kept
    ("BooleanMappingTransformation", '<ssc:MapEntry source="true" target="false"/>', "true", False),
])
def test_mapping_tables(kind, table, bound, expected):
    """Integer and Boolean mapping tables: a mapped value is replaced, an unmapped one kept."""
    from cosim.system.ssp.mapping import mapping_entry
    from cosim.system.ssp.ssp2 import check as check2
    root = etree.fromstring(f'{SSM_HEAD}<ssm:MappingEntry source="a" target="b"><ssc:{kind}>{table}'
                            f"</ssc:{kind}></ssm:MappingEntry></ssm:ParameterMapping>".encode())
    assert check2(root, "m.ssm") == []
    e = mapping_entry(None, root[0], "m.ssm")  # type: ignore[arg-type]
    typ = "Integer" if kind.startswith("Integer") else "Boolean"
    x = int(bound) if typ == "Integer" else bound == "true"
    assert e.apply(x, typ, lambda m: pytest.fail(m)) == expected


def test_linear_transformation_on_a_boolean_is_refused():
    from cosim.system.ssp.mapping import MappingEntry

    def fail(msg):
        raise SSPError(msg)
    e = MappingEntry("a", "b", "m.ssm line 2: MappingEntry", kind="LinearTransformation", factor=2.0)
    with pytest.raises(SSPError, match="LinearTransformation> of 'a' -> 'b' does not apply to a Boolean"):
        e.apply(True, "Boolean", fail)


# ------------------------------------------------------------------ hostile archives
def _hostile(tmp: Path, c_fmu: Path) -> dict[str, tuple[Path, str]]:
    def mapped(name: str, entries: str, extra: dict | None = None, source: str = "resources/map.ssm"):
        files = {"resources/map.ssm": f"{SSM_HEAD}{entries}</ssm:ParameterMapping>"} if extra is None else extra
        return _ssp2_archive(tmp / f"{name}.ssp", _mapped_ssd(f'<ssd:ParameterMapping source="{source}"/>'),
                             c_fmu, MAP_SSV, files)
    ssd2 = _as_ssp2(_flat_ssd())
    return {
        "unknown_target": (mapped("unknown_target", '<ssm:MappingEntry source="G" target="Lag 1.nope"/>'),
                           "parameter 'Lag 1.nope': component Lag 1 (Lag FMU.fmu) has no variable 'nope'"),
        "unknown_source": (mapped("unknown_source", '<ssm:MappingEntry source="H" target="gain"/>'),
                           "maps parameter 'H', which resources/system values.ssv does not have"),
        "duplicate": (mapped("duplicate", '<ssm:MappingEntry source="G" target="gain"/>'
                             '<ssm:MappingEntry source="unused" target="gain"/>'),
                      "'unused' and 'G' both map to 'gain'"),
        "nan_factor": (mapped("nan_factor", '<ssm:MappingEntry source="G" target="gain">'
                              '<ssc:LinearTransformation factor="NaN"/></ssm:MappingEntry>'),
                       "LinearTransformation factor='NaN' is not finite"),
        "huge_factor": (mapped("huge_factor", '<ssm:MappingEntry source="G" target="gain">'
                               '<ssc:LinearTransformation factor="1e306" offset="1.79e308"/></ssm:MappingEntry>'
                               '<ssm:MappingEntry source="T_in" target="u_sys"/>'),
                        "'G' -> 'gain': 1e+306 * 4.0 + 1.79e+308 is not finite"),
        "table_twice": (mapped("table_twice", '<ssm:MappingEntry source="G" target="gain">'
                               '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/>'
                               '<ssc:MapEntry source="1" target="3"/></ssc:IntegerMappingTransformation>'
                               '</ssm:MappingEntry>'),
                        "IntegerMappingTransformation of 'G' maps '1' twice"),
        "dotdot": (mapped("dotdot", "", {}, "../map.ssm"), "'../map.ssm' leaves the archive"),
        "missing_ssm": (mapped("missing_ssm", "", {}), "ParameterMapping source 'resources/map.ssm' is not "
                                                       "in the archive"),
        "ssm_schema": (mapped("ssm_schema", '<ssm:MappingEntry source="G"/>'),
                       "resources/map.ssm line 1:"),
        "no_unit_definition": (_ssp2_archive(tmp / "no_unit_definition.ssp", _mapped_ssd(
            '<ssd:ParameterMapping source="resources/map.ssm"/>'), c_fmu,
            MAP_SSV.replace('unit="degC"', 'unit="degR"'),
            {"resources/map.ssm": f'{SSM_HEAD}<ssm:MappingEntry source="T_in" target="u_sys"/>'
                                  "</ssm:ParameterMapping>"}),
            "no definition of unit 'degR'"),
        "wrong_dimension": (_ssp2_archive(tmp / "wrong_dimension.ssp", _mapped_ssd(
            '<ssd:ParameterMapping source="resources/map.ssm"/>'), c_fmu,
            MAP_SSV.replace('unit="degC"', 'unit="s"'),
            {"resources/map.ssm": f'{SSM_HEAD}<ssm:MappingEntry source="T_in" target="u_sys"/>'
                                  "</ssm:ParameterMapping>"}),
            "value in 's' (s^1) cannot be converted to 'K' (K^1)"),
        "clock": (_ssp2_archive(tmp / "clock.ssp", ssd2.replace(
            '<ssd:Connector name="gain" kind="parameter"><ssc:Float64/>',
            '<ssd:Connector name="gain" kind="parameter"><ssc:Clock/>'), c_fmu),
            "<Clock> is not supported (clocks)"),
        "dimension": (_ssp2_archive(tmp / "dimension.ssp", ssd2.replace(
            '<ssd:Connector name="gain" kind="parameter"><ssc:Float64/>',
            '<ssd:Connector name="gain" kind="parameter"><ssc:Float64/><ssc:Dimension size="3"/>'), c_fmu),
            "<Dimension> is not supported (arrays (dimensions))"),
        "scheduled": (_ssp2_archive(tmp / "scheduled.ssp", ssd2.replace(
            'name="Lag 2" source', 'name="Lag 2" implementation="ScheduledExecution" source'), c_fmu),
            "component 'Lag 2': implementation 'ScheduledExecution' is not supported"),
        "ssp2_schema": (_ssp2_archive(tmp / "ssp2_schema.ssp", ssd2.replace('startTime="0"', 'startTime="soon"'),
                                      c_fmu), "SystemStructure.ssd line"),
        "version": (_ssp2_archive(tmp / "version.ssp", ssd2.replace('version="2.0" name="Lag chain"',
                                                                    'version="2.1" name="Lag chain"'), c_fmu),
                    "version '2.1'; this master reads SSP 1.0 (version 1.x) and SSP 2.0 (version 2.0)"),
    }


CASES = ["unknown_target", "unknown_source", "duplicate", "nan_factor", "huge_factor", "table_twice", "dotdot",
         "missing_ssm", "ssm_schema", "no_unit_definition", "wrong_dimension", "clock", "dimension", "scheduled", "ssp2_schema",
         "version"]


@pytest.fixture(scope="module")
def hostile(tmp_path_factory, c_fmu):
    return _hostile(tmp_path_factory.mktemp("hostile2"), c_fmu)


@pytest.mark.parametrize("case", CASES)
def test_hostile_ssp2_one_line_error(hostile, case):
    path, expected = hostile[case]
    with pytest.raises(SSPError) as info:
        read_ssp(path)
    msg = str(info.value.errors[0]) if hasattr(info.value, "errors") else str(info.value)
    text = str(info.value)
    assert "\n" not in msg and path.name in text, text
    assert expected in text, text


def test_huge_mapping_file_refused(c_fmu, tmp_path, monkeypatch):
    """An .ssm over the archive's bound for XML files is refused before it is parsed (the bound
    lowered here so that the test writes a small file)."""
    import cosim.system.ssp.archive as archive
    monkeypatch.setattr(archive, "MAX_XML_BYTES", 5000)
    ssm = SSM_HEAD + '<ssm:MappingEntry source="G" target="gain"/>' * 200
    path = _ssp2_archive(tmp_path / "huge.ssp", _mapped_ssd('<ssd:ParameterMapping source="resources/map.ssm"/>'),
                         c_fmu, MAP_SSV, {"resources/map.ssm": ssm + "</ssm:ParameterMapping>"})
    with pytest.raises(SSPError, match="resources/map.ssm' has .* bytes, more than the 5000 allowed"):
        read_ssp(path)


# ------------------------------------------------------------------ SSP 2.0 export
@pytest.mark.parametrize("toml,stop", [(OSC, 2.0), (PAPER, 0.3)], ids=["oscillator", "paper"])
def test_export_ssp2_import_same_run_bit_for_bit(toml, stop, tmp_path):
    """TOML run with FMUs == run of the archive exported as SSP 2.0, every value of every row; the
    files say version 2.0 and pass our structural checks."""
    s = _shortened(toml, stop)
    ref = _run(s)
    out = tmp_path / "x2.ssp"
    write_ssp(_shortened(toml, stop), out, version="2.0")
    with zipfile.ZipFile(out) as z:
        xml = {n: etree.fromstring(z.read(n)) for n in z.namelist() if n.endswith((".ssd", ".ssv"))}
    assert xml and all(r.get("version") == "2.0" for r in xml.values())
    for n, r in xml.items():
        assert check(r, n) == [], n
    got = _run(read_ssp(out))
    assert got.columns == ref.columns
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.values, ref.values)


def test_cli_export_ssp2(tmp_path, capsys):
    from cosim.cli.main import main
    out = tmp_path / "osc2.ssp"
    assert main(["export-ssp", str(OSC), "--ssp", "2", "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as z:
        assert etree.fromstring(z.read("SystemStructure.ssd")).get("version") == "2.0"
    with pytest.raises(SSPError, match="export writes SSP '1.0' or '2.0'"):
        write_ssp(_shortened(OSC, 0.1), tmp_path / "bad.ssp", version="3.0")


@pytest.mark.skipif(schema2_dir() is None, reason="the SSP 2.0 schemas are not available locally "
                    "(set COSIM_SSP2_SCHEMAS to the standard's schema/ folder)")
def test_export_valid_against_ssp2_schemas(tmp_path):
    """The exported SSD and SSV files against the standard's SSP 2.0 schemas."""
    from cosim.system.ssp.ssp2 import validate2
    out = tmp_path / "osc2.ssp"
    write_ssp(_shortened(OSC, 0.1), out, version="2.0")
    folder = schema2_dir()
    assert folder is not None and os.path.isdir(folder)
    with zipfile.ZipFile(out) as z:
        for n in z.namelist():
            if n.endswith((".ssd", ".ssv")):
                assert validate2(etree.fromstring(z.read(n)), n, folder) == [], n
