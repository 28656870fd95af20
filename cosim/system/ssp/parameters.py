"""Parameter bindings of an SSD: the parameter sets (``.ssv`` files or inline), what each name
means below the element bound, and each text value as its FMU variable's type."""

from __future__ import annotations

import posixpath
from typing import Any

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.components import ssp_type, variable_unit
from cosim.system.ssp.elements import Element, levels, unsupported
from cosim.system.ssp.schema import SSD_NAME, SSV_MIME, parse_xml, q, type_of, validate

__all__ = ["parameter_sets", "target", "value", "bound_values"]

#: One parameter of a set: ``(name, type, text value, unit, line)``.
_Param = tuple[str, str, Any, "str | None", int]


def parameter_sets(ssp: SSPArchive, el: Element) -> list[tuple[str, list[_Param], str]]:
    """The parameter bindings of an element, in order.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (the ``.ssv`` files are read from it).
    el : Element
        A component or system.

    Returns
    -------
    list of tuple
        ``(prefix, [(name, type, text value, unit, line)], file label)`` per binding, each set
        valid against the SSP 1.0 schema.
    """
    out = []
    where = f"{SSD_NAME} line {el.line}: {el.label}"
    for b in el.node.findall(f"{q('ssd', 'ParameterBindings')}/{q('ssd', 'ParameterBinding')}"):
        if b.find(q("ssd", "ParameterMapping")) is not None:
            unsupported(ssp, b.find(q("ssd", "ParameterMapping")), "parameter mappings")
        if b.get("type", SSV_MIME) != SSV_MIME:
            ssp.fail(f"{where}: ParameterBinding type {b.get('type')!r} is not supported; only {SSV_MIME}")
        if b.get("sourceBase", "SSD") != "SSD":
            ssp.fail(f"{where}: ParameterBinding sourceBase={b.get('sourceBase')!r} is not supported")
        src = b.get("source")
        if src is not None:
            arc = ssp.resolve(src, f"{where}: ParameterBinding source")
            if arc not in ssp.entries:
                ssp.fail(f"{where}: ParameterBinding source {src!r} is not in the archive")
            what = arc
            pset = parse_xml(ssp.read(arc), f"{ssp.label}: {arc}")
        else:
            what = f"{SSD_NAME} (inline ParameterValues)"
            pv = b.find(q("ssd", "ParameterValues"))
            sets = [] if pv is None else list(pv)
            if len(sets) != 1:
                ssp.fail(f"{where}: a ParameterBinding without source needs one inline ssv:ParameterSet")
            pset = sets[0]
        problems = validate(pset, what)
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            ssp.fail(problems[0] + more + " [SSP 1.0 schema]")
        params = []
        for p in pset.findall(f"{q('ssv', 'Parameters')}/{q('ssv', 'Parameter')}"):
            t, te = type_of(p, "ssv")
            params.append((p.get("name"), t, te.get("value"), te.get("unit"), p.sourceline))
        out.append((b.get("prefix", ""), params, what))
    return out


def value(ssp: SSPArchive, el: Element, var: str, typ: str, text: str, unit: str | None, where: str) -> Any:
    """A parameter's text value as the Python value of a component's variable.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    el : Element
        The component.
    var : str
        Its variable.
    typ, text, unit : str
        The parameter's type element, value and unit.
    where : str
        The file, line and parameter, for the messages.

    Returns
    -------
    float, int, bool or str
        The value (an Enumeration item's integer).

    Raises
    ------
    SSPError
        Another type or unit than the variable's, or text that does not parse.
    """
    v = el.variables[var]
    vtype = ssp_type(v)  # an FMI 3 Float64 takes a Real, an Int32 an Integer
    ok = typ == vtype or {typ, vtype} <= {"Integer", "Enumeration"}
    if not ok:
        ssp.fail(f"{where}: {typ} value for {el.label} variable {var!r}, which is {v.type}")
    vunit = variable_unit(v)
    if unit and vunit and unit != vunit:
        ssp.fail(f"{where}: value in {unit!r} for {var!r} in {vunit!r} (unit conversions are not supported)")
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
            ssp.fail(f"{where}: {text!r} is not an item of {var!r}'s enumeration; items are: "
                     f"{', '.join(items) or '(none)'}")
        if typ == "String":
            return text
    except ValueError:
        ssp.fail(f"{where}: cannot parse {text!r} as {typ} for {var!r}")
    ssp.fail(f"{where}: {typ} parameters are not supported")


def target(ssp: SSPArchive, e: Element, name: str, where: str) -> tuple[Any, str]:
    """What a parameter name of a binding on ``e`` means.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    e : Element
        The element bound.
    name : str
        The parameter's name, prefix included (hierarchical below ``e``: ``"Lag 1.k"``).
    where : str
        The file, line and parameter, for the messages.

    Returns
    -------
    tuple
        ``(component Element, variable)`` or ``(system path, connector)``.
    """
    if not e.is_system:
        if name not in e.variables:
            ssp.fail(f"{where}: {e.label} ({posixpath.basename(e.source)}) has no variable {name!r}")
        return e, name
    # hierarchical name: the longest child name followed by a dot
    for child in sorted(e.children, key=len, reverse=True):
        if name.startswith(child + "."):
            return target(ssp, e.children[child], name[len(child) + 1:], where)
    if name in e.connectors and e.connectors[name].kind in ("parameter", "input"):
        return e.path, name
    ssp.fail(f"{where}: no element of {e.label} named like it (elements are: "
             f"{', '.join(e.children) or '(none)'}; parameter/input connectors: "
             f"{', '.join(n for n, c in e.connectors.items() if c.kind in ('parameter', 'input')) or '(none)'})")


def bound_values(ssp: SSPArchive, top: Element) -> tuple[dict[tuple[str, str], Any], dict]:
    """Every value the parameter bindings give, deeper bindings first, so higher levels take
    precedence (SSP 1.0, ParameterBinding).

    Parameters
    ----------
    ssp : SSPArchive
        The archive.
    top : Element
        The top system (its components loaded).

    Returns
    -------
    tuple
        ``{(component flat name, variable): value}``, and ``{(system path, connector): (type,
        text, unit, where)}`` for values bound on system connectors (given on to the component
        connectors those drive).
    """
    values: dict[tuple[str, str], Any] = {}
    sysvals: dict[tuple[tuple[str, ...], str], Any] = {}
    for e in sorted(levels(top), key=lambda e: -len(e.path)):
        for prefix, params, what in parameter_sets(ssp, e):
            for pname, typ, text, unit, line in params:
                where = f"{what} line {line}: parameter {prefix + pname!r}"
                found = target(ssp, e, prefix + pname, where)
                if isinstance(found[0], Element):
                    comp, var = found
                    values[(comp.flat, var)] = value(ssp, comp, var, typ, text, unit, where)
                else:
                    sysvals[found] = (typ, text, unit, where)
    return values, sysvals
