"""The element tree of an SSD: systems and components with their connectors, as read, and their
names flattened into the component names of a :class:`~cosim.system.system.System`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.schema import SSD_NAME, local_name, q, type_of

__all__ = ["Connector", "Element", "identifier", "element_tree", "components", "levels", "flatten", "unsupported"]


@dataclass
class Connector:
    """An ``ssd:Connector`` of a component or system.

    Parameters
    ----------
    name, kind : str
        Its name and kind (``input``, ``output``, ``parameter``, ...).
    type, unit : str or None
        Its type element and the unit on it, where declared.
    line : int
        Its line in the SSD.
    """

    name: str
    kind: str
    type: str | None
    unit: str | None
    line: int


@dataclass
class Element:
    """A component or a system of the SSD, at ``path`` (names from the top system down).

    Parameters
    ----------
    path : tuple of str
        Its names from below the top system (the top system: ``()``).
    is_system : bool
        A system (children, no FMU) or a component.
    line : int
        Its line in the SSD.
    node : lxml element
        The element.
    connectors : dict
        Its :class:`Connector` by name.
    children : dict
        A system's elements by name.
    flat : str
        A component's name in the :class:`~cosim.system.system.System`.
    fmu : Path or None
        A component's FMU, in the cache.
    source : str
        The FMU's name in the archive.
    variables : dict
        The FMU's fmpy variables by name.
    enum_items : dict
        The FMU's enumeration types: item values by item name.
    annotation : lxml element or None
        Our annotation on the component.
    unit_defs : dict
        The FMU's unit definitions: :func:`~cosim.system.ssp.units.base_unit` tuples by name.
    reference : str or None
        A signal dictionary reference (``ssd:SignalDictionaryReference``): the name of the
        dictionary it uses (resolved by :mod:`~cosim.system.ssp.dictionary`); None for the others.
    interface : str or None
        A component's FMI interface from its ``implementation`` (``"model-exchange"``,
        ``"co-simulation"``; None for ``any``: co-simulation when the FMU has it).
    solver : dict or None
        A model-exchange component's solver options, from our annotation.
    """

    path: tuple[str, ...]
    is_system: bool
    line: int
    node: Any
    connectors: dict[str, Connector] = field(default_factory=dict)
    children: dict[str, "Element"] = field(default_factory=dict)
    flat: str = ""
    fmu: Path | None = None
    source: str = ""  # the FMU's name in the archive
    variables: dict[str, Any] = field(default_factory=dict)
    enum_items: dict[str, dict[str, int]] = field(default_factory=dict)
    annotation: Any = None
    unit_defs: dict[str, tuple] = field(default_factory=dict)
    reference: str | None = None
    interface: str | None = None
    solver: dict[str, Any] | None = None

    @property
    def label(self) -> str:
        """``"component A.B"``, ``"system A"`` or ``"signal dictionary reference A.R"``, for the messages."""
        name = ".".join(self.path) or self.node.get("name")
        kind = "system " if self.is_system else "component " if self.reference is None else \
            "signal dictionary reference "
        return kind + name


def identifier(name: str) -> str:
    """``name`` as a component name of a :class:`~cosim.system.system.System` (a Python identifier).

    Parameters
    ----------
    name : str
        A name of the SSD.

    Returns
    -------
    str
        Characters that cannot be in an identifier become ``_``, and ``_`` goes first where
        needed (``"Lag 1"`` -> ``"Lag_1"``, ``"2nd"`` -> ``"_2nd"``); identifiers stay as they are.
    """
    s = "".join(c if ("a" + c).isidentifier() else "_" for c in name)
    return s if s.isidentifier() else f"_{s}"


def unsupported(ssp: SSPArchive, node: Any, what: str) -> None:
    """Refuse an element this master does not support.

    Parameters
    ----------
    ssp : SSPArchive
        The archive.
    node : lxml element
        The element, named with its line in the message.
    what : str
        What it is (``"connection transformations"``).
    """
    ssp.fail(f"{SSD_NAME} line {node.sourceline}: <{local_name(node.tag)}> is not supported ({what})")


def element_tree(ssp: SSPArchive, node: Any, path: tuple[str, ...], is_system: bool) -> Element:
    """The :class:`Element` of an ``ssd:System`` or ``ssd:Component``, with everything below it.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    node : lxml element
        The element.
    path : tuple of str
        Its names from below the top system.
    is_system : bool
        A system (its elements are read too) or a component.

    Returns
    -------
    Element
        Its connectors and, for a system, its children.
    """
    el = Element(path, is_system, node.sourceline, node)
    for c in node.findall(f"{q('ssd', 'Connectors')}/{q('ssd', 'Connector')}"):
        t, te = type_of(c, "ssc")
        name = c.get("name")
        if name in el.connectors:
            ssp.fail(f"{SSD_NAME} line {c.sourceline}: {el.label} declares connector {name!r} twice")
        el.connectors[name] = Connector(name, c.get("kind"), t, te.get("unit") if te is not None else None,
                                        c.sourceline)
    if not is_system:
        return el
    elements = node.find(q("ssd", "Elements"))
    for child in (elements if elements is not None else []):
        kind = local_name(child.tag)
        name = child.get("name")
        if name in el.children:
            ssp.fail(f"{SSD_NAME} line {child.sourceline}: {el.label} has two elements named {name!r}")
        el.children[name] = element_tree(ssp, child, path + (name,), kind == "System")
        if kind == "SignalDictionaryReference":  # connectors only; resolved into connections
            el.children[name].reference = child.get("dictionary") or ""
    return el


def components(el: Element) -> Iterable[Element]:
    """The components below ``el``, depth first in document order.

    Parameters
    ----------
    el : Element
        A system.

    Yields
    ------
    Element
        Each component (systems and signal dictionary references left out).
    """
    for c in el.children.values():
        if c.is_system:
            yield from components(c)
        elif c.reference is None:
            yield c


def levels(top: Element) -> list[Element]:
    """``top`` and every element below it, systems and components, depth first in document order.

    Parameters
    ----------
    top : Element
        The top system.

    Returns
    -------
    list of Element
        Parents before their children.
    """
    out: list[Element] = []

    def walk(e: Element) -> None:
        out.append(e)
        for ch in e.children.values():
            walk(ch)
    walk(top)
    return out


def flatten(ssp: SSPArchive, comps: list[Element]) -> dict[str, Element]:
    """Give each component its flat name (``B.C`` -> ``B_C``, names made identifiers).

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    comps : list of Element
        Every component.

    Returns
    -------
    dict
        The components by flat name (each one's ``flat`` is set).

    Raises
    ------
    SSPError
        Two components get the same name.
    """
    flat: dict[str, Element] = {}
    for c in comps:
        c.flat = "_".join(identifier(p) for p in c.path)
        if c.flat in flat:
            ssp.fail(f"{SSD_NAME}: components {'.'.join(flat[c.flat].path)!r} and {'.'.join(c.path)!r} "
                     f"both become {c.flat!r}; rename one")
        flat[c.flat] = c
    return flat
