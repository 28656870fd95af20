"""Parameter mappings (SSP 1.0 and 2.0, ``ssd:ParameterMapping``, inline or an ``.ssm`` file): which
parameter of a set goes to which name, and the transformation of its value on the way.

A mapping of a binding (SSP, System Structure Parameter Mapping):

* every entry maps a ``source`` parameter of the binding's set to a ``target`` name (below the
  element bound, with the binding's prefix); parameters no entry names are not applied; a
  parameter may go to several targets, but no two entries to one target; entries are applied
  once (``a -> b`` and ``b -> a`` swap the two values, they do not chain); an entry with an empty
  ``source`` (a template entry, as OMSimulator's ``exportSSMTemplate`` writes one per parameter
  still to be mapped) names no parameter and maps nothing;
* an optional transformation of the value: ``ssc:LinearTransformation`` (``factor * x +
  offset``, after any unit conversion, Real values), ``ssc:BooleanMappingTransformation``,
  ``ssc:IntegerMappingTransformation`` and ``ssc:EnumerationMappingTransformation`` (a table of
  source to target values; values the table does not name are kept);
* ``suppressUnitConversion="true"``: the value goes to its target as it is, whatever the units;
  otherwise a value in another unit than its target's is converted through the units' SI
  definitions (:func:`~cosim.system.ssp.parameters.value`).

Refused with one line naming the file, line and entry: an entry whose source the set does not
have, two entries to one target, a non-finite factor or offset, a table naming one source value
twice, a transformation that does not fit the value's type, a result that is not finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.schema import SSD_NAME, SSM_MIME, local_name, parse_xml, q
from cosim.system.ssp.ssp2 import check, problem_line

__all__ = ["MappingEntry", "mapping_entry", "read_mapping", "map_parameters"]

#: The transformations of a mapping entry, by element name.
_KINDS = ("LinearTransformation", "BooleanMappingTransformation", "IntegerMappingTransformation",
          "EnumerationMappingTransformation")


@dataclass(frozen=True)
class MappingEntry:
    """One ``ssm:MappingEntry``.

    Parameters
    ----------
    source, target : str
        The parameter of the set and the name it is applied as.
    where : str
        The file and line, for the messages.
    suppress_units : bool
        ``suppressUnitConversion``.
    kind : str or None
        The transformation's element name (:data:`_KINDS`), or None.
    factor, offset : float
        A linear transformation's.
    table : dict
        A mapping transformation's target value by source value (bool, int or item name).
    """

    source: str
    target: str
    where: str
    suppress_units: bool = False
    kind: str | None = None
    factor: float = 1.0
    offset: float = 0.0
    table: dict[Any, Any] = field(default_factory=dict)

    def apply(self, x: Any, typ: str, fail: Any) -> Any:
        """The transformed value (after any unit conversion), SSP's ``target = f(source)``.

        Parameters
        ----------
        x : float, int, bool or str
            The value as its target variable's type (an Enumeration: the item's name).
        typ : str
            Its SSP type (``Real``, ``Integer``, ``Boolean``, ``Enumeration``, ...).
        fail : callable
            Raises the one-line refusal given a message.

        Returns
        -------
        float, int, bool or str
            The value to set.
        """
        if self.kind is None:
            return x
        want = {"LinearTransformation": ("Real",), "BooleanMappingTransformation": ("Boolean",),
                "IntegerMappingTransformation": ("Integer",),
                "EnumerationMappingTransformation": ("Enumeration",)}[self.kind]
        if typ not in want:
            fail(f"{self.where}: <{self.kind}> of {self.source!r} -> {self.target!r} does not apply to a "
                 f"{typ} value")
        if self.kind == "LinearTransformation":
            y = self.factor * x + self.offset
            if not math.isfinite(y):
                fail(f"{self.where}: {self.source!r} -> {self.target!r}: {self.factor!r} * {x!r} + "
                     f"{self.offset!r} is not finite")
            return y
        return self.table.get(x, x)


def _bool(text: str) -> bool:
    return text.strip() in ("true", "1")


def mapping_entry(ssp: SSPArchive, e: Any, what: str) -> MappingEntry:
    """An ``ssm:MappingEntry`` element (valid against the schema) as a :class:`MappingEntry`.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    e : lxml element
        The entry.
    what : str
        Its file, for the messages.

    Returns
    -------
    MappingEntry
        Its names, ``suppressUnitConversion`` and transformation.

    Raises
    ------
    SSPError
        A non-finite factor or offset, a table naming one source value twice.
    """
    where = f"{what} line {e.sourceline}: MappingEntry"
    kw: dict[str, Any] = {}
    for kind in _KINDS:
        t = e.find(q("ssc", kind))
        if t is None:
            continue
        kw["kind"] = kind
        if kind == "LinearTransformation":
            for k in ("factor", "offset"):
                x = float(t.get(k, "1" if k == "factor" else "0"))
                if not math.isfinite(x):
                    ssp.fail(f"{where} {e.get('source')!r}: LinearTransformation {k}={t.get(k)!r} is not finite")
                kw[k] = x
        else:
            convs: dict[str, Callable[[str], Any]] = {"BooleanMappingTransformation": _bool,
                                                      "IntegerMappingTransformation": int,
                                                      "EnumerationMappingTransformation": str}
            conv = convs[kind]
            table: dict[Any, Any] = {}
            for m in t.findall(q("ssc", "MapEntry")):
                src = conv(m.get("source"))
                if src in table:
                    ssp.fail(f"{what} line {m.sourceline}: {kind} of {e.get('source')!r} maps {m.get('source')!r} "
                             "twice")
                table[src] = conv(m.get("target"))
            kw["table"] = table
    return MappingEntry(e.get("source"), e.get("target"), where,
                        suppress_units=_bool(e.get("suppressUnitConversion", "false")), **kw)


def read_mapping(ssp: SSPArchive, binding: Any, where: str) -> list[MappingEntry] | None:
    """The parameter mapping of an ``ssd:ParameterBinding``, if it has one.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (a referenced ``.ssm`` is read from it, within its bounds).
    binding : lxml element
        The binding.
    where : str
        The SSD line and element bound, for the messages.

    Returns
    -------
    list of MappingEntry or None
        The entries in order; None without ``ssd:ParameterMapping``.

    Raises
    ------
    SSPError
        Another type than ``application/x-ssp-parameter-mapping``, a source outside the archive or
        missing, not one inline ``ssm:ParameterMapping``, a schema error, two entries to one target.
    """
    pm = binding.find(q("ssd", "ParameterMapping"))
    if pm is None:
        return None
    if pm.get("type", SSM_MIME) != SSM_MIME:
        ssp.fail(f"{where}: ParameterMapping type {pm.get('type')!r} is not supported; only {SSM_MIME}")
    if pm.get("sourceBase", "SSD") != "SSD":
        ssp.fail(f"{where}: ParameterMapping sourceBase={pm.get('sourceBase')!r} is not supported")
    src = pm.get("source")
    if src is not None:
        arc = ssp.resolve(src, f"{where}: ParameterMapping source")
        if arc not in ssp.entries:
            ssp.fail(f"{where}: ParameterMapping source {src!r} is not in the archive")
        what = arc
        root = parse_xml(ssp.read(arc), f"{ssp.label}: {arc}")
    else:
        what = f"{SSD_NAME} (inline ParameterMapping)"
        inline = list(pm)
        if len(inline) != 1 or local_name(inline[0].tag) != "ParameterMapping":
            ssp.fail(f"{where}: a ParameterMapping without source needs one inline ssm:ParameterMapping")
        root = inline[0]
    problem = problem_line(check(root, what))
    if problem:
        ssp.fail(problem)
    entries = [mapping_entry(ssp, e, what) for e in root.findall(q("ssm", "MappingEntry"))]
    entries = [e for e in entries if e.source]  # template entries (source="") map nothing
    targets: dict[str, MappingEntry] = {}
    for e in entries:
        if e.target in targets:
            ssp.fail(f"{e.where}: {e.source!r} and {targets[e.target].source!r} both map to {e.target!r} "
                     "(one target takes one parameter)")
        targets[e.target] = e
    return entries


def map_parameters(ssp: SSPArchive, params: list, entries: list[MappingEntry] | None, what: str) -> list:
    """The parameters of a set as a mapping applies them.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    params : list
        ``(name, type, text, unit, line, units)`` per parameter of the set.
    entries : list of MappingEntry or None
        From :func:`read_mapping` (None: no mapping, every parameter under its own name).
    what : str
        The set's file, for the messages.

    Returns
    -------
    list
        ``(name, type, text, unit, line, units, entry)``: the target name of each entry in the
        order of the entries (entry None without mapping).
    """
    if entries is None:
        return [p + (None,) for p in params]
    by_name = {p[0]: p for p in params}
    out = []
    for e in entries:
        p = by_name.get(e.source)
        if p is None:
            ssp.fail(f"{e.where}: maps parameter {e.source!r}, which {what} does not have (it has: "
                     f"{', '.join(by_name) or '(none)'})")
        out.append((e.target,) + tuple(p[1:]) + (e,))
    return out
