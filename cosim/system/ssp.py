"""SSP 1.0 archives: import (``cosim run system.ssp``) and export (``cosim export-ssp``).

An SSP (System Structure and Parameterization, Modelica Association, 1.0) archive is
a zip holding ``SystemStructure.ssd`` (the system: components, connectors,
connections, parameter bindings, units, default experiment), the component FMUs
(usually under ``resources/``) and parameter sets (``.ssv``).

* :func:`read_ssp` reads an archive into the same :class:`~cosim.system.system.System` the
  TOML reader builds, so every check of the system (names, causality, types, units,
  one source per input, start values) is the system's own, at
  :meth:`~cosim.system.system.System.build`. Here are only the SSP-specific ones: the archive
  (no ``..``, absolute or symlink entries; bounded size and compression ratio), the
  SSD and SSV against the SSP 1.0 XML schemas that fmpy ships, and the SSD's
  references (components, connectors, connector kinds and types, parameter names).
  Nested systems are flattened (component ``B.C`` becomes ``B_C``); names that are
  not identifiers (``"Lag 1"``) become identifiers (``Lag_1``). What is not supported
  (signal dictionaries, parameter mappings, connection transformations, unit
  conversions, model-exchange or non-FMU components) is refused with one line naming
  the element.
* :func:`write_ssp` writes a system as an archive: its FMUs (ours built into the
  cache as for ``--master fmu``) under ``resources/``, every parameter value the
  master would set in ``resources/<component>.ssv`` bound on its component (FMI scalar
  names), start and stop time as the ``DefaultExperiment``; what SSP 1.0 cannot say
  (macro step, algorithm, stepping order, recording, per-component step multiples,
  explicit conversions) goes into annotations of type :data:`ANNOTATION_TYPE`, which
  :func:`read_ssp` reads back: export then import gives the same run, bit for bit. The
  base step and the step multiples are also written as the Open Simulation Platform's
  annotations (:data:`OSP_TYPE`), where libcosim reads them; :func:`read_ssp` falls back
  to those when ours are absent.

FMUs taken out of an archive are stored by content hash under
``$COSIM_FMU_CACHE/ssp/`` (written to a temporary name, then renamed: a failure
leaves nothing behind), so nothing is extracted twice and no temporary folder
outlives a run.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import posixpath
import re
import threading
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable
from urllib.parse import unquote, urlsplit

from components.base import split_element

from cosim.errors import ConfigurationError

__all__ = ["SSPError", "read_ssp", "ssd_text", "write_ssp", "validate", "schema_dir", "identifier",
           "archive_path", "format_double", "ANNOTATION_TYPE",
           "COSIM_NS", "OSP_NS", "OSP_TYPE", "OMS_TYPE", "NS", "MAX_ENTRIES", "MAX_TOTAL_BYTES", "MAX_RATIO", "MAX_XML_BYTES"]

#: XML namespaces of SSP 1.0.
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}
#: Namespace and ``Annotation type`` of what this master stores beyond SSP 1.0.
COSIM_NS = "urn:hooptruss-cosim:ssp:1"
ANNOTATION_TYPE = "org.hooptruss-cosim"
#: OMSimulator's annotation type (its FixedStepMaster step size is read on import).
OMS_TYPE = "org.openmodelica"
#: The Open Simulation Platform's annotations (libcosim): base step and per-component step hints.
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_TYPE = "com.opensimulationplatform"

#: Bounds on an archive: entries, total uncompressed bytes, compression ratio of an entry over
#: 1 MiB, size of one SSD or SSV file.
MAX_ENTRIES = 10_000
MAX_TOTAL_BYTES = 2 << 30
MAX_RATIO = 200
MAX_XML_BYTES = 64 << 20
_RATIO_FLOOR = 1 << 20

SSD_NAME = "SystemStructure.ssd"
FMU_MIME = "application/x-fmu-sharedlibrary"
SSV_MIME = "application/x-ssp-parameter-set"
_FIXED_DATE = (1980, 1, 1, 0, 0, 0)  # reproducible archives


class SSPError(ConfigurationError):
    """An SSP archive, its SSD or an SSV is unusable; the message names the file and element."""

    def __init__(self, message: str) -> None:
        super().__init__([message])


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _local(tag: Any) -> str:
    return tag.rpartition("}")[2] if isinstance(tag, str) else str(tag)


# ============================================================================ schemas
def schema_dir() -> Path:
    """Folder of the SSP 1.0 XML schemas (those fmpy ships, ``fmpy/ssp/schema``)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "ssp" / "schema"


_SCHEMAS: dict[str, Any] = {}


def _schema(name: str) -> Any:
    from lxml import etree

    if name not in _SCHEMAS:
        _SCHEMAS[name] = etree.XMLSchema(file=str(schema_dir() / name))
    return _SCHEMAS[name]


_SCHEMA_OF = {"SystemStructureDescription": "SystemStructureDescription.xsd",
              "ParameterSet": "SystemStructureParameterValues.xsd"}


def validate(root: Any, what: str) -> list[str]:
    """Problems of an SSD or SSV element tree against its SSP 1.0 schema (empty: valid).

    Parameters
    ----------
    root : lxml element
        ``ssd:SystemStructureDescription`` or ``ssv:ParameterSet``.
    what : str
        The file, for the messages.
    """
    name = _SCHEMA_OF.get(_local(root.tag))
    if name is None or root.tag not in (_q("ssd", "SystemStructureDescription"), _q("ssv", "ParameterSet")):
        return [f"{what}: root element {root.tag!r} is neither an SSP 1.0 ssd:SystemStructureDescription "
                "nor an ssv:ParameterSet"]
    schema = _schema(name)
    if schema.validate(root):
        return []
    return [f"{what} line {e.line}: {e.message}" for e in schema.error_log]


# ============================================================================ archive
def _check_entries(zf: zipfile.ZipFile, label: str) -> dict[str, zipfile.ZipInfo]:
    infos = zf.infolist()
    if len(infos) > MAX_ENTRIES:
        raise SSPError(f"{label}: {len(infos)} entries, more than the {MAX_ENTRIES} allowed")
    total = 0
    out: dict[str, zipfile.ZipInfo] = {}
    for info in infos:
        name = info.filename
        if name.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", name) or "\\" in name:
            raise SSPError(f"{label}: entry {name!r} has an absolute or backslash path; refused")
        if ".." in name.split("/"):
            raise SSPError(f"{label}: entry {name!r} leaves the archive ('..'); refused")
        mode = (info.external_attr >> 16) & 0o170000
        if mode == 0o120000:
            raise SSPError(f"{label}: entry {name!r} is a symbolic link; refused")
        if info.flag_bits & 0x1:
            raise SSPError(f"{label}: entry {name!r} is encrypted; refused")
        total += info.file_size
        if total > MAX_TOTAL_BYTES:
            raise SSPError(f"{label}: more than {MAX_TOTAL_BYTES} bytes uncompressed; refused")
        if info.file_size > _RATIO_FLOOR and info.file_size > MAX_RATIO * max(info.compress_size, 1):
            raise SSPError(f"{label}: entry {name!r} expands {info.file_size / max(info.compress_size, 1):.0f}x "
                           f"(more than {MAX_RATIO}x); refused")
        if name in out:
            raise SSPError(f"{label}: entry {name!r} appears twice")
        if not name.endswith("/"):
            out[name] = info
    return out


def _stream(zf: zipfile.ZipFile, info: zipfile.ZipInfo, label: str, sink: Any) -> None:
    """Copy one entry into ``sink``, never more bytes than it declares."""
    n = 0
    try:
        with zf.open(info) as f:
            while True:
                chunk = f.read(1 << 20)
                if not chunk:
                    break
                n += len(chunk)
                if n > info.file_size:
                    raise SSPError(f"{label}: entry {info.filename!r} holds more than the {info.file_size} bytes "
                                   "it declares; refused")
                sink(chunk)
    except SSPError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError) as exc:
        raise SSPError(f"{label}: entry {info.filename!r} cannot be read: {exc}") from None
    except Exception as exc:  # zlib.error and friends
        raise SSPError(f"{label}: entry {info.filename!r} cannot be read: {type(exc).__name__}: {exc}") from None


def _read(zf: zipfile.ZipFile, info: zipfile.ZipInfo, label: str) -> bytes:
    """An SSD or SSV entry's bytes (at most :data:`MAX_XML_BYTES`)."""
    if info.file_size > MAX_XML_BYTES:
        raise SSPError(f"{label}: entry {info.filename!r} has {info.file_size} bytes, more than the "
                       f"{MAX_XML_BYTES} allowed for an SSD or SSV file")
    buf = io.BytesIO()
    _stream(zf, info, label, buf.write)
    return buf.getvalue()


def _extract_fmu(zf: zipfile.ZipFile, info: zipfile.ZipInfo, label: str,
                 check: Callable[[Path], Any]) -> tuple[Path, Any]:
    """The FMU entry as a file in the content-addressed SSP cache, and what ``check`` (run on
    the extracted file before it takes its place) returns. Written to a temporary name, then
    renamed: nothing is left behind on failure, nor when ``check`` refuses the FMU."""
    from cosim.slaves.cache import cache_dir

    folder = cache_dir() / "ssp"
    base = re.sub(r"[^\w.+-]", "_", posixpath.basename(info.filename)) or "component.fmu"
    tmp = folder / f".{base}.{os.getpid()}.{threading.get_ident()}.part"
    sha = hashlib.sha256()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            def sink(chunk: bytes) -> None:
                sha.update(chunk)
                f.write(chunk)
            _stream(zf, info, label, sink)
        result = check(tmp)
        final = folder / sha.hexdigest()[:16] / base
        final.parent.mkdir(exist_ok=True)
        if not final.exists() or hashlib.sha256(final.read_bytes()).hexdigest() != sha.hexdigest():
            os.replace(tmp, final)  # new, or a damaged copy replaced
        return final, result
    except OSError as exc:
        raise SSPError(f"{label}: cannot extract {info.filename!r} into {folder}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def _parse_xml(data: bytes, what: str) -> Any:
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                             remove_comments=True, remove_pis=True)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise SSPError(f"{what}: not well-formed XML: {exc}") from None
    if root.getroottree().docinfo.doctype:
        raise SSPError(f"{what}: has a DOCTYPE declaration; SSP files have none (entities refused)")
    return root


def _open(path: Path) -> tuple[zipfile.ZipFile, dict[str, zipfile.ZipInfo]]:
    label = path.name
    if not path.exists():
        raise SSPError(f"SSP file not found: {path}")
    if path.is_dir():
        raise SSPError(f"{path} is a directory; expected an .ssp archive")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise SSPError(f"{label}: not an SSP archive (not a zip file: {exc})") from None
    try:
        entries = _check_entries(zf, label)
        if SSD_NAME not in entries:
            raise SSPError(f"{label}: no {SSD_NAME} at the top of the archive")
    except BaseException:
        zf.close()
        raise
    return zf, entries


def ssd_text(path: str | Path) -> str:
    """The text of an archive's ``SystemStructure.ssd`` (checked as :func:`read_ssp` does)."""
    path = Path(path)
    zf, entries = _open(path)
    with zf:
        return _read(zf, entries[SSD_NAME], path.name).decode("utf-8", errors="replace")


# ============================================================================ import
@dataclass
class _Connector:
    name: str
    kind: str
    type: str | None
    unit: str | None
    line: int


@dataclass
class _Element:
    """A component or a system of the SSD, at ``path`` (names from the top system down)."""

    path: tuple[str, ...]
    is_system: bool
    line: int
    node: Any
    connectors: dict[str, _Connector] = field(default_factory=dict)
    children: dict[str, "_Element"] = field(default_factory=dict)
    flat: str = ""
    fmu: Path | None = None
    source: str = ""  # the FMU's name in the archive
    variables: dict[str, Any] = field(default_factory=dict)
    enum_items: dict[str, dict[str, int]] = field(default_factory=dict)
    annotation: Any = None

    @property
    def label(self) -> str:
        name = ".".join(self.path) or self.node.get("name")
        return ("system " if self.is_system else "component ") + name


_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


def _type_of(node: Any, prefix: str) -> tuple[str | None, Any]:
    for t in _TYPES:
        e = node.find(_q(prefix, t))
        if e is not None:
            return t, e
    return None, None


def _annotation(node: Any) -> Any:
    """Our annotation's content element under ``node`` (an element with Annotations), or None."""
    for a in node.findall(f"{_q('ssc', 'Annotations')}/{_q('ssc', 'Annotation')}") + \
            node.findall(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}"):
        if a.get("type") == ANNOTATION_TYPE:
            for child in a:
                if child.tag.startswith(f"{{{COSIM_NS}}}"):
                    return child
    return None


_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _base_unit(b: Any) -> tuple:
    """Exponents, factor and offset of an ``ssc:BaseUnit`` element or an fmpy ``BaseUnit``."""
    if b is None:
        return (0,) * len(_BASE) + (1.0, 0.0)
    get = b.get if hasattr(b, "get") else (lambda k, d=None: getattr(b, k, d))
    return tuple(int(get(k, 0) or 0) for k in _BASE) + (float(get("factor", 1.0) or 1.0),
                                                         float(get("offset", 0.0) or 0.0))


def _unit_text(u: tuple) -> str:
    dims = " ".join(f"{k}^{e}" for k, e in zip(_BASE, u) if e) or "1"
    return dims + (f" x {u[-2]:g}" if u[-2] != 1.0 else "") + (f" + {u[-1]:g}" if u[-1] != 0.0 else "")


def identifier(name: str) -> str:
    """``name`` as a component name of a :class:`~cosim.system.system.System` (a Python identifier):
    characters that cannot be in one become ``_``, and ``_`` goes first where needed
    (``"Lag 1"`` -> ``"Lag_1"``, ``"2nd"`` -> ``"_2nd"``); identifiers stay as they are."""
    s = "".join(c if ("a" + c).isidentifier() else "_" for c in name)
    return s if s.isidentifier() else f"_{s}"


def archive_path(uri: str) -> str:
    """The archive entry a relative URI of an SSD names (RFC 3986 reference, percent-escapes
    decoded, normalised), or ``ValueError`` saying why it names none."""
    if not uri:
        raise ValueError("empty URI")
    parts = urlsplit(uri)
    if parts.scheme or parts.netloc:
        raise ValueError(f"{uri!r} is not a relative reference inside the archive; refused")
    if parts.fragment or parts.query:
        raise ValueError(f"{uri!r}: fragments (#...) and queries are not supported")
    rel = unquote(parts.path)
    norm = posixpath.normpath(rel) if rel else "."
    if "\\" in rel or "\x00" in rel:
        raise ValueError(f"{uri!r}: backslashes and NUL are not allowed in a URI path")
    if rel.startswith("/") or norm == "." or norm == ".." or norm.startswith("../"):
        raise ValueError(f"{uri!r} leaves the archive; refused")
    return norm


class _Reader:
    """Reads one archive into a :class:`System`."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.label = path.name
        self.extracted: dict[str, tuple[Path, Any]] = {}
        self.units: dict[str, tuple[int, tuple]] = {}

    def fail(self, msg: str) -> None:
        raise SSPError(f"{self.label}: {msg}")

    def run(self) -> Any:
        zf, self.entries = _open(self.path)
        with zf:
            self.zf = zf
            data = _read(zf, self.entries[SSD_NAME], self.label)
            root = _parse_xml(data, f"{self.label}: {SSD_NAME}")
            version = root.get("version")
            if version is not None and not re.fullmatch(r"1[.][0-9]+(-.*)?", version):
                self.fail(f"{SSD_NAME}: version {version!r}; this master reads SSP 1.0 (version 1.x)")
            problems = validate(root, f"{self.label}: {SSD_NAME}")
            if problems:
                more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
                raise SSPError(problems[0] + more + " [SSP 1.0 schema]")
            return self.system_of(root)

    # -------------------------------------------------------------- structure
    def _unsupported(self, node: Any, what: str) -> None:
        self.fail(f"{SSD_NAME} line {node.sourceline}: <{_local(node.tag)}> is not supported ({what})")

    def element(self, node: Any, path: tuple[str, ...], is_system: bool) -> _Element:
        el = _Element(path, is_system, node.sourceline, node)
        for c in node.findall(f"{_q('ssd', 'Connectors')}/{_q('ssd', 'Connector')}"):
            t, te = _type_of(c, "ssc")
            name = c.get("name")
            if name in el.connectors:
                self.fail(f"{SSD_NAME} line {c.sourceline}: {el.label} declares connector {name!r} twice")
            el.connectors[name] = _Connector(name, c.get("kind"), t, te.get("unit") if te is not None else None,
                                             c.sourceline)
        if not is_system:
            return el
        if node.find(_q("ssd", "SignalDictionaries")) is not None:
            self._unsupported(node.find(_q("ssd", "SignalDictionaries")), "signal dictionaries")
        elements = node.find(_q("ssd", "Elements"))
        for child in (elements if elements is not None else []):
            kind = _local(child.tag)
            name = child.get("name")
            if kind == "SignalDictionaryReference":
                self._unsupported(child, "signal dictionaries")
            if name in el.children:
                self.fail(f"{SSD_NAME} line {child.sourceline}: {el.label} has two elements named {name!r}")
            el.children[name] = self.element(child, path + (name,), kind == "System")
        return el

    def components(self, el: _Element) -> Iterable[_Element]:
        for c in el.children.values():
            if c.is_system:
                yield from self.components(c)
            else:
                yield c

    def load_component(self, el: _Element) -> None:
        """Extract the FMU, read its variables, check the connectors against them."""
        from fmpy import read_model_description

        node = el.node
        where = f"{SSD_NAME} line {el.line}: {el.label}"
        typ = node.get("type", FMU_MIME)
        if typ != FMU_MIME:
            self.fail(f"{where}: type {typ!r} is not supported; only FMUs ({FMU_MIME})")
        if node.get("implementation", "any") == "ModelExchange":
            self.fail(f"{where}: implementation 'ModelExchange' is not supported; this master runs co-simulation FMUs")
        src = node.get("source")
        arc = self.resolve_uri(src, f"{where}: source")
        if arc not in self.entries:
            fmus = [n for n in self.entries if n.lower().endswith(".fmu")]
            self.fail(f"{where}: source {src!r} is not in the archive; its FMUs are: {', '.join(fmus) or '(none)'}")

        def check(path: Path) -> Any:
            self.check_fmu(path, arc, where)
            try:
                return read_model_description(str(path), validate=False)
            except Exception as exc:
                self.fail(f"{where}: {arc} is not a readable FMU: {exc}")

        if arc not in self.extracted:  # several components may share one FMU
            self.extracted[arc] = _extract_fmu(self.zf, self.entries[arc], self.label, check)
        el.fmu, md = self.extracted[arc]
        el.source = arc
        el.variables = {v.name: v for v in md.modelVariables}
        for u in md.unitDefinitions or []:
            if u.name in self.units:
                line, ours = self.units[u.name]
                theirs = _base_unit(u.baseUnit)
                if ours != theirs:
                    self.fail(f"{SSD_NAME} line {line}: unit {u.name!r} is {_unit_text(ours)} here but "
                              f"{_unit_text(theirs)} in {posixpath.basename(arc)} of {el.label} "
                              "(unit conversions are not supported)")
        for t in md.typeDefinitions or []:
            if getattr(t, "items", None):
                el.enum_items[t.name] = {it.name: int(it.value) for it in t.items}
        kinds = {"input": ("input",), "output": ("output",), "parameter": ("parameter", "input"),
                 "calculatedParameter": ("calculatedParameter",)}
        for c in el.connectors.values():
            cw = f"{SSD_NAME} line {c.line}: connector {c.name!r} of {el.label}"
            v = el.variables.get(c.name)
            if v is None:
                near = [n for n, x in el.variables.items() if x.causality in ("input", "output", "parameter")]
                shown = ", ".join(near[:30]) + (" ..." if len(near) > 30 else "")
                self.fail(f"{cw}: {posixpath.basename(arc)} has no variable {c.name!r}; its variables are: {shown}")
            if c.kind == "inout":
                self.fail(f"{cw}: kind 'inout' is not supported")
            if v.causality not in kinds.get(c.kind, ()):
                self.fail(f"{cw}: kind {c.kind!r} but the FMU variable is {v.causality!r}")
            if c.type is not None and c.type != v.type:
                self.fail(f"{cw}: declared {c.type} but the FMU variable is {v.type}")
            unit = v.unit or (getattr(v.declaredType, "unit", None) if v.declaredType is not None else None)
            if c.unit and unit and c.unit != unit:
                self.fail(f"{cw}: unit {c.unit!r} but the FMU variable's unit is {unit!r} "
                          "(unit conversions are not supported)")
        el.annotation = _annotation(node)

    def check_fmu(self, fmu: Path, arc: str, where: str) -> None:
        """The FMU inside is a zip like the archive: the same entry checks, and its model
        description parsed without DTDs before fmpy reads it."""
        try:
            inner = zipfile.ZipFile(fmu)
        except (zipfile.BadZipFile, OSError) as exc:
            self.fail(f"{where}: {arc} is not a readable FMU: {exc}")
        with inner:
            entries = _check_entries(inner, f"{self.label}: {arc}")
            if "modelDescription.xml" not in entries:
                self.fail(f"{where}: {arc} is not a readable FMU: no modelDescription.xml")
            _parse_xml(_read(inner, entries["modelDescription.xml"], f"{self.label}: {arc}"),
                       f"{self.label}: {arc}: modelDescription.xml")

    def resolve_uri(self, uri: str | None, where: str) -> str:
        try:
            return archive_path(uri or "")
        except ValueError as exc:
            self.fail(f"{where}: {exc}")
            raise  # pragma: no cover

    # -------------------------------------------------------------- parameters
    def parameter_sets(self, el: _Element) -> list[tuple[str, list[tuple[str, str, Any, str | None, int]], str]]:
        """``(prefix, [(name, type, text value, unit, line)], file label)`` per binding of ``el``, in order."""
        out = []
        where = f"{SSD_NAME} line {el.line}: {el.label}"
        for b in el.node.findall(f"{_q('ssd', 'ParameterBindings')}/{_q('ssd', 'ParameterBinding')}"):
            if b.find(_q("ssd", "ParameterMapping")) is not None:
                self._unsupported(b.find(_q("ssd", "ParameterMapping")), "parameter mappings")
            if b.get("type", SSV_MIME) != SSV_MIME:
                self.fail(f"{where}: ParameterBinding type {b.get('type')!r} is not supported; only {SSV_MIME}")
            if b.get("sourceBase", "SSD") != "SSD":
                self.fail(f"{where}: ParameterBinding sourceBase={b.get('sourceBase')!r} is not supported")
            src = b.get("source")
            if src is not None:
                arc = self.resolve_uri(src, f"{where}: ParameterBinding source")
                if arc not in self.entries:
                    self.fail(f"{where}: ParameterBinding source {src!r} is not in the archive")
                what = arc
                pset = _parse_xml(_read(self.zf, self.entries[arc], self.label), f"{self.label}: {arc}")
            else:
                what = f"{SSD_NAME} (inline ParameterValues)"
                pv = b.find(_q("ssd", "ParameterValues"))
                sets = [] if pv is None else list(pv)
                if len(sets) != 1:
                    self.fail(f"{where}: a ParameterBinding without source needs one inline ssv:ParameterSet")
                pset = sets[0]
            problems = validate(pset, what)
            if problems:
                more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
                self.fail(problems[0] + more + " [SSP 1.0 schema]")
            params = []
            for p in pset.findall(f"{_q('ssv', 'Parameters')}/{_q('ssv', 'Parameter')}"):
                t, te = _type_of(p, "ssv")
                params.append((p.get("name"), t, te.get("value"), te.get("unit"), p.sourceline))
            out.append((b.get("prefix", ""), params, what))
        return out

    def value(self, el: _Element, var: str, typ: str, text: str, unit: str | None, where: str) -> Any:
        v = el.variables[var]
        ok = typ == v.type or {typ, v.type} <= {"Integer", "Enumeration"}
        if not ok:
            self.fail(f"{where}: {typ} value for {el.label} variable {var!r}, which is {v.type}")
        vunit = v.unit or (getattr(v.declaredType, "unit", None) if v.declaredType is not None else None)
        if unit and vunit and unit != vunit:
            self.fail(f"{where}: value in {unit!r} for {var!r} in {vunit!r} (unit conversions are not supported)")
        try:
            if typ == "Real":
                return float(text)
            if typ == "Integer":
                return int(text)
            if typ == "Boolean":
                if text.strip() not in ("true", "false", "1", "0"):
                    raise ValueError(text)
                return text.strip() in ("true", "1")
            if typ == "Enumeration":
                items = el.enum_items.get(getattr(v.declaredType, "name", ""), {})
                if text in items:
                    return items[text]
                self.fail(f"{where}: {text!r} is not an item of {var!r}'s enumeration; items are: "
                          f"{', '.join(items) or '(none)'}")
            if typ == "String":
                return text
        except ValueError:
            self.fail(f"{where}: cannot parse {text!r} as {typ} for {var!r}")
        self.fail(f"{where}: {typ} parameters are not supported")

    # -------------------------------------------------------------- the system
    def system_of(self, root: Any) -> Any:
        from cosim.system.system import System

        top_node = root.find(_q("ssd", "System"))
        top = self.element(top_node, (), True)
        comps = list(self.components(top))
        if not comps:
            self.fail(f"{SSD_NAME}: the system has no components")
        flat: dict[str, _Element] = {}
        for c in comps:
            c.flat = "_".join(identifier(p) for p in c.path)
            if c.flat in flat:
                self.fail(f"{SSD_NAME}: components {'.'.join(flat[c.flat].path)!r} and {'.'.join(c.path)!r} "
                          f"both become {c.flat!r}; rename one")
            flat[c.flat] = c
        self.units = {u.get("name"): (u.sourceline, _base_unit(u.find(_q("ssc", "BaseUnit"))))
                      for u in root.findall(f"{_q('ssd', 'Units')}/{_q('ssc', 'Unit')}")}
        for c in comps:
            self.load_component(c)

        settings = _annotation(top_node)
        if settings is None:
            settings = _annotation(root)
        kw: dict[str, Any] = {}
        de = root.find(_q("ssd", "DefaultExperiment"))
        if de is not None:
            for a, k in (("startTime", "start_time"), ("stopTime", "stop_time")):
                if de.get(a) is not None:
                    kw[k] = float(de.get(a))
        if settings is not None:
            kw.update(self.settings(settings))
        if "macro_step" not in kw:  # an SSP written for libcosim / OSP tools
            fs = root.find(f"{_q('ssd', 'DefaultExperiment')}/{_q('ssd', 'Annotations')}/"
                           f"{_q('ssc', 'Annotation')}[@type='{OSP_TYPE}']/{{{OSP_NS}}}Algorithm/"
                           f"{{{OSP_NS}}}FixedStepAlgorithm")
            if fs is not None:
                try:
                    kw["macro_step"] = float(fs.get("baseStepSize"))
                except (TypeError, ValueError):
                    self.fail(f"{SSD_NAME} line {fs.sourceline}: osp:FixedStepAlgorithm baseStepSize "
                              f"{fs.get('baseStepSize')!r} is not a number")
        if "macro_step" not in kw:  # an SSP written by OMSimulator
            kw.update(self.oms_step(top_node))
        name = re.sub(r"[^\w.-]", "_", root.get("name") or "system")
        system = System(name=name, **kw)
        system.base_dir = self.path.parent.resolve()

        # parameter values: deeper bindings first, so higher levels take precedence (SSP 1.0, ParameterBinding)
        values: dict[tuple[str, str], Any] = {}
        sysvals: dict[tuple[tuple[str, ...], str], Any] = {}
        levels: list[_Element] = []

        def walk(e: _Element) -> None:
            levels.append(e)
            for ch in e.children.values():
                walk(ch)
        walk(top)
        for e in sorted(levels, key=lambda e: -len(e.path)):
            for prefix, params, what in self.parameter_sets(e):
                for pname, typ, text, unit, line in params:
                    where = f"{what} line {line}: parameter {prefix + pname!r}"
                    target = self.target(e, prefix + pname, where)
                    if isinstance(target[0], _Element):
                        comp, var = target
                        values[(comp.flat, var)] = self.value(comp, var, typ, text, unit, where)
                    else:
                        sysvals[target] = (typ, text, unit, where)

        specs = {}
        for c in comps:
            a = c.annotation
            step_multiple = 1
            if a is not None and a.get("stepMultiple") is not None:
                try:
                    step_multiple = int(a.get("stepMultiple"))
                except ValueError:
                    self.fail(f"{SSD_NAME} line {a.sourceline}: stepMultiple {a.get('stepMultiple')!r} "
                              "is not an integer")
            hint = c.node.find(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}[@type='{OSP_TYPE}']/"
                               f"{{{OSP_NS}}}StepSizeHint")
            if (a is None or a.get("stepMultiple") is None) and hint is not None:
                try:
                    ratio = float(hint.get("value")) / system.macro_step
                except (TypeError, ValueError, ZeroDivisionError):
                    ratio = float("nan")
                if not (ratio >= 1 and abs(ratio - round(ratio)) <= 1e-9 * ratio):
                    self.fail(f"{SSD_NAME} line {hint.sourceline}: osp:StepSizeHint {hint.get('value')!r} of "
                              f"{c.label} is not a whole multiple of the macro step {system.macro_step!r} s")
                step_multiple = int(round(ratio))
            specs[c.flat] = step_multiple
        # connections (flattened through system connectors), then parameter propagation
        links, fed = self.connections(top, flat, sysvals)
        for (cflat, var), (typ, text, unit, where) in fed.items():
            values[(cflat, var)] = self.value(flat[cflat], var, typ, text, unit, where)
        for c in comps:
            params = {var: v for (cf, var), v in values.items() if cf == c.flat}
            system.add(c.flat, fmu=c.fmu, parameters=params, step_multiple=specs[c.flat])
        for src, dst, convert in _merge_vectors(links, flat):
            system.connect(src, dst, convert)
        return system

    def oms_step(self, top_node: Any) -> dict[str, Any]:
        """The macro step of OMSimulator's ``org.openmodelica`` annotation (``FixedStepMaster
        stepSize``, on the top system or on the nested one that holds the FMUs), if any."""
        steps: dict[float, int] = {}
        for a in top_node.iter(_q("ssc", "Annotation")):
            if a.get("type") != OMS_TYPE:
                continue
            for e in a.iter():
                if isinstance(e.tag, str) and _local(e.tag) == "FixedStepMaster" and e.get("stepSize"):
                    try:
                        steps.setdefault(float(e.get("stepSize")), e.sourceline)
                    except ValueError:
                        self.fail(f"{SSD_NAME} line {e.sourceline}: FixedStepMaster stepSize "
                                  f"{e.get('stepSize')!r} is not a number")
        if len(steps) > 1:
            self.fail(f"{SSD_NAME} line {max(steps.values())}: {OMS_TYPE} annotations give different step "
                      f"sizes {sorted(steps)} to nested systems; one macro step is supported")
        return {"macro_step": next(iter(steps))} if steps else {}

    def settings(self, a: Any) -> dict[str, Any]:
        kw: dict[str, Any] = {}
        where = f"{SSD_NAME} line {a.sourceline}: annotation {ANNOTATION_TYPE}"
        try:
            if a.get("macroStep") is not None:
                kw["macro_step"] = float(a.get("macroStep"))
            if a.get("recordEvery") is not None:
                kw["record_every"] = int(a.get("recordEvery"))
        except ValueError as exc:
            self.fail(f"{where}: {exc}")
        if a.get("algorithm"):
            kw["algorithm"] = a.get("algorithm")
        order = a.findall(f"{{{COSIM_NS}}}Order")
        if order:
            kw["order"] = [o.get("component") for o in order]
        rec = a.get("record")
        if rec in ("outputs", "connected"):
            kw["record"] = rec
        elif rec == "list":
            kw["record"] = [r.get("name") for r in a.findall(f"{{{COSIM_NS}}}Record")]
        return kw

    def target(self, e: _Element, name: str, where: str) -> tuple[Any, str]:
        """What a parameter name of a binding on ``e`` means: ``(component, variable)`` or
        ``(system path, connector)``."""
        if not e.is_system:
            if name not in e.variables:
                self.fail(f"{where}: {e.label} ({posixpath.basename(e.source)}) has no variable {name!r}")
            return e, name
        # hierarchical name: the longest child name followed by a dot
        for child in sorted(e.children, key=len, reverse=True):
            if name.startswith(child + "."):
                return self.target(e.children[child], name[len(child) + 1:], where)
        if name in e.connectors and e.connectors[name].kind in ("parameter", "input"):
            return e.path, name
        self.fail(f"{where}: no element of {e.label} named like it (elements are: "
                  f"{', '.join(e.children) or '(none)'}; parameter/input connectors: "
                  f"{', '.join(n for n, c in e.connectors.items() if c.kind in ('parameter', 'input')) or '(none)'})")
        raise AssertionError  # pragma: no cover

    def connections(self, top: _Element, flat: dict[str, _Element], sysvals: dict) -> tuple[list, dict]:
        """Component-to-component links through any system connectors, and the values system
        parameter/input connectors give to the component connectors they drive."""
        incoming: dict[tuple[tuple[str, ...], str], tuple[tuple[tuple[str, ...], str], str | None, int]] = {}
        by_path: dict[tuple[str, ...], _Element] = {}

        def walk(e: _Element) -> None:
            by_path[e.path] = e
            for ch in e.children.values():
                walk(ch)
        walk(top)

        for sysel in [e for e in by_path.values() if e.is_system]:
            conns = sysel.node.find(_q("ssd", "Connections"))
            for c in (conns if conns is not None else []):
                where = f"{SSD_NAME} line {c.sourceline}: connection in {sysel.label}"
                for t in ("LinearTransformation", "BooleanMappingTransformation",
                          "IntegerMappingTransformation", "EnumerationMappingTransformation"):
                    if c.find(_q("ssc", t)) is not None or c.find(_q("ssd", t)) is not None:
                        self.fail(f"{where}: <{t}> is not supported (connection transformations)")
                ends = []
                for side in ("start", "end"):
                    en, cn = c.get(f"{side}Element"), c.get(f"{side}Connector")
                    # no element, or an empty one (OMSimulator writes endElement=""): the system itself
                    target = sysel if not en else sysel.children.get(en)
                    if target is None:
                        self.fail(f"{where}: {side}Element {en!r} is not an element of {sysel.label}; elements are: "
                                  f"{', '.join(sysel.children) or '(none)'}")
                    if cn not in target.connectors:
                        self.fail(f"{where}: {target.label} has no connector {cn!r}; its connectors are: "
                                  f"{', '.join(target.connectors) or '(none)'}")
                    ends.append((target.path, cn))
                a = _annotation(c)
                convert = a.get("convert") if a is not None else None
                if ends[1] in incoming:
                    self.fail(f"{where}: connector {'.'.join(ends[1][0] + (ends[1][1],))!r} has two sources")
                incoming[ends[1]] = (ends[0], convert, c.sourceline)

        links = []
        fed: dict[tuple[str, str], Any] = {}
        for comp in flat.values():
            for cname, conn in comp.connectors.items():
                key = (comp.path, cname)
                if key not in incoming:
                    continue
                src, convert, line = incoming[key]
                seen = {key}
                # follow system connectors back to a component connector or an undriven system connector
                while by_path[src[0]].is_system and src in incoming:
                    if src in seen:
                        self.fail(f"{SSD_NAME} line {line}: connections loop through system connectors")
                    seen.add(src)
                    src, c2, line = incoming[src]
                    convert = convert or c2
                owner = by_path[src[0]]
                if owner.is_system:
                    if src in sysvals:
                        fed[(comp.flat, cname)] = sysvals[src]
                    continue
                sconn = owner.connectors[src[1]]
                if sconn.kind not in ("output", "calculatedParameter") or conn.kind not in ("input",):
                    self.fail(f"{SSD_NAME} line {line}: connection from {owner.label} connector {src[1]!r} "
                              f"({sconn.kind}) to {comp.label} connector {cname!r} ({conn.kind}); "
                              "connections go from an output to an input")
                links.append(((owner.flat, src[1]), (comp.flat, cname), convert))
        return links, fed


def _merge_vectors(links: list, flat: dict[str, _Element]) -> list[tuple[str, str, str | None]]:
    """Scalar connections ``a.p[1..n] -> b.q[1..n]`` covering whole vector variables in order become
    one port connection (same values moved, fewer links); the rest stay scalar."""
    def size(el: _Element, base: str) -> int:
        return sum(1 for n in el.variables if split_element(n)[0] == base and split_element(n)[1] is not None)

    groups: dict[tuple, list] = {}
    order: list = []
    for (sc, sv), (dc, dv), conv in links:
        (sb, si), (db, di) = split_element(sv), split_element(dv)
        key = (sc, sb, dc, db, conv) if si is not None and si == di else ((sc, sv), (dc, dv), conv)
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append(((sc, sv), (dc, dv), conv))
    out = []
    for key in order:
        items = groups[key]
        if len(key) == 5:
            sc, sb, dc, db, conv = key
            idx = [split_element(s[1])[1] for s, _, _ in items]
            n = size(flat[sc], sb)
            if idx == list(range(1, n + 1)) and size(flat[dc], db) == n:
                out.append((f"{sc}.{sb}", f"{dc}.{db}", conv))
                continue
        out.extend((f"{s[0]}.{s[1]}", f"{d[0]}.{d[1]}", conv) for s, d, conv in items)
    return out


def read_ssp(path: str | Path) -> Any:
    """Read an SSP 1.0 archive into a :class:`~cosim.system.system.System` (checked at ``build``).

    Parameters
    ----------
    path : path
        The ``.ssp`` file.

    Returns
    -------
    System
        Its members are the archive's FMUs (extracted into the content-addressed
        cache), with the parameter values of the bindings; connections between
        component connectors (through system connectors, flattened); times from the
        ``DefaultExperiment`` and our annotations.

    Raises
    ------
    SSPError
        One line naming the file and element.
    """
    return _Reader(Path(path)).run()


# ============================================================================ export
def format_double(x: float) -> str:
    """``x`` as an ``xs:double`` that reads back as the same float, bit for bit (``repr``;
    ``INF``, ``-INF``, ``NaN`` as XML Schema spells them)."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(float(x))


def _param_scalars(slave: Any, key: str, val: Any) -> list[tuple[str, Any]]:
    """``(scalar, value)`` pairs of one parameter entry, as :meth:`FMUSlave.set_parameters` sets them."""
    if key in slave.variables and key not in slave.ports or key in slave.ports and not slave.ports[key].size:
        return [(key, val)]
    if key in slave.ports:
        names = list(slave.ports[key].scalars)
        vals = list(val) if isinstance(val, (list, tuple)) else [val] * len(names)
        if len(vals) != len(names):
            raise SSPError(f"{slave.name}: parameter {key} = {val!r}: expected {len(names)} values")
        return list(zip(names, vals))
    return [(key, val)]


def _exportable(comp: str, scalar: str, typ: str, x: Any) -> Any:
    """A parameter value as its SSV type holds it, or a one-line error."""
    import numpy as np

    if isinstance(x, np.generic):
        x = x.item()
    ok = {"Real": isinstance(x, (int, float)) and not isinstance(x, bool),
          "Integer": isinstance(x, int) and not isinstance(x, bool) or isinstance(x, float) and x.is_integer(),
          "Enumeration": isinstance(x, int) and not isinstance(x, bool),
          "Boolean": isinstance(x, bool) or x in (0, 1),
          "String": isinstance(x, str)}.get(typ, False)
    if not ok:
        raise SSPError(f"{comp}: parameter {scalar} = {x!r}: expected {'an' if typ[0] in 'IE' else 'a'} {typ}")
    return x


def write_ssp(system: Any, out: str | Path, fmu_dir: str | Path | None = None) -> dict[str, int]:
    """Write ``system`` as an SSP 1.0 archive.

    Parameters
    ----------
    system : System
        Every member must run as an FMU (a registered model with an FMU, or an FMU file).
    out : path
        The ``.ssp`` file to write (replaced atomically).
    fmu_dir : path, optional
        Prebuilt FMUs, as for ``cosim run --fmu-dir``.

    Returns
    -------
    dict
        Counts: ``components``, ``fmus``, ``connections``, ``parameters``.
    """
    from lxml import etree

    from cosim.slaves.fmi2 import FMUSlave

    out = Path(out)
    ex = system.build(master="fmu", fmu_dir=fmu_dir)  # every check of the system, FMUs built
    try:
        # any slave of an FMU file (FMUSlave, or another kind with a path and variables)
        inproc = [n for n, m in ex.members.items()
                  if not (isinstance(m.slave, FMUSlave) or getattr(m.slave, "path", None) is not None
                          and Path(m.slave.path).is_file() and hasattr(m.slave, "variables"))]
        if inproc:
            raise SSPError(f"{system.name}: component(s) {inproc} run in process only (no FMU); "
                           "an SSP archive holds FMUs")
        if not isinstance(system.algorithm, str):
            raise SSPError(f"{system.name}: algorithm {system.algorithm!r} is an object; SSP export stores "
                           "a registered algorithm name")
        return _write(system, ex, out, etree)
    finally:
        for m in ex.members.values():
            m.slave.terminate()


def _units(parent: Any, used: set[str], defs: dict[str, Any], S: Any) -> None:
    """``ssc:Unit`` elements for the used units the FMUs define (``parent``: a Units element,
    removed again when none)."""
    for u in sorted(x for x in used if x in defs):
        un = S(parent, _q("ssc", "Unit"), name=u)
        bu = S(un, _q("ssc", "BaseUnit"))
        b = defs[u].baseUnit
        for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
            val = getattr(b, k, 0) if b is not None else 0
            if val:
                bu.set(k, str(int(val)))
        if b is not None and getattr(b, "factor", 1.0) not in (None, 1.0):
            bu.set("factor", format_double(float(b.factor)))
        if b is not None and getattr(b, "offset", 0.0) not in (None, 0.0):
            bu.set("offset", format_double(float(b.offset)))
    if not len(parent):
        parent.getparent().remove(parent)


def _write(system: Any, ex: Any, out: Path, etree: Any) -> dict[str, int]:
    from fmpy import read_model_description

    E = etree.Element
    S = etree.SubElement
    # every namespace declared on the root: libcosim's parser (Boost property tree) sees an
    # xmlns attribute on osp:Algorithm as one more child and stops there
    nsmap = {"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": OSP_NS, "cosim": COSIM_NS}
    root = E(_q("ssd", "SystemStructureDescription"), nsmap=nsmap)
    root.set("version", "1.0")
    root.set("name", system.name)
    root.set("generationTool", "hooptruss-cosim")
    top = S(root, _q("ssd", "System"), name=system.name)

    # FMU files: one archive entry per distinct content
    files: dict[str, str] = {}  # sha -> arcname
    sources: dict[str, str] = {}
    paths: dict[str, Path] = {}
    unit_defs: dict[str, Any] = {}
    for name, m in ex.members.items():
        p = Path(m.slave.path)
        sha = hashlib.sha256(p.read_bytes()).hexdigest()
        if sha not in files:
            stem = re.sub(r"[^\w.+-]", "_", m.slave.model_name or p.stem)
            arc, i = f"resources/{stem}.fmu", 2
            while arc in files.values():
                arc, i = f"resources/{stem}_{i}.fmu", i + 1
            files[sha] = arc
            paths[arc] = p
            for u in read_model_description(str(p), validate=False).unitDefinitions or []:
                unit_defs.setdefault(u.name, u)
        sources[name] = files[sha]

    # parameters: every value set on the FMUs, as scalars, one SSV per component bound on it
    # (bare variable names: what libcosim, which reads component bindings only, expects too)
    ssvs: dict[str, Any] = {}  # component -> ParameterSet
    n_params = 0
    for name, m in ex.members.items():
        s = m.slave
        pset = E(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]})
        pset.set("version", "1.0")
        pset.set("name", name)
        plist = S(pset, _q("ssv", "Parameters"))
        ssv_units: set[str] = set()
        for key, val in m.parameters.items():
            for scalar, x in _param_scalars(s, key, val):
                v = s.variables[scalar]
                p = S(plist, _q("ssv", "Parameter"), name=scalar)
                x = _exportable(name, scalar, v.type, x)
                if v.type == "Real":
                    e = S(p, _q("ssv", "Real"), value=format_double(x))
                    if v.unit:
                        e.set("unit", v.unit)
                        ssv_units.add(v.unit)
                elif v.type in ("Integer", "Enumeration"):
                    if not -2**31 <= int(x) < 2**31:
                        raise SSPError(f"{name}: parameter {scalar} = {x!r} does not fit an SSP Integer (xs:int)")
                    S(p, _q("ssv", "Integer"), value=str(int(x)))
                elif v.type == "Boolean":
                    S(p, _q("ssv", "Boolean"), value="true" if x else "false")
                else:
                    S(p, _q("ssv", "String"), value=str(x))
                n_params += 1
        if len(plist):
            _units(S(pset, _q("ssv", "Units")), ssv_units, unit_defs, S)
            ssvs[name] = pset

    # components with their input/output connectors
    elements = S(top, _q("ssd", "Elements"))
    used_units: set[str] = set()
    for name, m in ex.members.items():
        s = m.slave
        c = S(elements, _q("ssd", "Component"), name=name, type=FMU_MIME, source=sources[name],
              implementation="CoSimulation")
        conns = [v for v in s.variables.values() if v.causality in ("input", "output")]
        if conns:
            cs = S(c, _q("ssd", "Connectors"))
            for v in conns:
                cn = S(cs, _q("ssd", "Connector"), name=v.name, kind=v.causality)
                if v.type in ("Real", "Integer", "Boolean", "String"):
                    te = S(cn, _q("ssc", v.type))
                    if v.type == "Real" and v.unit:
                        te.set("unit", v.unit)
                        used_units.add(v.unit)
        if name in ssvs:
            S(S(c, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"), source=f"resources/{name}.ssv")
        anns = S(c, _q("ssd", "Annotations"))
        ann = S(anns, _q("ssc", "Annotation"), type=ANNOTATION_TYPE)
        # libcosim's per-simulator step: a step size hint in seconds (m base steps)
        osp = S(anns, _q("ssc", "Annotation"), type=OSP_TYPE)
        S(osp, f"{{{OSP_NS}}}StepSizeHint",
          value=format_double(m.step_multiple * system.macro_step))
        comp = S(ann, f"{{{COSIM_NS}}}Component")
        comp.set("stepMultiple", str(m.step_multiple))
        spec = system.components[name]
        if spec.model is not None:
            comp.set("model", spec.model)

    # connections, scalar by scalar (SSP connectors are scalars)
    n_conn = 0
    if ex.links:
        cons = S(top, _q("ssd", "Connections"))
        for link in ex.links:
            for a, b in zip(link.source_scalars, link.target_scalars):
                c = S(cons, _q("ssd", "Connection"), startElement=link.source, startConnector=a,
                      endElement=link.target, endConnector=b)
                if link.convert is not None:
                    ann = S(S(c, _q("ssd", "Annotations")), _q("ssc", "Annotation"), type=ANNOTATION_TYPE)
                    S(ann, f"{{{COSIM_NS}}}Connection", convert=link.convert)
                n_conn += 1

    # what SSP 1.0 cannot say: the master's settings
    ann = S(S(top, _q("ssd", "Annotations")), _q("ssc", "Annotation"), type=ANNOTATION_TYPE)
    st = S(ann, f"{{{COSIM_NS}}}System")
    st.set("macroStep", format_double(system.macro_step))
    st.set("algorithm", system.algorithm)
    st.set("recordEvery", str(system.record_every))
    rec = system.record
    st.set("record", rec if isinstance(rec, str) else "list")
    for o in system.order or []:
        S(st, f"{{{COSIM_NS}}}Order", component=o)
    if not isinstance(rec, str):
        for r in rec:
            S(st, f"{{{COSIM_NS}}}Record", name=r)

    _units(S(root, _q("ssd", "Units")), used_units, unit_defs, S)
    de = S(root, _q("ssd", "DefaultExperiment"), startTime=format_double(system.start_time),
           stopTime=format_double(system.stop_time))
    # the base step where libcosim (and OSP tools) look for it
    osp = S(S(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"), type=OSP_TYPE)
    S(S(osp, f"{{{OSP_NS}}}Algorithm"), f"{{{OSP_NS}}}FixedStepAlgorithm",
      baseStepSize=format_double(system.macro_step))

    files_out = {f"resources/{n}.ssv": t for n, t in ssvs.items()}
    for tree, what in [(root, SSD_NAME)] + [(t, a) for a, t in files_out.items()]:
        problems = validate(tree, what)
        if problems:  # a bug of ours: never write an invalid archive
            raise SSPError(f"export of {system.name}: {problems[0]}")
    ssd = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)

    if out.is_dir():
        raise SSPError(f"export-ssp: {out} is a directory; give the .ssp file to write")
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(tmp, "w") as z:
            def put(arc: str, data: bytes, compress: int) -> None:
                info = zipfile.ZipInfo(arc, date_time=_FIXED_DATE)
                info.compress_type = compress
                info.external_attr = 0o644 << 16
                z.writestr(info, data)
            put(SSD_NAME, ssd, zipfile.ZIP_DEFLATED)
            for arc, tree in files_out.items():
                put(arc, etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True),
                    zipfile.ZIP_DEFLATED)
            for arc, p in paths.items():
                put(arc, p.read_bytes(), zipfile.ZIP_STORED)  # an FMU is a zip already
        os.replace(tmp, out)
    except OSError as exc:
        raise SSPError(f"export-ssp: cannot write {out}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return {"components": len(ex.members), "fmus": len(paths), "connections": n_conn, "parameters": n_params}
