"""Connections of an SSD: signal dictionaries resolved into direct connections
(:mod:`~cosim.system.ssp.dictionary`), followed through system connectors to the component outputs
that drive them, and scalar connections covering whole vectors merged into one port connection."""

from __future__ import annotations

from typing import Any

from components.base import split_element

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.dictionary import resolve
from cosim.system.ssp.elements import Element, levels
from cosim.system.ssp.schema import SSD_NAME, annotation, q

__all__ = ["TRANSFORMATIONS", "connections", "merge_vectors"]

#: Connection transformations of SSP 1.0 (none is supported).
TRANSFORMATIONS = ("LinearTransformation", "BooleanMappingTransformation", "IntegerMappingTransformation",
                   "EnumerationMappingTransformation")

#: A connector: ``(element path, connector name)``.
_End = tuple[tuple[str, ...], str]


def _incoming(ssp: SSPArchive, by_path: dict[tuple[str, ...], Element]) -> dict[_End, tuple[_End, str | None, int]]:
    """The source of every connector some connection ends at: ``(source, convert, line)``."""
    incoming: dict[_End, tuple[_End, str | None, int]] = {}
    for sysel in [e for e in by_path.values() if e.is_system]:
        conns = sysel.node.find(q("ssd", "Connections"))
        for c in (conns if conns is not None else []):
            where = f"{SSD_NAME} line {c.sourceline}: connection in {sysel.label}"
            for t in TRANSFORMATIONS:
                if c.find(q("ssc", t)) is not None or c.find(q("ssd", t)) is not None:
                    ssp.fail(f"{where}: <{t}> is not supported (connection transformations)")
            ends = []
            for side in ("start", "end"):
                en, cn = c.get(f"{side}Element"), c.get(f"{side}Connector")
                # no element, or an empty one (OMSimulator writes endElement=""): the system itself
                target = sysel if not en else sysel.children.get(en)
                if target is None:
                    ssp.fail(f"{where}: {side}Element {en!r} is not an element of {sysel.label}; elements are: "
                             f"{', '.join(sysel.children) or '(none)'}")
                if cn not in target.connectors:
                    ssp.fail(f"{where}: {target.label} has no connector {cn!r}; its connectors are: "
                             f"{', '.join(target.connectors) or '(none)'}")
                ends.append((target.path, cn))
            a = annotation(c)
            convert = a.get("convert") if a is not None else None
            if ends[1] in incoming:
                ref = by_path[ends[1][0]]
                if ref.reference is not None:
                    first, _, line = incoming[ends[1]]
                    ssp.fail(f"{where}: entry {ends[1][1]!r} of signal dictionary {ref.reference!r} has two writers "
                             f"through {ref.label}, {'.'.join(first[0] + (first[1],))!r} (line {line}) and "
                             f"{'.'.join(ends[0][0] + (ends[0][1],))!r}; expected one")
                ssp.fail(f"{where}: connector {'.'.join(ends[1][0] + (ends[1][1],))!r} has two sources")
            incoming[ends[1]] = (ends[0], convert, c.sourceline)
    return incoming


def connections(ssp: SSPArchive, top: Element, flat: dict[str, Element], sysvals: dict) -> tuple[list, dict]:
    """Component-to-component links through any system connectors, and the values system
    parameter/input connectors give to the component connectors they drive.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    top : Element
        The top system.
    flat : dict
        The components by flat name.
    sysvals : dict
        Values bound on system connectors (from
        :func:`~cosim.system.ssp.parameters.bound_values`).

    Returns
    -------
    tuple
        ``[((source flat, variable), (target flat, variable), convert)]`` and
        ``{(target flat, variable): bound value}``.
    """
    by_path = {e.path: e for e in levels(top)}
    incoming = resolve(ssp, by_path, _incoming(ssp, by_path))  # signal dictionaries: direct connections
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
                    ssp.fail(f"{SSD_NAME} line {line}: connections loop through system connectors")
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
                ssp.fail(f"{SSD_NAME} line {line}: connection from {owner.label} connector {src[1]!r} "
                         f"({sconn.kind}) to {comp.label} connector {cname!r} ({conn.kind}); "
                         "connections go from an output to an input")
            links.append(((owner.flat, src[1]), (comp.flat, cname), convert))
    return links, fed


def merge_vectors(links: list, flat: dict[str, Element]) -> list[tuple[str, str, str | None]]:
    """Scalar connections ``a.p[1..n] -> b.q[1..n]`` covering whole vector variables in order become
    one port connection (same values moved, fewer links); the rest stay scalar.

    Parameters
    ----------
    links : list
        From :func:`connections`.
    flat : dict
        The components by flat name.

    Returns
    -------
    list of tuple
        ``(source, target, convert)`` as :meth:`~cosim.system.system.System.connect` takes them.
    """
    def size(el: Element, base: str) -> int:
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
