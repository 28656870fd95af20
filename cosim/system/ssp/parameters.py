"""Parameter bindings of an SSD: the parameter sets (``.ssv`` files or inline) with their parameter
mappings, what each name means below the element bound, and each text value as its FMU
variable's type and unit."""

from __future__ import annotations

import math
import posixpath
from typing import Any

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.components import ssp_type, variable_unit
from cosim.system.ssp.elements import Element, levels
from cosim.system.ssp.mapping import MappingEntry, map_parameters, read_mapping
from cosim.system.ssp.schema import SSD_NAME, SSV_MIME, parse_xml, q, type_of
from cosim.system.ssp.ssp2 import check, problem_line
from cosim.system.ssp.units import base_unit, unit_text

__all__ = ["parameter_sets", "target", "value", "bound_value", "bound_values", "convert_unit"]

#: One parameter of a set: ``(name, type, text value, unit, line, unit definitions, mapping entry)``.
_Param = tuple[str, str, Any, "str | None", int, dict, "MappingEntry | None"]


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
        ``(prefix, [(name, type, text value, unit, line, unit definitions, mapping entry)], file
        label)`` per binding, each set valid against the SSP 1.0 or 2.0 schema, its parameters
        as its mapping (:mod:`~cosim.system.ssp.mapping`) applies them.
    """
    out = []
    where = f"{SSD_NAME} line {el.line}: {el.label}"
    for b in el.node.findall(f"{q('ssd', 'ParameterBindings')}/{q('ssd', 'ParameterBinding')}"):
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
        problem = problem_line(check(pset, what))
        if problem:
            ssp.fail(problem)
        entries = read_mapping(ssp, b, where)
        units = {u.get("name"): base_unit(u.find(q("ssc", "BaseUnit")))
                 for u in pset.findall(f"{q('ssv', 'Units')}/{q('ssc', 'Unit')}")}
        params = []
        for p in pset.findall(f"{q('ssv', 'Parameters')}/{q('ssv', 'Parameter')}"):
            t, te = type_of(p, "ssv")
            params.append((p.get("name"), t, te.get("value"), te.get("unit"), p.sourceline, units))
        out.append((b.get("prefix", ""), map_parameters(ssp, params, entries, what), what))
    return out


def value(ssp: SSPArchive, el: Element, var: str, typ: str, text: str, unit: str | None, where: str,
          units: dict | None = None, convert: bool = True) -> Any:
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
    units : dict, optional
        Unit definitions (:func:`~cosim.system.ssp.units.base_unit` tuples by name) of the set
        and the SSD; the component's FMU's are used too.
    convert : bool
        Convert a Real value in another unit than the variable's (:func:`convert_unit`); False
        (``suppressUnitConversion``): the value is taken as it is.

    Returns
    -------
    float, int, bool or str
        The value (an Enumeration item's integer).

    Raises
    ------
    SSPError
        Another type than the variable's, a unit that cannot be converted, or text that does not
        parse.
    """
    v = el.variables[var]
    vtype = ssp_type(v)  # an FMI 3 Float64 takes a Real, an Int32 an Integer
    ok = typ == vtype or {typ, vtype} <= {"Integer", "Enumeration"}
    if not ok:
        ssp.fail(f"{where}: {typ} value for {el.label} variable {var!r}, which is {v.type}")
    vunit = variable_unit(v)
    other_unit = bool(convert and unit and vunit and unit != vunit)
    if other_unit and typ != "Real":
        ssp.fail(f"{where}: {typ} value in {unit!r} for {var!r} in {vunit!r} (units convert Real values only)")
    try:
        if typ == "Real":
            x = float(text)
            if not other_unit:
                return x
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
    if typ == "Real":  # in another unit than the variable's (an SSPError is a ValueError: not in the try)
        return convert_unit(ssp, x, unit or "", vunit or "", {**el.unit_defs, **(units or {})}, where)
    ssp.fail(f"{where}: {typ} parameters are not supported")


def convert_unit(ssp: SSPArchive, x: float, unit: str, to: str, defs: dict, where: str) -> float:
    """``x`` in ``unit`` as a value in ``to``, through their SI definitions (``si = factor * x + offset``).

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    x : float
        The value.
    unit, to : str
        Its unit and the target's.
    defs : dict
        :func:`~cosim.system.ssp.units.base_unit` tuples by unit name.
    where : str
        The file, line and parameter, for the messages.

    Returns
    -------
    float
        ``(factor_u * x + offset_u - offset_to) / factor_to``.

    Raises
    ------
    SSPError
        A unit without definition, units of different dimensions, or a result that is not finite.
    """
    for u in (unit, to):
        if u not in defs:
            ssp.fail(f"{where}: value in {unit!r} for a variable in {to!r}, and no definition of unit {u!r} "
                     "(in the SSD, the parameter set or the FMU) to convert it")
    a, b = defs[unit], defs[to]
    if a[:-2] != b[:-2]:
        ssp.fail(f"{where}: value in {unit!r} ({unit_text(a)}) cannot be converted to {to!r} ({unit_text(b)})")
    y = (a[-2] * x + a[-1] - b[-1]) / b[-2]
    if not math.isfinite(y):
        ssp.fail(f"{where}: {x!r} {unit} is {y!r} {to}, not finite")
    return y


def bound_value(ssp: SSPArchive, el: Element, var: str, typ: str, text: str, unit: str | None, where: str,
                units: dict, entry: MappingEntry | None) -> Any:
    """A bound parameter's value: :func:`value`, then its mapping entry's transformation.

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
    units : dict
        Unit definitions of the set and the SSD.
    entry : MappingEntry or None
        The parameter's mapping entry.

    Returns
    -------
    float, int, bool or str
        The value to set.
    """
    if entry is None:
        return value(ssp, el, var, typ, text, unit, where, units)
    if entry.kind == "EnumerationMappingTransformation" and typ == "Enumeration":  # a table of item names
        text = entry.apply(text, typ, ssp.fail)
        return value(ssp, el, var, typ, text, unit, where, units, not entry.suppress_units)
    x = value(ssp, el, var, typ, text, unit, where, units, not entry.suppress_units)
    return entry.apply(x, ssp_type(el.variables[var]) if typ != "Enumeration" else typ, ssp.fail)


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


def bound_values(ssp: SSPArchive, top: Element, units: dict | None = None) -> tuple[dict[tuple[str, str], Any], dict]:
    """Every value the parameter bindings give, deeper bindings first, so higher levels take
    precedence (SSP 1.0, ParameterBinding).

    Parameters
    ----------
    ssp : SSPArchive
        The archive.
    top : Element
        The top system (its components loaded).
    units : dict, optional
        The SSD's unit definitions (:func:`~cosim.system.ssp.units.base_unit` tuples by name).

    Returns
    -------
    tuple
        ``{(component flat name, variable): value}``, and ``{(system path, connector): (type,
        text, unit, where, unit definitions, mapping entry)}`` for values bound on system
        connectors (given on to the component connectors those drive, :func:`bound_value`).
    """
    values: dict[tuple[str, str], Any] = {}
    sysvals: dict[tuple[tuple[str, ...], str], Any] = {}
    for e in sorted(levels(top), key=lambda e: -len(e.path)):
        for prefix, params, what in parameter_sets(ssp, e):
            for pname, typ, text, unit, line, set_units, entry in params:
                where = f"{what} line {line}: parameter {prefix + pname!r}"
                found = target(ssp, e, prefix + pname, where)
                defs = {**(units or {}), **set_units}
                if isinstance(found[0], Element):
                    comp, var = found
                    values[(comp.flat, var)] = bound_value(ssp, comp, var, typ, text, unit, where, defs, entry)
                else:
                    sysvals[found] = (typ, text, unit, where, defs, entry)
    return values, sysvals
