"""The SSP 1.0 vocabulary and its XML: namespaces, file names, the error class, parsing without
entities, the schemas fmpy ships, and the small look-ups every part of the reader uses."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cosim.errors import ConfigurationError

__all__ = ["NS", "COSIM_NS", "ANNOTATION_TYPE", "OMS_TYPE", "OSP_NS", "OSP_TYPE", "SSD_NAME", "FMU_MIME",
           "SSV_MIME", "SSM_MIME", "TYPES", "TYPES2", "SSPError", "q", "local_name", "schema_dir", "validate", "parse_xml",
           "annotation", "type_of", "format_double"]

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

#: The system structure file at the top of every archive.
SSD_NAME = "SystemStructure.ssd"
#: ``type`` of an FMU component and of an SSV parameter binding.
FMU_MIME = "application/x-fmu-sharedlibrary"
SSV_MIME = "application/x-ssp-parameter-set"
#: ``type`` of a parameter mapping (``ssd:ParameterMapping``, an ``.ssm`` file).
SSM_MIME = "application/x-ssp-parameter-mapping"
#: The type elements of connectors and parameters.
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
#: The FMI 3.0 type elements of SSP 2.0, by the SSP 1.0 type they are read as (as our FMI 3
#: import reads the variables: :data:`cosim.slaves.fmi3.FMI3_KIND`).
TYPES2 = {"Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
          "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer",
          "UInt64": "Integer"}


class SSPError(ConfigurationError):
    """An SSP archive, its SSD or an SSV is unusable; the message names the file and element.

    Parameters
    ----------
    message : str
        The one line.
    """

    def __init__(self, message: str) -> None:
        super().__init__([message])


def q(prefix: str, tag: str) -> str:
    """The qualified name of an SSP element.

    Parameters
    ----------
    prefix : str
        A key of :data:`NS` (``"ssd"``, ``"ssc"``, ...).
    tag : str
        The local name.

    Returns
    -------
    str
        ``{namespace}tag``, as lxml spells it.
    """
    return f"{{{NS[prefix]}}}{tag}"


def local_name(tag: Any) -> str:
    """An element's tag without its namespace (comments and other nodes: their ``str``).

    Parameters
    ----------
    tag : str or object
        An lxml ``tag``.

    Returns
    -------
    str
        The local name.
    """
    return tag.rpartition("}")[2] if isinstance(tag, str) else str(tag)


def schema_dir() -> Path:
    """Folder of the SSP 1.0 XML schemas (those fmpy ships, ``fmpy/ssp/schema``).

    Returns
    -------
    Path
        The folder.
    """
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "ssp" / "schema"


_SCHEMAS: dict[str, Any] = {}


def _schema(name: str) -> Any:
    from lxml import etree

    if name not in _SCHEMAS:
        _SCHEMAS[name] = etree.XMLSchema(file=str(schema_dir() / name))
    return _SCHEMAS[name]


_SCHEMA_OF = {"SystemStructureDescription": "SystemStructureDescription.xsd",
              "ParameterSet": "SystemStructureParameterValues.xsd",
              "ParameterMapping": "SystemStructureParameterMapping.xsd",
              "SignalDictionary": "SystemStructureSignalDictionary.xsd"}


def validate(root: Any, what: str) -> list[str]:
    """Problems of an SSD, SSV, SSM or SSB element tree against its SSP 1.0 schema (empty: valid).

    Parameters
    ----------
    root : lxml element
        ``ssd:SystemStructureDescription``, ``ssv:ParameterSet``, ``ssm:ParameterMapping`` or
        ``ssb:SignalDictionary``.
    what : str
        The file, for the messages.

    Returns
    -------
    list of str
        One line per problem, with the file and line.
    """
    name = _SCHEMA_OF.get(local_name(root.tag))
    if name is None or root.tag not in (q("ssd", "SystemStructureDescription"), q("ssv", "ParameterSet"),
                                        q("ssm", "ParameterMapping"), q("ssb", "SignalDictionary")):
        return [f"{what}: root element {root.tag!r} is none of ssd:SystemStructureDescription, "
                "ssv:ParameterSet, ssm:ParameterMapping, ssb:SignalDictionary"]
    schema = _schema(name)
    if schema.validate(root):
        return []
    return [f"{what} line {e.line}: {e.message}" for e in schema.error_log]


def parse_xml(data: bytes, what: str) -> Any:
    """An XML file of an archive parsed without DTDs, entities, network, comments or processing
    instructions.

    Parameters
    ----------
    data : bytes
        The file's bytes.
    what : str
        Names the file in the messages.

    Returns
    -------
    lxml element
        The root element.

    Raises
    ------
    SSPError
        The file is not well-formed XML, or has a DOCTYPE declaration.
    """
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


def annotation(node: Any) -> Any:
    """Our annotation's content element under ``node`` (an element with Annotations), or None.

    Parameters
    ----------
    node : lxml element
        An SSD element that may carry ``ssc:Annotations`` or ``ssd:Annotations``.

    Returns
    -------
    lxml element or None
        The first child in :data:`COSIM_NS` of an annotation of type :data:`ANNOTATION_TYPE`.
    """
    for a in node.findall(f"{q('ssc', 'Annotations')}/{q('ssc', 'Annotation')}") + \
            node.findall(f"{q('ssd', 'Annotations')}/{q('ssc', 'Annotation')}"):
        if a.get("type") == ANNOTATION_TYPE:
            for child in a:
                if child.tag.startswith(f"{{{COSIM_NS}}}"):
                    return child
    return None


def type_of(node: Any, prefix: str) -> tuple[str | None, Any]:
    """The type element of a connector or parameter.

    Parameters
    ----------
    node : lxml element
        An ``ssd:Connector`` or ``ssv:Parameter``.
    prefix : str
        The namespace of its type elements (``"ssc"`` or ``"ssv"``).

    Returns
    -------
    tuple
        ``(type name, element)`` of the first of :data:`TYPES` present, else of the SSP 2.0
        :data:`TYPES2` (named as the SSP 1.0 type they are read as), or ``(None, None)``.
    """
    for t in TYPES:
        e = node.find(q(prefix, t))
        if e is not None:
            return t, e
    for t, t1 in TYPES2.items():  # only in SSP 2.0 files (the SSP 1.0 schema has none)
        e = node.find(q(prefix, t))
        if e is not None:
            return t1, e
    return None, None


def format_double(x: float) -> str:
    """``x`` as an ``xs:double`` that reads back as the same float, bit for bit.

    Parameters
    ----------
    x : float
        Any float.

    Returns
    -------
    str
        ``repr`` of ``x``; ``INF``, ``-INF``, ``NaN`` as XML Schema spells them.
    """
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(float(x))
