"""Connections: connection ends parsed and checked, links made, algebraic loops found."""

from __future__ import annotations

import re
from typing import Any, Mapping, Sequence

from components.base import split_element
from components.errors import CosimError
from components.units import parse_unit

from cosim.core.exchange import Link
from cosim.slaves.base import Slave

__all__ = ["resolve_connections", "parse_ref", "algebraic_loops", "CONVERSIONS", "unused_input_problems"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
#: ``convert`` values of a connection and the input type each gives.
CONVERSIONS = {"real": "Real", "integer": "Integer", "boolean": "Boolean"}
_NUMERIC = ("Real", "Integer", "Boolean", "Enumeration")


def parse_ref(ref: str, slaves: Mapping[str, Slave], want: str) -> tuple[Any, list[str]] | str:
    """``((component, port info, scalars), scalars)`` of a connection end, or the problem with it as text."""
    comp, _, rest = ref.strip().partition(".") if isinstance(ref, str) else ("", "", "")
    port, idx = split_element(rest)
    if not (comp.isidentifier() and _NAME.match(port)):
        return f"connection end {ref!r}: expected 'component.port' or 'component.port[i]'"
    if comp not in slaves:
        return f"connection end {ref!r}: no component {comp!r}; components are: {', '.join(slaves)}"
    s = slaves[comp]
    if port not in s.ports:
        if rest in s.ports:  # irregular element names
            port, idx = rest, None
        else:
            same = [n for n, pi in s.ports.items() if pi.causality == want]
            return (f"connection end {ref!r}: {comp} has no port {port!r}; its {want}s are: "
                    f"{', '.join(same) or '(none)'}")
    pi = s.ports[port]
    if pi.causality != want:
        role = "source" if want == "output" else "target"
        return f"connection {role} {ref!r} is {'an' if pi.causality[0] in 'aeiou' else 'a'} {pi.causality}, expected an {want}"
    if idx is not None:
        i = idx
        if pi.size is None or not 1 <= i <= pi.size:
            return f"connection end {ref!r}: element [{i}] out of range for port {port} of size {pi.size or 1}"
        return (comp, pi, [pi.scalars[i - 1]]), [pi.scalars[i - 1]]
    return (comp, pi, list(pi.scalars)), list(pi.scalars)

def resolve_connections(connections: Sequence[Any], slaves: Mapping[str, Slave]) -> tuple[list[Link], list[str]]:
    """The links of a system's connections and every problem with them (names, causality, sizes,
    types and conversions, units, one source per input)."""
    problems: list[str] = []
    links = []
    driven: dict[tuple[str, str], str] = {}
    for c in connections:
        src = parse_ref(c.source, slaves, "output")
        dst = parse_ref(c.target, slaves, "input")
        bad = [x for x in (src, dst) if isinstance(x, str)]
        if bad:
            problems.extend(bad)
            continue
        (scomp, spi, sscal), _ = src
        (dcomp, dpi, dscal), _ = dst
        label = f"{c.source} -> {c.target}"
        if len(sscal) != len(dscal):
            problems.append(f"{label}: size mismatch, {len(sscal)} value(s) to {len(dscal)}")
            continue
        if c.convert is not None:
            want = CONVERSIONS.get(c.convert) if isinstance(c.convert, str) else None
            if want is None:
                problems.append(f"{label}: convert = {c.convert!r} is unknown; conversions are: "
                                f"{', '.join(map(repr, CONVERSIONS))}")
                continue
            if spi.type not in _NUMERIC or dpi.type != want and not (want == "Integer" and dpi.type == "Enumeration"):
                problems.append(f"{label}: convert = {c.convert!r} takes a numeric source to a {want} "
                                f"input, not {spi.type} to {dpi.type}")
                continue
        elif spi.type != dpi.type and not ({spi.type, dpi.type} <= {"Integer", "Enumeration"}):
            hint = ""
            if spi.type in _NUMERIC and dpi.type in ("Real", "Integer", "Boolean"):
                hint = f' (ask for a conversion with convert = "{dpi.type.lower()}")'
            problems.append(f"{label}: type mismatch, {spi.type} to {dpi.type}{hint}")
            continue
        if not _units_agree(spi.unit, dpi.unit):
            problems.append(f"{label}: unit mismatch, {spi.unit or 'dimensionless'!s} to {dpi.unit or 'dimensionless'}")
            continue
        for sc in dscal:
            key = (dcomp, sc)
            if key in driven:
                problems.append(f"input {dcomp}.{sc} has two sources: {driven[key]} and {c.source}")
            else:
                driven[key] = c.source
        links.append(Link(scomp, tuple(sscal), dcomp, tuple(dscal),
                          c.convert if c.convert is not None and CONVERSIONS[c.convert] != spi.type else None,
                          spi.type == "String"))
    return links, problems


def algebraic_loops(slaves: dict[str, Slave], links: Sequence[Link]) -> list[str]:
    """Cycles of connections along which every value passes an output that depends directly on the input
    before it: ``a.y -> b.u, b.y -> a.u`` when ``a.y`` depends on ``a.u`` and ``b.y`` on ``b.u``.

    Link ``L`` (into slave ``B``) leads to link ``M`` (out of ``B``) when one of ``M``'s source outputs
    depends directly on one of ``L``'s target inputs. A cycle of that graph is an algebraic loop: an
    equation for the inputs at each communication point that a fixed-step master does not solve.
    One loop is named per strongly connected group of links.

    Returns
    -------
    list of str
        Each loop as ``src -> dst, src -> dst`` text, empty when there is none.
    """
    def span(comp: str, scalars: Sequence[str]) -> str:
        return f"{comp}.{scalars[0]}" + (f"..{scalars[-1]}" if len(scalars) > 1 else "")

    deps: dict[tuple[str, str], frozenset[str] | None] = {}
    nxt: list[list[int]] = []
    for link in links:
        succ = []
        for j, m in enumerate(links):
            if m.source != link.target:
                continue
            for sc in m.source_scalars:
                key = (m.source, sc)
                if key not in deps:
                    deps[key] = slaves[m.source].direct_inputs(sc)
                d = deps[key]
                if d is None or d & set(link.target_scalars):
                    succ.append(j)
                    break
        nxt.append(succ)
    # Tarjan's strongly connected components, iteratively
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on: set[int] = set()
    stack: list[int] = []
    comps: list[list[int]] = []
    counter = 0
    for root in range(len(links)):
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on.add(v)
            if i < len(nxt[v]):
                work.append((v, i + 1))
                w = nxt[v][i]
                if w not in index:
                    work.append((w, 0))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                comps.append(comp)
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
    loops = []
    for comp in comps:
        members = set(comp)
        if len(comp) == 1 and comp[0] not in nxt[comp[0]]:
            continue
        # the shortest cycle through the group's first link (declaration order), breadth first
        start = min(comp)
        parent: dict[int, int] = {}
        frontier, end = [start], None
        while frontier and end is None:
            nxt_frontier = []
            for v in frontier:
                for w in nxt[v]:
                    if w == start:
                        end = v
                        break
                    if w in members and w not in parent:
                        parent[w] = v
                        nxt_frontier.append(w)
                if end is not None:
                    break
            frontier = nxt_frontier
        path = [end]
        while path[-1] != start:
            path.append(parent[path[-1]])
        path.reverse()
        loops.append(", ".join(f"{span(links[k].source, links[k].source_scalars)} -> "
                               f"{span(links[k].target, links[k].target_scalars)}" for k in path))
    return loops


def _units_agree(a: str, b: str) -> bool:
    """Whether two units are compatible. No unit is *not declared* in FMI (not
    "dimensionless"), so a variable without one connects to any unit."""
    if (a or "") == (b or "") or not a or not b:
        return True
    try:
        return parse_unit(a).same_as(parse_unit(b))
    except CosimError:
        return False


def unused_input_problems(links: Sequence[Any], models: Mapping[str, tuple[type, Mapping[str, Any]]]) -> list[str]:
    """One problem per connection into an input its model does not use with its parameters.

    Parameters
    ----------
    links : sequence of Link
        The resolved connections (``target``, ``target_scalars``).
    models : Mapping[str, (type, Mapping)]
        Member name -> its component class and the parameter values the system gives it
        (members that are plain FMUs are absent).

    Returns
    -------
    list of str
        ``"attitude.D is connected, but coupling = 'rigid' ..."`` (see
        :meth:`components.base.Component.unused_inputs`).
    """
    problems = []
    for name, (cls, params) in models.items():
        unused = cls.unused_inputs(params)
        if not unused:
            continue
        hit = {split_element(sc)[0] for link in links if link.target == name for sc in link.target_scalars}
        problems += [f"{name}.{port} is connected, but {why}" for port, why in unused.items() if port in hit]
    return problems
