"""A component of an SSD with its FMU: the FMU taken out of the archive, its variables, and the
component's connectors checked against them (names, kinds, types, units)."""

from __future__ import annotations

import posixpath
from typing import Any

from cosim.slaves.me import interfaces
from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.elements import Element
from cosim.system.ssp.schema import COSIM_NS, FMU_MIME, SSD_NAME, annotation
from cosim.system.ssp.units import base_unit, unit_text

__all__ = ["CONNECTOR_KINDS", "load_component", "variable_unit", "ssp_type"]

#: The causalities of the FMU variable each connector kind may name.
CONNECTOR_KINDS = {"input": ("input",), "output": ("output",), "parameter": ("parameter", "input"),
                   "calculatedParameter": ("calculatedParameter",)}


def variable_unit(v: Any) -> str | None:
    """An fmpy variable's unit: its own, else its declared type's.

    Parameters
    ----------
    v : fmpy ModelVariable
        The variable.

    Returns
    -------
    str or None
        The unit's name.
    """
    return v.unit or (getattr(v.declaredType, "unit", None) if v.declaredType is not None else None)


def ssp_type(v: Any) -> str:
    """The SSP 1.0 type (``ssc:Real``, ``ssc:Integer``, ...) of an fmpy variable's values.

    SSP 1.0 knows the FMI 2.0 types Real, Integer, Boolean, String and Enumeration (and
    Binary); an FMI 3.0 variable maps onto them as our FMI 3 import reads it
    (:data:`cosim.slaves.fmi3.FMI3_KIND`): ``Float32``/``Float64`` are Real, ``Int8`` ..
    ``UInt64`` are Integer.

    Parameters
    ----------
    v : fmpy ModelVariable
        The variable (FMI 2.0 or 3.0).

    Returns
    -------
    str
        The SSP type name.
    """
    from cosim.slaves.fmi3 import FMI3_KIND

    return FMI3_KIND.get(v.type, v.type)


def load_component(ssp: SSPArchive, el: Element, units: dict[str, tuple[int, tuple]]) -> None:
    """Extract a component's FMU, read its variables, check the connectors against them.

    Parameters
    ----------
    ssp : SSPArchive
        The archive.
    el : Element
        The component; its ``fmu``, ``source``, ``variables``, ``enum_items`` and ``annotation``
        are set.
    units : dict
        The SSD's units: ``(line, base_unit tuple)`` by name; the FMU's must agree.

    Raises
    ------
    SSPError
        The component is not an FMU in the archive with the interface its ``implementation``
        names, or a connector or unit does not match the FMU.
    """
    node = el.node
    where = f"{SSD_NAME} line {el.line}: {el.label}"
    typ = node.get("type", FMU_MIME)
    if typ != FMU_MIME:
        ssp.fail(f"{where}: type {typ!r} is not supported; only FMUs ({FMU_MIME})")
    impl = node.get("implementation", "any")
    if impl not in IMPLEMENTATIONS:
        ssp.fail(f"{where}: implementation {impl!r} is not supported; expected one of "
                 f"{', '.join(map(repr, IMPLEMENTATIONS))}")
    el.interface = IMPLEMENTATIONS[impl]
    src = node.get("source")
    arc = ssp.resolve(src, f"{where}: source")
    if arc not in ssp.entries:
        fmus = [n for n in ssp.entries if n.lower().endswith(".fmu")]
        ssp.fail(f"{where}: source {src!r} is not in the archive; its FMUs are: {', '.join(fmus) or '(none)'}")
    el.fmu, md = ssp.fmu(arc, where)
    if el.interface is not None and el.interface not in interfaces(el.fmu):
        ssp.fail(f"{where}: implementation {impl!r} but {posixpath.basename(arc)} has no "
                 f"{impl} interface (it has: {', '.join(sorted(interfaces(el.fmu))) or 'none'})")
    el.source = arc
    el.variables = {v.name: v for v in md.modelVariables}
    for u in md.unitDefinitions or []:
        el.unit_defs[u.name] = base_unit(u.baseUnit)
        if u.name in units:
            line, ours = units[u.name]
            theirs = base_unit(u.baseUnit)
            if ours != theirs:
                ssp.fail(f"{SSD_NAME} line {line}: unit {u.name!r} is {unit_text(ours)} here but "
                         f"{unit_text(theirs)} in {posixpath.basename(arc)} of {el.label} "
                         "(unit conversions are not supported)")
    for t in md.typeDefinitions or []:
        if getattr(t, "items", None):
            el.enum_items[t.name] = {it.name: int(it.value) for it in t.items}
    for c in el.connectors.values():
        cw = f"{SSD_NAME} line {c.line}: connector {c.name!r} of {el.label}"
        v = el.variables.get(c.name)
        if v is None:
            near = [n for n, x in el.variables.items() if x.causality in ("input", "output", "parameter")]
            shown = ", ".join(near[:30]) + (" ..." if len(near) > 30 else "")
            ssp.fail(f"{cw}: {posixpath.basename(arc)} has no variable {c.name!r}; its variables are: {shown}")
        if c.kind == "inout":
            ssp.fail(f"{cw}: kind 'inout' is not supported")
        if v.causality not in CONNECTOR_KINDS.get(c.kind, ()):
            ssp.fail(f"{cw}: kind {c.kind!r} but the FMU variable is {v.causality!r}")
        if c.type is not None and c.type != ssp_type(v):
            shown = v.type if ssp_type(v) == v.type else f"{v.type} (SSP {ssp_type(v)})"
            ssp.fail(f"{cw}: declared {c.type} but the FMU variable is {shown}")
        unit = variable_unit(v)
        if c.unit and unit and c.unit != unit:
            ssp.fail(f"{cw}: unit {c.unit!r} but the FMU variable's unit is {unit!r} "
                     "(unit conversions are not supported)")
    el.annotation = annotation(node)
    el.solver = solver_options(ssp, el, where)


#: SSP's ``implementation`` of a component and the member's ``interface`` it gives
IMPLEMENTATIONS: dict[str, str | None] = {"any": None, "CoSimulation": "co-simulation",
                                          "ModelExchange": "model-exchange"}
#: the solver options in our annotation's ``cosim:Solver`` element, by type (the rest are names)
_SOLVER_NUMBERS = {"rtol": float, "atol": float, "max_step": float, "root_tolerance": float,
                   "max_event_iterations": int, "max_events": int}


def solver_options(ssp: SSPArchive, el: Element, where: str) -> dict[str, Any] | None:
    """A model-exchange component's solver options: the attributes of the ``cosim:Solver``
    element in our annotation (written by :func:`cosim.system.ssp.writer.write_ssp`), numbers
    converted; None without one. The options themselves are checked when the member opens.

    Raises
    ------
    SSPError
        An option that is no number where one is expected, or a ``cosim:Solver`` on a
        co-simulation component.
    """
    a = el.annotation
    node = a.find(f"{{{COSIM_NS}}}Solver") if a is not None else None
    if node is None:
        return None
    if el.interface != "model-exchange":
        ssp.fail(f"{SSD_NAME} line {node.sourceline}: {el.label}: solver options for a component that is "
                 "not implementation='ModelExchange'")
    out: dict[str, Any] = {}
    for k, v in node.attrib.items():
        conv = _SOLVER_NUMBERS.get(k)
        try:
            out[k] = conv(v) if conv is not None else v
        except ValueError:
            ssp.fail(f"{SSD_NAME} line {node.sourceline}: {el.label}: solver option {k} = {v!r} is not "
                     f"{'an integer' if conv is int else 'a number'}")
    return out
