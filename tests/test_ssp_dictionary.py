"""SSB signal dictionaries in the SSP reader (cosim.system.ssp.dictionary), SSP 1.0 and 2.0.

Every archive here is written by the test, per the standard: the oscillator exported by
``cosim export-ssp``, then rewritten so that its two connections go through a signal dictionary
(inline in the SSD, or an ``.ssb`` file of the archive; a flat system, and one with a component
in a nested system that reaches the dictionary through its own reference, with no system
connectors). Such an archive must build the same connections and give the same run, bit for
bit, as the exported archive with direct connections and as the in-process run of the TOML
system (verification: the same master and FMU, connections reached two ways). Then the hostile
cases, one line each.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from cosim.system.ssp import NS, SSPError, read_ssp
from cosim.system.system import System
from tests.test_ssp import OSC, _archive, _flat_ssd, _lag_reference, _run, _shortened

STOP = 0.5
SSD_NAME = "SystemStructure.ssd"
#: The oscillator's two signals: entry -> (writer, readers).
ROUTES = {"mass1 position": (("mass1", "x"), [("mass2", "x_other")]),
          "mass2 position": (("mass2", "x"), [("mass1", "x_other")])}


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _sub(parent, prefix: str, tag: str, **attrib: str):
    return etree.SubElement(parent, _q(prefix, tag), {k: v for k, v in attrib.items()})


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> dict[str, Path]:
    """The oscillator exported with ``cosim export-ssp`` as SSP 1.0 and as SSP 2.0."""
    from cosim.cli.main import main

    tmp = tmp_path_factory.mktemp("osc")
    out = {"1.0": tmp / "osc1.ssp", "2.0": tmp / "osc2.ssp"}
    assert main(["export-ssp", str(OSC), "-o", str(out["1.0"])]) == 0
    assert main(["export-ssp", str(OSC), "--ssp", "2", "-o", str(out["2.0"])]) == 0
    return out


def _ssb(version: str, entries: dict[str, tuple[str, str]], units: bool = True):
    """An ``ssb:SignalDictionary`` element with ``entries`` (name -> (type, unit)) and its units."""
    d = etree.Element(_q("ssb", "SignalDictionary"), nsmap={"ssb": NS["ssb"], "ssc": NS["ssc"]},
                      version=version)
    for name, (typ, unit) in entries.items():
        _sub(_sub(d, "ssb", "DictionaryEntry", name=name), "ssc", typ, unit=unit)
    if units:
        _sub(_sub(_sub(d, "ssb", "Units"), "ssc", "Unit", name="m"), "ssc", "BaseUnit", m="1")
    return d


def _reference(elements, name: str, kinds: dict[str, str], typ: str | None):
    ref = _sub(elements, "ssd", "SignalDictionaryReference", name=name, dictionary="bus")
    conns = _sub(ref, "ssd", "Connectors")
    for entry, kind in kinds.items():
        c = _sub(conns, "ssd", "Connector", name=entry, kind=kind)
        if typ is not None:
            _sub(c, "ssc", typ, unit="m")
    return ref


def _connect(connections, start: tuple[str, str], end: tuple[str, str]) -> None:
    _sub(connections, "ssd", "Connection", startElement=start[0], startConnector=start[1],
         endElement=end[0], endConnector=end[1])


def _declare(system, ssb, source: str | None) -> None:
    """``ssd:SignalDictionaries`` on ``system``, after its connections (the schema's order)."""
    decl = etree.Element(_q("ssd", "SignalDictionaries"))
    d = _sub(decl, "ssd", "SignalDictionary", name="bus")
    if source is None:
        d.append(ssb)
    else:
        d.set("source", source)
    after = system.find(_q("ssd", "Connections"))
    after.addnext(decl)


def routed(archive: Path, out: Path, *, ssb_file: str | None = None, nested: bool = False,
           typed: bool = True) -> Path:
    """``archive`` (exported, direct connections) rewritten to route its connections through a
    signal dictionary ``bus``: inline (``ssb_file`` None) or in the archive's ``ssb_file``;
    ``nested``: ``mass2`` inside a system ``Sub`` with its own reference to the dictionary;
    ``typed``: the references' connectors declare their type and unit."""
    with zipfile.ZipFile(archive) as z:
        files = {n: z.read(n) for n in z.namelist()}
    root = etree.fromstring(files[SSD_NAME])
    version = root.get("version")
    typ = "Float64" if version == "2.0" else "Real"
    rtyp = typ if typed else None
    top = root.find(_q("ssd", "System"))
    elements = top.find(_q("ssd", "Elements"))
    connections = top.find(_q("ssd", "Connections"))
    for c in list(connections):
        connections.remove(c)
    ssb = _ssb(version, {e: (typ, "m") for e in ROUTES})
    if not nested:
        _reference(elements, "bus", {e: "inout" for e in ROUTES}, rtyp)
        for entry, (writer, readers) in ROUTES.items():
            _connect(connections, writer, ("bus", entry))
            for r in readers:
                _connect(connections, ("bus", entry), r)
    else:
        # the system-level set names "mass2.k"; below Sub the component binding alone gives the values
        top.remove(top.find(_q("ssd", "ParameterBindings")))
        mass2 = next(c for c in elements if c.get("name") == "mass2")
        sub = _sub(elements, "ssd", "System", name="Sub")
        sub_elements = _sub(sub, "ssd", "Elements")
        sub_elements.append(mass2)
        _reference(sub_elements, "bus", {"mass1 position": "output", "mass2 position": "input"}, rtyp)
        sub_conns = _sub(sub, "ssd", "Connections")
        _connect(sub_conns, ("mass2", "x"), ("bus", "mass2 position"))
        _connect(sub_conns, ("bus", "mass1 position"), ("mass2", "x_other"))
        _reference(elements, "bus", {"mass1 position": "input", "mass2 position": "output"}, rtyp)
        _connect(connections, ("mass1", "x"), ("bus", "mass1 position"))
        _connect(connections, ("bus", "mass2 position"), ("mass1", "x_other"))
    _declare(top, ssb, ssb_file)
    if ssb_file is not None:
        files[ssb_file] = etree.tostring(ssb, xml_declaration=True, encoding="UTF-8")
    files[SSD_NAME] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    return _write(out, files)


def _write(out: Path, files: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in files.items():
            z.writestr(n, data)
    return out


def _files(archive: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(archive) as z:
        return {n: z.read(n) for n in z.namelist()}


def _edit(archive: Path, out: Path, name: str, *pairs: tuple[str, str]) -> Path:
    """A copy of ``archive`` with, in its file ``name``, each ``old`` (which must be there) replaced
    by ``new`` once."""
    files = _files(archive)
    text = files[name].decode()
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    files[name] = text.encode()
    return _write(out, files)


def _edit_ssd(archive: Path, out: Path, change) -> Path:
    """A copy of ``archive`` with ``change`` applied to its parsed SSD."""
    files = _files(archive)
    root = etree.fromstring(files[SSD_NAME])
    change(root)
    files[SSD_NAME] = etree.tostring(root)
    return _write(out, files)


def _connections(s: System) -> list[tuple[str, str, str | None]]:
    return [(c.source, c.target, c.convert) for c in s.connections]


def _stopped(s: System) -> System:
    s.stop_time = STOP
    return s


# ------------------------------------------------------------------ same run, bit for bit
@pytest.fixture(scope="module")
def reference(exported):
    """The direct archive's connections and run, and the TOML system's in-process run."""
    direct = _stopped(read_ssp(exported["1.0"]))
    with _shortened(OSC, STOP).build(master="inprocess") as ex:
        inproc = ex.run()
    return _connections(direct), _run(direct), inproc


@pytest.mark.parametrize("version", ["1.0", "2.0"])
@pytest.mark.parametrize("where", ["inline", "ssb"])
def test_dictionary_same_run_as_direct_connections(exported, reference, tmp_path, version, where):
    """The oscillator's connections through a dictionary (inline or a .ssb, SSP 1.0 or 2.0): the
    same connections as the exported archive, the same run bit for bit as it (FMU master) and as
    the TOML system in process."""
    links, direct, inproc = reference
    path = routed(exported[version], tmp_path / "bus.ssp", ssb_file=None if where == "inline" else "resources/bus.ssb")
    with zipfile.ZipFile(path) as z:
        ssd = z.read(SSD_NAME).decode()
    assert "SignalDictionaryReference" in ssd and 'startElement="mass1" startConnector="x" endElement="mass2"' not in ssd
    s = _stopped(read_ssp(path))
    assert _connections(s) == links == [("mass2.x", "mass1.x_other", None), ("mass1.x", "mass2.x_other", None)]
    got = _run(s)
    assert got.columns == direct.columns == inproc.columns
    np.testing.assert_array_equal(got.time, direct.time)
    np.testing.assert_array_equal(got.values, direct.values)
    np.testing.assert_array_equal(got.values, inproc.values)
    assert np.ptp(got.column("mass2.x")) > 1e-3  # the coupling moved the second mass (it starts at rest)


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_nested_system_reaches_the_dictionary_without_connectors(exported, reference, tmp_path, version):
    """``mass2`` inside ``Sub``, which has no connectors: its own reference to the dictionary of
    the top system carries both signals across the boundary; the same run as the flat system."""
    _, direct, _ = reference
    s = _stopped(read_ssp(routed(exported[version], tmp_path / "nested.ssp", ssb_file="bus.ssb", nested=True)))
    assert list(s.components) == ["mass1", "Sub_mass2"]
    assert _connections(s) == [("Sub_mass2.x", "mass1.x_other", None), ("mass1.x", "Sub_mass2.x_other", None)]
    got = _run(s)
    assert got.columns == [c.replace("mass2.", "Sub_mass2.") for c in direct.columns]
    np.testing.assert_array_equal(got.values, direct.values)


def test_cli_runs_a_dictionary_archive(exported, tmp_path):
    """``cosim run`` of the archive with an inline dictionary writes the CSV of the direct archive."""
    from cosim.cli.main import main

    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    path = routed(exported["1.0"], tmp_path / "bus.ssp")
    assert main(["run", str(path), "--quiet", "--stop-time", "0.2", "--csv", str(a)]) == 0
    assert main(["run", str(exported["1.0"]), "--quiet", "--stop-time", "0.2", "--csv", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()


def _lag_chain_with_dictionary() -> str:
    """The hand-written lag chain of tests/test_ssp.py with its input ``u_sys -> Lag 1.u`` and its
    link ``Lag 1.y -> Lag 2.u`` through an inline dictionary, and ``Lag 2.y`` reaching the system
    output through a second reference (a tap)."""
    ssd = _flat_ssd()
    entries = "".join(f'<ssb:DictionaryEntry name="{n}"><ssc:Real unit="K"/></ssb:DictionaryEntry>'
                      for n in ("u", "y1", "y2"))
    ref = ('<ssd:SignalDictionaryReference name="{name}" dictionary="sig"><ssd:Connectors>'
           + "".join(f'<ssd:Connector name="{n}" kind="inout"><ssc:Real unit="K"/></ssd:Connector>'
                     for n in ("u", "y1", "y2")) + "</ssd:Connectors></ssd:SignalDictionaryReference>")
    for old, new in [
        ('</ssd:Elements>', ref.format(name="sig") + ref.format(name="tap") + "</ssd:Elements>"),
        ('<ssd:Connection startConnector="u_sys" endElement="Lag 1" endConnector="u"/>',
         '<ssd:Connection startConnector="u_sys" endElement="sig" endConnector="u"/>'
         '<ssd:Connection startElement="sig" startConnector="u" endElement="Lag 1" endConnector="u"/>'),
        ('<ssd:Connection startElement="Lag 1" startConnector="y" endElement="Lag 2" endConnector="u"/>',
         '<ssd:Connection startElement="Lag 1" startConnector="y" endElement="sig" endConnector="y1"/>'
         '<ssd:Connection startElement="sig" startConnector="y1" endElement="Lag 2" endConnector="u"/>'),
        ('<ssd:Connection startElement="Lag 2" startConnector="y" endConnector="y_out"/>',
         '<ssd:Connection startElement="Lag 2" startConnector="y" endElement="sig" endConnector="y2"/>'
         '<ssd:Connection startElement="tap" startConnector="y2" endConnector="y_out"/>'),
        ("</ssd:Connections></ssd:System>",
         '</ssd:Connections><ssd:SignalDictionaries><ssd:SignalDictionary name="sig">'
         f'<ssb:SignalDictionary xmlns:ssb="{NS["ssb"]}" version="1.0">{entries}</ssb:SignalDictionary>'
         "</ssd:SignalDictionary></ssd:SignalDictionaries></ssd:System>"),
    ]:
        assert old in ssd, old
        ssd = ssd.replace(old, new, 1)
    return ssd


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_lag_chain_through_a_dictionary(c_fmu, tmp_path, algorithm):
    """A C FMU of a third party's kind: a system input bound to a value writes an entry (its value
    reaches ``Lag 1.u`` as a start value), a component output writes another, a second reference
    reads a third into a system output; the same system and run, bit for bit, as the chain built
    in Python with direct connections."""
    s = read_ssp(_archive(tmp_path / "chain.ssp", _lag_chain_with_dictionary(), c_fmu))
    assert list(s.components) == ["Lag_1", "Lag_2"]
    assert s.components["Lag_1"].parameters == {"y0": 0.1, "k": 2.0, "u": 1.0}
    assert _connections(s) == [("Lag_1.y", "Lag_2.u", None)]
    s.algorithm = algorithm
    _, ref = _lag_reference(c_fmu, algorithm)
    got = _run(s)
    assert got.columns == ref.columns
    np.testing.assert_array_equal(got.values, ref.values)


# ------------------------------------------------------------------ hostile archives, one line each
W_MASS1 = '<ssd:Connection startElement="mass1" startConnector="x" endElement="bus" endConnector="mass1 position"/>'
W_MASS2 = '<ssd:Connection startElement="mass2" startConnector="x" endElement="bus" endConnector="mass2 position"/>'
R_SUB = ('<ssd:Connection startElement="bus" startConnector="mass1 position" endElement="mass2" '
         'endConnector="x_other"/>')
ENTRY1 = '<ssb:DictionaryEntry name="mass1 position"><ssc:Real unit="m"/></ssb:DictionaryEntry>'
BUS = "resources/bus.ssb"


def _unwrap(root) -> None:
    """The inline dictionary's entries directly in ``ssd:SignalDictionary`` (no ``ssb:SignalDictionary``)."""
    decl = next(root.iter(_q("ssd", "SignalDictionary")))
    inner = decl[0]
    decl.remove(inner)
    decl.extend(inner.findall(_q("ssb", "DictionaryEntry")))


def _also_source(root) -> None:
    next(root.iter(_q("ssd", "SignalDictionary"))).set("source", BUS)


def _other_type(root) -> None:
    next(root.iter(_q("ssd", "SignalDictionary"))).set("type", "application/x-can-database")


def _hostile_cases(tmp: Path, exported: dict[str, Path]) -> dict[str, tuple[Path, str]]:
    """name -> (archive, what the one-line error must say)."""
    inline = routed(exported["1.0"], tmp / "inline.ssp")
    ssb = routed(exported["1.0"], tmp / "ssb.ssp", ssb_file=BUS)
    untyped = routed(exported["1.0"], tmp / "untyped.ssp", ssb_file=BUS, typed=False)
    nested = routed(exported["1.0"], tmp / "nested.ssp", ssb_file=BUS, nested=True)
    ssb2 = routed(exported["2.0"], tmp / "ssb2.ssp", ssb_file=BUS)
    dictionary = "signal dictionary 'bus' of system oscillator"
    directory = _files(ssb)
    del directory[BUS]
    directory[BUS + "/"] = b""

    def case(name: str) -> Path:
        return tmp / f"{name}.ssp"
    return {
        "no_writer": (_edit(inline, case("no_writer"), SSD_NAME, (W_MASS1, "")),
                      f"entry 'mass1 position' of {dictionary} is read (connector 'bus.mass1 position') but has "
                      "no writer; expected one connection into a connector 'mass1 position' of a reference to 'bus'"),
        "two_writers": (_edit(inline, case("two_writers"), SSD_NAME,
                              (W_MASS2, W_MASS2.replace("mass2 position", "mass1 position"))),
                        "entry 'mass1 position' of signal dictionary 'bus' has two writers through signal "
                        "dictionary reference bus, 'mass1.x' (line 64) and 'mass2.x'; expected one"),
        "two_writers_two_references": (_edit(nested, case("two_writers_two_references"), SSD_NAME,
                                             ('name="mass1 position" kind="output"', 'name="mass1 position" kind="inout"'),
                                             (W_MASS2, W_MASS2.replace("mass2 position", "mass1 position"))),
                                       f"entry 'mass1 position' of {dictionary} has two writers, "),
        "unknown_dictionary": (_edit(inline, case("unknown_dictionary"), SSD_NAME,
                                     ('dictionary="bus"', 'dictionary="nope"')),
                               "signal dictionary reference bus: dictionary 'nope' is not declared in its system or "
                               "an enclosing one; declared there: bus"),
        "nested_lookup_goes_up_only": (_edit(nested, case("nested_lookup_goes_up_only"), SSD_NAME,
                                             ('<ssd:SignalDictionaries><ssd:SignalDictionary name="bus" '
                                              'source="resources/bus.ssb"/></ssd:SignalDictionaries>', ''),
                                             ('</ssd:Connections></ssd:System>', '</ssd:Connections>'
                                              '<ssd:SignalDictionaries><ssd:SignalDictionary name="bus" '
                                              'source="resources/bus.ssb"/></ssd:SignalDictionaries></ssd:System>')),
                                       "signal dictionary reference bus: dictionary 'bus' is not declared in its "
                                       "system or an enclosing one; declared there: (none)"),
        "unknown_entry": (_edit(ssb, case("unknown_entry"), SSD_NAME, *[('"mass1 position"', '"mass3 position"')] * 3),
                          f"connector 'mass3 position' of signal dictionary reference bus: {dictionary} has no entry "
                          "'mass3 position'; its entries are: mass1 position, mass2 position"),
        "duplicate_dictionary": (_edit(ssb, case("duplicate_dictionary"), SSD_NAME,
                                       ('<ssd:SignalDictionary name="bus" source="resources/bus.ssb"/>',
                                        '<ssd:SignalDictionary name="bus" source="resources/bus.ssb"/>' * 2)),
                                 f"{dictionary}: declared twice in system oscillator; expected unique names"),
        "duplicate_entry": (_edit(ssb, case("duplicate_entry"), BUS, (ENTRY1, ENTRY1 * 2)),
                            f"resources/bus.ssb line 2: {dictionary}: entry 'mass1 position' declared twice"),
        "cycle": (_edit(nested, case("cycle"), SSD_NAME,
                        ('<ssd:System name="Sub"><ssd:Elements>', '<ssd:System name="Sub"><ssd:Connectors>'
                         '<ssd:Connector name="out" kind="output"/></ssd:Connectors><ssd:Elements>'),
                        (R_SUB, R_SUB + '<ssd:Connection startElement="bus" startConnector="mass1 position" '
                         'endConnector="out"/>'),
                        (W_MASS1, W_MASS1.replace('startElement="mass1" startConnector="x"',
                                                  'startElement="Sub" startConnector="out"'))),
                  f"entry 'mass1 position' of {dictionary} is written from its own value (a cycle through signal "
                  "dictionary references: Sub.bus.mass1 position <- Sub.out <- Sub.bus.mass1 position); expected a "
                  "writer outside the cycle"),
        "reference_type": (_edit(ssb, case("reference_type"), BUS, ('<ssc:Real unit="m"/>', '<ssc:Integer/>')),
                           f"connector 'mass1 position' of signal dictionary reference bus: declared Real but entry "
                           f"'mass1 position' of {dictionary} is Integer"),
        "component_type": (_edit(untyped, case("component_type"), BUS, ('<ssc:Real unit="m"/>', '<ssc:Integer/>')),
                           "connector 'x' of component mass1 is Real but the entry is Integer"),
        "reference_unit": (_edit(ssb, case("reference_unit"), BUS, ('unit="m"', 'unit="mm"')),
                           "unit 'm' but entry 'mass1 position' of signal dictionary 'bus' of system oscillator has "
                           "unit 'mm' (unit conversions are not supported)"),
        "component_unit": (_edit(untyped, case("component_unit"), BUS, ('unit="m"', 'unit="mm"')),
                           "connector 'x' of component mass1 has unit 'm' but the entry has 'mm' (unit conversions "
                           "are not supported)"),
        "unit_definition": (_edit(ssb, case("unit_definition"), BUS,
                                  ('<ssc:BaseUnit m="1"/>', '<ssc:BaseUnit m="1" factor="0.001"/>')),
                            "unit 'm' is m^1 x 0.001 in resources/bus.ssb but m^1 in the FMU of component mass1"),
        "writer_into_output": (_edit(nested, case("writer_into_output"), SSD_NAME,
                                     ('name="mass1 position" kind="input"', 'name="mass1 position" kind="output"')),
                               "connection into connector 'mass1 position' of signal dictionary reference bus (entry "
                               f"'mass1 position' of {dictionary}): the connector is an output; expected kind 'input' "
                               "or 'inout' for a writer"),
        "reader_from_input": (_edit(nested, case("reader_from_input"), SSD_NAME,
                                    ('name="mass1 position" kind="output"', 'name="mass1 position" kind="input"')),
                              "the connector is an input; expected kind 'output' or 'inout' for a reader"),
        "reference_kind": (_edit(inline, case("reference_kind"), SSD_NAME,
                                 ('name="mass1 position" kind="inout"', 'name="mass1 position" kind="parameter"')),
                           "kind 'parameter'; expected one of input, output, inout"),
        "directory": (_write(case("directory"), directory),
                      f"{dictionary}: source 'resources/bus.ssb' is a directory of the archive; expected an .ssb file"),
        "dotdot": (_edit(ssb, case("dotdot"), SSD_NAME, ('source="resources/bus.ssb"', 'source="../bus.ssb"')),
                   "source: '../bus.ssb' leaves the archive; refused"),
        "absolute": (_edit(ssb, case("absolute"), SSD_NAME, ('source="resources/bus.ssb"', 'source="/etc/bus.ssb"')),
                     "source: '/etc/bus.ssb' leaves the archive; refused"),
        "remote": (_edit(ssb, case("remote"), SSD_NAME,
                         ('source="resources/bus.ssb"', 'source="http://example.org/bus.ssb"')),
                   "'http://example.org/bus.ssb' is not a relative reference inside the archive"),
        "missing": (_edit(ssb, case("missing"), SSD_NAME, ('source="resources/bus.ssb"', 'source="resources/no.ssb"')),
                    f"{dictionary}: source 'resources/no.ssb' is not in the archive; its .ssb files are: "
                    "resources/bus.ssb"),
        "malformed": (_edit(ssb, case("malformed"), BUS, ("</ssb:SignalDictionary>", "</ssb:Signal")),
                      "resources/bus.ssb: not well-formed XML"),
        "entities": (_edit(ssb, case("entities"), BUS, ("?>\n", '?>\n<!DOCTYPE x [<!ENTITY a "a">]>\n')),
                     "resources/bus.ssb: has a DOCTYPE declaration"),
        "schema": (_edit(ssb, case("schema"), BUS, (' version="1.0"', '')),
                   "resources/bus.ssb line 2: Element '{http://ssp-standard.org/SSP1/SystemStructureSignalDictionary}"
                   "SignalDictionary': The attribute 'version' is required but missing. [SSP 1.0 schema]"),
        "no_type": (_edit(ssb, case("no_type"), BUS, ('<ssc:Real unit="m"/>', '')),
                    "resources/bus.ssb line 2: Element '{http://ssp-standard.org/SSP1/SystemStructureSignalDictionary}"
                    "DictionaryEntry': Missing child element(s)."),
        "wrong_root": (_edit(ssb, case("wrong_root"), BUS, ("<ssb:SignalDictionary", "<ssb:SignalDictionaries"),
                             ("</ssb:SignalDictionary>", "</ssb:SignalDictionaries>")),
                       "resources/bus.ssb line 2: root element <SignalDictionaries>; expected <SignalDictionary> of "
                       "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"),
        "bare_entries": (_edit_ssd(inline, case("bare_entries"), _unwrap),
                         f"{dictionary}: expected a source or one inline <ssb:SignalDictionary>; found "
                         "<DictionaryEntry>, <DictionaryEntry>"),
        "source_and_inline": (_edit_ssd(inline, case("source_and_inline"), _also_source),
                              f"{dictionary}: has a source and inline content; expected one of them"),
        "other_type": (_edit_ssd(inline, case("other_type"), _other_type),
                       f"{dictionary}: type 'application/x-can-database' is not supported; expected "
                       "application/x-ssp-signal-dictionary"),
        "ssp2_clock": (_edit(ssb2, case("ssp2_clock"), BUS, ('<ssc:Float64 unit="m"/>', '<ssc:Clock/>')),
                       "resources/bus.ssb line 2: <Clock> is not supported (clocks)"),
        "ssp2_array": (_edit(ssb2, case("ssp2_array"), BUS,
                             ('<ssc:Float64 unit="m"/>', '<ssc:Float64 unit="m"/><ssc:Dimension size="3"/>')),
                       "resources/bus.ssb line 2: <Dimension> is not supported (arrays (dimensions))"),
        "ssp2_version_in_ssp1": (_edit(ssb2, case("ssp2_version_in_ssp1"), BUS, (' version="2.0"', ' version="1.0"')),
                                 "resources/bus.ssb line 2: Element '{http://ssp-standard.org/SSP1/SystemStructureCommon}"
                                 "Float64': This element is not expected."),
    }


@pytest.fixture(scope="module")
def hostile(tmp_path_factory, exported):
    return _hostile_cases(tmp_path_factory.mktemp("hostile"), exported)


CASES = ["no_writer", "two_writers", "two_writers_two_references", "unknown_dictionary", "nested_lookup_goes_up_only",
         "unknown_entry", "duplicate_dictionary", "duplicate_entry", "cycle", "reference_type", "component_type",
         "reference_unit", "component_unit", "unit_definition", "writer_into_output", "reader_from_input",
         "reference_kind", "directory", "dotdot", "absolute", "remote", "missing", "malformed", "entities", "schema",
         "no_type", "wrong_root", "bare_entries", "source_and_inline", "other_type", "ssp2_clock", "ssp2_array",
         "ssp2_version_in_ssp1"]


def test_every_case_listed(hostile):
    assert sorted(hostile) == sorted(CASES)


@pytest.mark.parametrize("case", CASES)
def test_hostile_dictionary_one_line_error(hostile, case):
    path, expected = hostile[case]
    with pytest.raises(SSPError) as info:
        read_ssp(path)
    lines = info.value.problems
    assert len(lines) == 1 and "\n" not in lines[0], lines
    assert lines[0].startswith(f"{path.name}: "), lines[0]
    assert expected in lines[0], lines[0]


def test_huge_ssb_refused(exported, tmp_path, monkeypatch):
    """An .ssb over the archive's bound for XML files is refused before it is parsed (the bound
    lowered here so that the test writes a small file)."""
    import cosim.system.ssp.archive as archive

    monkeypatch.setattr(archive, "MAX_XML_BYTES", 5000)
    ssb = routed(exported["1.0"], tmp_path / "ssb.ssp", ssb_file=BUS)
    path = _edit(ssb, tmp_path / "huge.ssp", BUS, ("<ssb:Units>", "".join(
        f'<ssb:DictionaryEntry name="spare {i}"><ssc:Real unit="m"/></ssb:DictionaryEntry>' for i in range(200))
        + "<ssb:Units>"))
    assert zipfile.ZipFile(path).getinfo(BUS).file_size > 5000
    with pytest.raises(SSPError, match="resources/bus.ssb' has .* bytes, more than the 5000 allowed for an SSD, SSV, "
                                       "SSM or SSB file"):
        read_ssp(path)


def test_cli_one_line_and_exit_status(hostile, capsys):
    """``cosim run`` of a refused archive: exit status 2, one line on stderr, nothing run."""
    from cosim.cli.main import main

    path, expected = hostile["no_writer"]
    csv = path.with_suffix(".csv")
    assert main(["run", str(path), "--quiet", "--csv", str(csv)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and expected in err[0], err
    assert not csv.exists()
