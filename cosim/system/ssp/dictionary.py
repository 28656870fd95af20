"""SSB signal dictionaries (SSP 1.0 and 2.0): read, checked, and resolved into the direct
connections they stand for.

A system declares dictionaries in ``ssd:SignalDictionaries``: each ``ssd:SignalDictionary`` has a
name unique in that system and either a ``source`` (an ``.ssb`` file of the archive) or, inline,
one ``ssb:SignalDictionary`` element (the standard: "the source attribute ... MUST be empty"
otherwise). A signal dictionary holds ``ssb:DictionaryEntry`` elements, each a named signal with
one type element (and its unit). An ``ssd:SignalDictionaryReference`` among a system's elements
names a dictionary, looked up in its own system first, then in the enclosing ones; its connectors
name entries. A connection into a reference's connector writes the entry (one writer per entry),
a connection out of one reads it (any number of readers). Every reference to one dictionary
shares its entries, at any depth: that is how a signal crosses system boundaries without
system connectors.

:func:`resolve` turns every read into the connection from the entry's writer (followed through
system connectors and other references), so the rest of the reader sees direct connections
only: an archive with a dictionary builds the same :class:`~cosim.system.system.System` as the
archive with the direct connections. The direction of a connection is start to end, as for
every connection of this reader.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.components import ssp_type, variable_unit
from cosim.system.ssp.elements import Element
from cosim.system.ssp.schema import NS, SSD_NAME, SSPError, local_name, parse_xml, q, type_of
from cosim.system.ssp.ssp2 import check, problem_line
from cosim.system.ssp.units import base_unit, unit_text

__all__ = ["SSB_MIME", "REFERENCE_KINDS", "Entry", "Dictionary", "read_dictionaries", "resolve"]

#: ``type`` of a signal dictionary (the default; no other is defined).
SSB_MIME = "application/x-ssp-signal-dictionary"
#: The kinds a signal dictionary reference's connectors may have.
REFERENCE_KINDS = ("input", "output", "inout")

#: A connector: ``(element path, connector name)``.
_End = tuple[tuple[str, ...], str]
#: A connection's source: ``(source, convert, line)``.
_Source = tuple[_End, Optional[str], int]


@dataclass
class Entry:
    """An ``ssb:DictionaryEntry``: one signal.

    Parameters
    ----------
    name : str
        The entry's name (unique in its dictionary).
    type, unit : str or None
        Its type element (SSP 2.0 types read as their SSP 1.0 type) and the unit on it.
    line : int
        Its line in the file that holds it.
    """

    name: str
    type: str | None
    unit: str | None
    line: int


@dataclass
class Dictionary:
    """A signal dictionary declared by a system.

    Parameters
    ----------
    name : str
        Its name in the system.
    system : tuple of str
        The declaring system's path.
    label : str
        ``"signal dictionary 'bus' of system top"``, for the messages.
    file : str
        The file its entries are in (``SystemStructure.ssd`` inline, else the ``.ssb`` entry).
    entries : dict
        Its :class:`Entry` by name, in document order.
    units : dict
        Its ``ssc:Unit`` definitions: :func:`~cosim.system.ssp.units.base_unit` tuples by name.
    """

    name: str
    system: tuple[str, ...]
    label: str
    file: str
    entries: dict[str, Entry] = field(default_factory=dict)
    units: dict[str, tuple] = field(default_factory=dict)


def _content(ssp: SSPArchive, node: Any, where: str) -> tuple[Any, str]:
    """The ``ssb:SignalDictionary`` of a declaration (inline or its ``.ssb``), checked against the
    schema, and the file it is in."""
    src = node.get("source")
    inline = [c for c in node if isinstance(c.tag, str)]
    if src is not None:
        if inline:
            ssp.fail(f"{where}: has a source and inline content; expected one of them")
        arc = ssp.resolve(src, f"{where}: source")
        if arc not in ssp.entries:
            if any(n.rstrip("/") == arc for n in ssp.zf.namelist()):
                ssp.fail(f"{where}: source {src!r} is a directory of the archive; expected an .ssb file")
            ssbs = [n for n in ssp.entries if n.lower().endswith(".ssb")]
            ssp.fail(f"{where}: source {src!r} is not in the archive; its .ssb files are: "
                     f"{', '.join(ssbs) or '(none)'}")
        file = arc
        root = parse_xml(ssp.read(arc), f"{ssp.label}: {arc}")
    else:
        if len(inline) != 1 or inline[0].tag != q("ssb", "SignalDictionary"):
            found = ", ".join(f"<{local_name(c.tag)}>" for c in inline) or "nothing"
            ssp.fail(f"{where}: expected a source or one inline <ssb:SignalDictionary>; found {found}")
        file, root = SSD_NAME, inline[0]
    if root.tag != q("ssb", "SignalDictionary"):
        ssp.fail(f"{file} line {root.sourceline}: root element <{local_name(root.tag)}>; expected "
                 f"<SignalDictionary> of {NS['ssb']}")
    problem = problem_line(check(root, f"{ssp.label}: {file}"))
    if problem:
        raise SSPError(problem)
    return root, file


def read_dictionaries(ssp: SSPArchive, system: Element) -> dict[str, Dictionary]:
    """The signal dictionaries a system declares, read and checked.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (``.ssb`` files are read from it with its bounds).
    system : Element
        A system.

    Returns
    -------
    dict
        Its :class:`Dictionary` by name.

    Raises
    ------
    SSPError
        A name declared twice, a type other than :data:`SSB_MIME`, a source that leaves the
        archive, is missing or is a directory, malformed XML, a schema error, an entry declared
        twice (one line each).
    """
    out: dict[str, Dictionary] = {}
    for node in system.node.findall(f"{q('ssd', 'SignalDictionaries')}/{q('ssd', 'SignalDictionary')}"):
        name = node.get("name")
        where = f"{SSD_NAME} line {node.sourceline}: signal dictionary {name!r} of {system.label}"
        if name in out:
            ssp.fail(f"{where}: declared twice in {system.label}; expected unique names")
        typ = node.get("type", SSB_MIME)
        if typ != SSB_MIME:
            ssp.fail(f"{where}: type {typ!r} is not supported; expected {SSB_MIME}")
        root, file = _content(ssp, node, where)
        d = Dictionary(name, system.path, f"signal dictionary {name!r} of {system.label}", file)
        for e in root.findall(q("ssb", "DictionaryEntry")):
            en = e.get("name")
            if en in d.entries:
                ssp.fail(f"{file} line {e.sourceline}: {d.label}: entry {en!r} declared twice (first on line "
                         f"{d.entries[en].line}); expected unique entry names")
            t, te = type_of(e, "ssc")
            d.entries[en] = Entry(en, t, te.get("unit") if te is not None else None, e.sourceline)
        for u in root.findall(f"{q('ssb', 'Units')}/{q('ssc', 'Unit')}"):
            d.units[u.get("name")] = base_unit(u.find(q("ssc", "BaseUnit")))
        out[name] = d
    return out


def _lookup(ssp: SSPArchive, ref: Element, declared: dict[tuple[str, ...], dict[str, Dictionary]]) -> Dictionary:
    """The dictionary a reference names: in its own system, else the nearest enclosing one."""
    for n in range(len(ref.path) - 1, -1, -1):
        d = declared.get(ref.path[:n], {}).get(ref.reference or "")
        if d is not None:
            return d
    visible = sorted({k for n in range(len(ref.path)) for k in declared.get(ref.path[:n], {})})
    ssp.fail(f"{SSD_NAME} line {ref.line}: {ref.label}: dictionary {ref.reference!r} is not declared in its "
             f"system or an enclosing one; declared there: {', '.join(visible) or '(none)'}")


def _end_name(end: _End) -> str:
    return ".".join(end[0] + (end[1],))


def _check_end(ssp: SSPArchive, by_path: dict[tuple[str, ...], Element], ref_end: _End, other: _End,
               signal: tuple[Dictionary, Entry], line: int, writes: bool) -> None:
    """A connection between a reference's connector and ``other``: kinds, type and unit against the entry."""
    d, entry = signal
    ref = by_path[ref_end[0]]
    rc = ref.connectors[ref_end[1]]
    where = f"{SSD_NAME} line {line}: connection {'into' if writes else 'out of'} connector {ref_end[1]!r} " \
            f"of {ref.label} (entry {entry.name!r} of {d.label})"
    if writes and rc.kind == "output":
        ssp.fail(f"{where}: the connector is an output; expected kind 'input' or 'inout' for a writer")
    if not writes and rc.kind == "input":
        ssp.fail(f"{where}: the connector is an input; expected kind 'output' or 'inout' for a reader")
    owner = by_path[other[0]]
    oc = owner.connectors[other[1]]
    typ, unit = oc.type, oc.unit
    v = owner.variables.get(other[1])
    if v is not None:  # a component's FMU variable: its own type and unit
        typ, unit = ssp_type(v), variable_unit(v) or oc.unit
    if typ is not None and entry.type is not None and typ != entry.type:
        ssp.fail(f"{where}: connector {other[1]!r} of {owner.label} is {typ} but the entry is {entry.type}")
    if unit and entry.unit and unit != entry.unit:
        ssp.fail(f"{where}: connector {other[1]!r} of {owner.label} has unit {unit!r} but the entry has "
                 f"{entry.unit!r} (unit conversions are not supported)")
    if unit and unit == entry.unit and unit in d.units and unit in owner.unit_defs \
            and d.units[unit] != owner.unit_defs[unit]:
        ssp.fail(f"{where}: unit {unit!r} is {unit_text(d.units[unit])} in {d.file} but "
                 f"{unit_text(owner.unit_defs[unit])} in the FMU of {owner.label} (unit conversions are not supported)")


def _key(signal: tuple[Dictionary, Entry]) -> tuple[tuple[str, ...], str, str]:
    d, entry = signal
    return d.system, d.name, entry.name


def _source(ssp: SSPArchive, by_path: dict[tuple[str, ...], Element], incoming: dict[_End, _Source],
            signals: dict[_End, tuple[Dictionary, Entry]], writers: dict[tuple, _Source], src: _End,
            convert: str | None, line: int) -> tuple[_End, str | None]:
    """Where a read entry's value comes from: the writer's source, followed through other
    references and system connectors to a component connector or an undriven system connector."""
    met: list[str] = []
    seen_keys: set[tuple] = set()
    seen_ends: set[_End] = set()
    while True:
        met.append(_end_name(src))
        if src in signals:
            d, entry = signals[src]
            key = _key(signals[src])
            if key in seen_keys:
                ssp.fail(f"{SSD_NAME} line {line}: entry {entry.name!r} of {d.label} is written from its own "
                         f"value (a cycle through signal dictionary references: {' <- '.join(met)}); expected "
                         "a writer outside the cycle")
            seen_keys.add(key)
            if key not in writers:
                ssp.fail(f"{SSD_NAME} line {line}: entry {entry.name!r} of {d.label} is read (connector "
                         f"{_end_name(src)!r}) but has no writer; expected one connection into a connector "
                         f"{entry.name!r} of a reference to {d.name!r}")
            src, c2, _ = writers[key]
        elif by_path[src[0]].is_system and src in incoming and src not in seen_ends:
            seen_ends.add(src)
            src, c2, _ = incoming[src]
        else:
            return src, convert
        convert = convert or c2


def resolve(ssp: SSPArchive, by_path: dict[tuple[str, ...], Element],
            incoming: dict[_End, _Source]) -> dict[_End, _Source]:
    """The connections of a system with its signal dictionaries resolved into direct ones.

    Parameters
    ----------
    ssp : SSPArchive
        The archive.
    by_path : dict
        Every element (systems, components, references) by path; the components' FMUs are loaded
        (their variables give the types and units checked against the entries).
    incoming : dict
        The source of every connector a connection ends at: ``(source, convert, line)``.

    Returns
    -------
    dict
        ``incoming`` without the connections into references, and each connection out of a
        reference's connector starting where the entry's writer starts instead.

    Raises
    ------
    SSPError
        An unknown dictionary, an unknown entry, a connector whose type, unit or kind does not fit
        its entry, an entry with two writers, an entry read but never written, a cycle through
        references, or any problem of :func:`read_dictionaries` (one line each).
    """
    declared = {path: read_dictionaries(ssp, e) for path, e in by_path.items() if e.is_system}
    signals: dict[_End, tuple[Dictionary, Entry]] = {}
    for ref in (e for e in by_path.values() if e.reference is not None):
        d = _lookup(ssp, ref, declared)
        for cname, conn in ref.connectors.items():
            where = f"{SSD_NAME} line {conn.line}: connector {cname!r} of {ref.label}"
            entry = d.entries.get(cname)
            if entry is None:
                shown = ", ".join(list(d.entries)[:30]) + (" ..." if len(d.entries) > 30 else "")
                ssp.fail(f"{where}: {d.label} has no entry {cname!r}; its entries are: {shown or '(none)'}")
            if conn.kind not in REFERENCE_KINDS:
                ssp.fail(f"{where}: kind {conn.kind!r}; expected one of {', '.join(REFERENCE_KINDS)}")
            if conn.type is not None and entry.type is not None and conn.type != entry.type:
                ssp.fail(f"{where}: declared {conn.type} but entry {cname!r} of {d.label} is {entry.type}")
            if conn.unit and entry.unit and conn.unit != entry.unit:
                ssp.fail(f"{where}: unit {conn.unit!r} but entry {cname!r} of {d.label} has unit {entry.unit!r} "
                         "(unit conversions are not supported)")
            signals[(ref.path, cname)] = (d, entry)
    if not signals:
        return incoming
    writers: dict[tuple, _Source] = {}
    for end, (src, convert, line) in incoming.items():
        if end in signals:
            _check_end(ssp, by_path, end, src, signals[end], line, writes=True)
            key = _key(signals[end])
            if key in writers:
                d, entry = signals[end]
                ssp.fail(f"{SSD_NAME} line {line}: entry {entry.name!r} of {d.label} has two writers, "
                         f"{_end_name(writers[key][0])!r} (line {writers[key][2]}) and {_end_name(src)!r}; "
                         "expected one")
            writers[key] = (src, convert, line)
        if src in signals:
            _check_end(ssp, by_path, src, end, signals[src], line, writes=False)
    out: dict[_End, _Source] = {}
    for end, (src, convert, line) in incoming.items():
        if end in signals:
            continue  # a write: it reaches the readers below
        if src in signals:
            src, convert = _source(ssp, by_path, incoming, signals, writers, src, convert, line)
        out[end] = (src, convert, line)
    return out
