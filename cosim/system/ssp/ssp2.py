"""SSP 2.0 files (SSD, SSV, SSM): what differs from SSP 1.0 for this master, and their checks.

SSP 2.0 keeps the namespaces of SSP 1.0 (``http://ssp-standard.org/SSP1/...``); a file says
which version it follows in its ``version`` attribute (``"2.0"``; a 1.0 file must conform
fully to SSP 1.0). The differences that matter to a master:

* the FMI 3.0 type elements ``Float64``, ``Float32``, ``Int8`` .. ``UInt64`` of connectors,
  parameters and mapping transformations (:data:`TYPES2`), read as SSP 1.0's ``Real`` and
  ``Integer``, as our FMI 3 import reads the variables (``ssc:Real`` stays valid in 2.0);
* ``ssc:MetaData`` and ``ssc:Signature`` (information about a file, no effect on a run) and
  ``systemInnerX``/``systemInnerY`` (geometry), which are ignored;
* what this master does not support and refuses with one line naming the element
  (:data:`REFUSED`): clocks (``ssc:Clock``), arrays (``ssc:Dimension``, ``startIndices``,
  ``endIndices``, ``ssv:Value``), and components of ``implementation="ScheduledExecution"``.

:func:`check` validates a file of either version. A 1.0 file goes against the SSP 1.0 schema
as before. A 2.0 file is checked structurally by us (always): the refusals above, then a copy
with the 2.0 type elements read as their 1.0 types and the ignored elements dropped goes
against the SSP 1.0 schema, which then checks everything else (structure, attribute types,
the order of elements). When the SSP 2.0 schemas are available locally (a folder in
``$COSIM_SSP2_SCHEMAS``; they are not shipped with this package), the original file is also
validated against them.
"""

from __future__ import annotations

import copy
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

from cosim.system.ssp.schema import NS, TYPES2, SSPError, local_name, validate

__all__ = ["SSP2_VERSION", "TYPES2", "REFUSED", "REFUSED_ATTRIBUTES", "is_ssp2", "check", "as_ssp1",
           "schema2_dir", "validate2", "problem_line"]

#: The ``version`` of an SSP 2.0 file.
SSP2_VERSION = "2.0"
#: Elements of SSP 2.0 that are ignored (file information): removed before the 1.0 schema check.
IGNORED = ("MetaData", "Signature")
IGNORED_ATTRIBUTES = ("systemInnerX", "systemInnerY")
#: SSP 2.0 elements this master refuses, with what they are.
REFUSED = {"Clock": "clocks", "Dimension": "arrays (dimensions)", "Value": "array values"}
#: SSP 2.0 attributes this master refuses, with what they are.
REFUSED_ATTRIBUTES = {"startIndices": "array connections", "endIndices": "array connections"}
#: The SSP namespaces (elements of other namespaces, in annotations, are left alone).
_SSP_NS = frozenset(NS.values())
#: The SSP 2.0 schema file of each root element.
_SCHEMA2_OF = {"SystemStructureDescription": "SystemStructureDescription.xsd",
               "ParameterSet": "SystemStructureParameterValues.xsd",
               "ParameterMapping": "SystemStructureParameterMapping.xsd",
               "SignalDictionary": "SystemStructureSignalDictionary.xsd"}


def is_ssp2(root: Any) -> bool:
    """Whether an SSD, SSV or SSM root element says it follows SSP 2.0.

    Parameters
    ----------
    root : lxml element
        The file's root element.

    Returns
    -------
    bool
        Its ``version`` is ``"2.0"``.
    """
    return root.get("version") == SSP2_VERSION


def _ns(tag: Any) -> str:
    return tag[1:].partition("}")[0] if isinstance(tag, str) and tag.startswith("{") else ""


def as_ssp1(root: Any, what: str) -> Any:
    """A copy of an SSP 2.0 file's element tree in SSP 1.0 form, for the SSP 1.0 schema.

    Parameters
    ----------
    root : lxml element
        The root of an SSP 2.0 SSD, SSV or SSM.
    what : str
        The file, for the messages.

    Returns
    -------
    lxml element
        The copy (lines kept): ``version="1.0"``, :data:`TYPES2` elements renamed to their
        SSP 1.0 type, :data:`IGNORED` elements and attributes removed.

    Raises
    ------
    SSPError
        An element or attribute of :data:`REFUSED` or :data:`REFUSED_ATTRIBUTES`, or a component
        of ``implementation="ScheduledExecution"`` (one line naming it).
    """
    out = copy.deepcopy(root)
    out.set("version", "1.0")
    for e in list(out.iter()):
        if not isinstance(e.tag, str) or _ns(e.tag) not in _SSP_NS:
            continue
        name = local_name(e.tag)
        if name in REFUSED:
            raise SSPError(f"{what} line {e.sourceline}: <{name}> is not supported ({REFUSED[name]})")
        for a, why in REFUSED_ATTRIBUTES.items():
            if e.get(a) is not None:
                raise SSPError(f"{what} line {e.sourceline}: <{name} {a}=...> is not supported ({why})")
        if name == "Component" and e.get("implementation") == "ScheduledExecution":
            raise SSPError(f"{what} line {e.sourceline}: component {e.get('name')!r}: implementation "
                           "'ScheduledExecution' is not supported")
        if name in TYPES2:
            e.tag = f"{{{_ns(e.tag)}}}{TYPES2[name]}"
        elif name in IGNORED:
            e.getparent().remove(e)
        for a in IGNORED_ATTRIBUTES:
            if a in e.attrib:
                del e.attrib[a]
    return out


def schema2_dir() -> Path | None:
    """The folder of the SSP 2.0 XML schemas, when available locally.

    Returns
    -------
    Path or None
        ``$COSIM_SSP2_SCHEMAS`` if it names a folder holding ``SystemStructureDescription.xsd``,
        else None (the schemas are the standard's, not shipped here).
    """
    d = os.environ.get("COSIM_SSP2_SCHEMAS")
    if d and (Path(d) / "SystemStructureDescription.xsd").is_file():
        return Path(d)
    return None


@lru_cache(maxsize=None)
def _schema2(folder: str, name: str) -> Any:
    from lxml import etree

    return etree.XMLSchema(file=str(Path(folder) / name))


def validate2(root: Any, what: str, folder: Path) -> list[str]:
    """Problems of an SSP 2.0 file against the SSP 2.0 schemas in ``folder`` (empty: valid).

    Parameters
    ----------
    root : lxml element
        ``ssd:SystemStructureDescription``, ``ssv:ParameterSet`` or ``ssm:ParameterMapping``.
    what : str
        The file, for the messages.
    folder : Path
        The schemas (:func:`schema2_dir`).

    Returns
    -------
    list of str
        One line per problem, with the file and line.
    """
    name = _SCHEMA2_OF.get(local_name(root.tag))
    if name is None or _ns(root.tag) not in _SSP_NS:
        return [f"{what}: root element {root.tag!r} is no SSP file's root"]
    schema = _schema2(str(folder), name)
    if schema.validate(root):
        return []
    return [f"{what} line {e.line}: {e.message}" for e in schema.error_log]


def check(root: Any, what: str) -> list[str]:
    """Problems of an SSD, SSV or SSM of SSP 1.0 or 2.0 (empty: valid), as the module says.

    Parameters
    ----------
    root : lxml element
        The file's root element.
    what : str
        The file, for the messages.

    Returns
    -------
    list of str
        One line per problem, the first one the first schema error, with ``[SSP 1.0 schema]``
        or ``[SSP 2.0 schema]`` said by the caller's message.

    Raises
    ------
    SSPError
        An SSP 2.0 element this master refuses (:func:`as_ssp1`).
    """
    if not is_ssp2(root):
        return validate(root, what)
    problems = validate(as_ssp1(root, what), what)
    folder = schema2_dir()
    if not problems and folder is not None:
        problems = [p + " [SSP 2.0 schema]" for p in validate2(root, what, folder)]
    return problems



def problem_line(problems: list[str]) -> str | None:
    """The first problem of :func:`check` as one line, with how many more there are.

    Parameters
    ----------
    problems : list of str
        From :func:`check`.

    Returns
    -------
    str or None
        None when there are none; else the line, saying which schema found the problem.
    """
    if not problems:
        return None
    first, schema = problems[0], " [SSP 1.0 schema]"
    if first.endswith(" [SSP 2.0 schema]"):
        first, schema = first[:-len(" [SSP 2.0 schema]")], " [SSP 2.0 schema]"
    return first + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else "") + schema
