"""Units of SSP archives: the SI base-unit exponents of ``ssc:Unit`` (and of the FMUs' unit
definitions), compared on import and written on export. Unit conversions are not supported:
two definitions of one unit name must agree."""

from __future__ import annotations

from typing import Any, Callable, Mapping

from cosim.system.ssp.schema import format_double, q

__all__ = ["BASE_UNITS", "base_unit", "unit_text", "unit_elements"]

#: The SI base units of ``ssc:BaseUnit`` (and FMI's ``BaseUnit``), in the order of :func:`base_unit`.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def base_unit(b: Any) -> tuple:
    """Exponents, factor and offset of an ``ssc:BaseUnit`` element or an fmpy ``BaseUnit``.

    Parameters
    ----------
    b : lxml element, fmpy BaseUnit or None
        The definition (None: dimensionless).

    Returns
    -------
    tuple
        One exponent per :data:`BASE_UNITS`, then ``factor`` and ``offset``.
    """
    if b is None:
        return (0,) * len(BASE_UNITS) + (1.0, 0.0)
    get = b.get if hasattr(b, "get") else (lambda k, d=None: getattr(b, k, d))
    return tuple(int(get(k, 0) or 0) for k in BASE_UNITS) + (float(get("factor", 1.0) or 1.0),
                                                             float(get("offset", 0.0) or 0.0))


def unit_text(u: tuple) -> str:
    """A :func:`base_unit` tuple for a message (``"K^1 + 273.15"``).

    Parameters
    ----------
    u : tuple
        From :func:`base_unit`.

    Returns
    -------
    str
        The non-zero exponents, then the factor and offset where they are not 1 and 0.
    """
    dims = " ".join(f"{k}^{e}" for k, e in zip(BASE_UNITS, u) if e) or "1"
    return dims + (f" x {u[-2]:g}" if u[-2] != 1.0 else "") + (f" + {u[-1]:g}" if u[-1] != 0.0 else "")


def unit_elements(parent: Any, used: set[str], defs: Mapping[str, Any], S: Callable[..., Any]) -> None:
    """Write ``ssc:Unit`` elements for the used units the FMUs define.

    Parameters
    ----------
    parent : lxml element
        An (empty) ``Units`` element; removed again when no unit goes into it.
    used : set of str
        The unit names the file uses.
    defs : mapping
        fmpy ``Unit`` definitions by name (of every FMU of the archive).
    S : callable
        ``lxml.etree.SubElement``.
    """
    for u in sorted(x for x in used if x in defs):
        un = S(parent, q("ssc", "Unit"), name=u)
        bu = S(un, q("ssc", "BaseUnit"))
        b = defs[u].baseUnit
        for k in BASE_UNITS:
            val = getattr(b, k, 0) if b is not None else 0
            if val:
                bu.set(k, str(int(val)))
        if b is not None and getattr(b, "factor", 1.0) not in (None, 1.0):
            bu.set("factor", format_double(float(b.factor)))
        if b is not None and getattr(b, "offset", 0.0) not in (None, 0.0):
            bu.set("offset", format_double(float(b.offset)))
    if not len(parent):
        parent.getparent().remove(parent)
