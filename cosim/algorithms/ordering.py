"""Stepping orders: the connection graph's order, its cycles, and the check of a given order."""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

__all__ = ["graph_order", "order_problems", "cycle_groups", "feedthrough_links"]


def order_problems(order: Sequence[str] | None, names: Sequence[str]) -> list[str]:
    """What is wrong with a stepping order for slaves ``names`` (empty when it is fine or None).

    An order must name every slave exactly once: a slave listed twice would
    step twice per macro step (its time running ahead of the master's).
    """
    if order is None:
        return []
    order = list(order)
    if not all(isinstance(o, str) for o in order):
        return [f"order must be a list of component names, got {order!r}"]
    p = []
    twice = sorted({o for o in order if order.count(o) > 1})
    unknown = [o for o in order if o not in names]
    missing = [n for n in names if n not in order]
    if twice:
        p.append(f"order lists {twice} more than once; each component steps once per macro step, "
                 "so list each exactly once")
    if unknown:
        p.append(f"order names unknown component(s) {unknown}; components are: {', '.join(names)}")
    if missing:
        p.append(f"order must list every component; missing {missing}")
    return p


def graph_order(names: Sequence[str], links: Iterable) -> list[str]:
    """A Gauss-Seidel order from the connection graph.

    Kahn's topological sort of "source feeds target"; when only cycles remain,
    the slave with the fewest not-yet-updated sources goes next (ties by
    declaration order), which breaks each feedback loop once.

    Parameters
    ----------
    names : sequence of str
        The slaves, in declaration order.
    links : iterable
        Objects with ``source`` and ``target`` slave names
        (:class:`cosim.core.execution.Link`); links naming other slaves are ignored.

    Returns
    -------
    list of str
        A permutation of ``names``.
    """
    deps: dict[str, set[str]] = {n: set() for n in names}
    for link in links:
        if link.source != link.target and link.target in deps and link.source in deps:
            deps[link.target].add(link.source)
    done: list[str] = []
    done_set: set[str] = set()
    left = list(names)
    while left:
        ready = [n for n in left if deps[n] <= done_set]
        nxt = ready[0] if ready else min(left, key=lambda n: (len(deps[n] - done_set), left.index(n)))
        done.append(nxt)
        done_set.add(nxt)
        left.remove(nxt)
    return done


def cycle_groups(names: Sequence[str], links: Iterable) -> list[list[str]]:
    """The slaves grouped by the cycles of the connection graph, sources first.

    Each group is a strongly connected component of "source feeds target": a
    cycle's members together (with every slave on a path from one of them back
    to it), any other slave alone. Groups come in an order where every source
    of a group is in the group or before it; ties (and the members inside a
    group) keep the order of :func:`graph_order`, so an acyclic graph gives
    :func:`graph_order`'s order one slave per group.

    Parameters
    ----------
    names : sequence of str
        The slaves, in declaration order.
    links : iterable
        Objects with ``source`` and ``target`` slave names; links naming other
        slaves, and a slave's links to itself, are ignored.

    Returns
    -------
    list of list of str
        The groups; together a permutation of ``names``.
    """
    links = list(links)
    order = graph_order(names, links)
    feeds: dict[str, set[str]] = {n: set() for n in names}
    for link in links:
        if link.source != link.target and link.source in feeds and link.target in feeds:
            feeds[link.source].add(link.target)
    reach = {n: _reachable(n, feeds) for n in names}
    group_of: dict[str, tuple[str, ...]] = {}
    for n in order:
        if n not in group_of:
            members = tuple(m for m in order if m == n or (m in reach[n] and n in reach[m]))
            for m in members:
                group_of[m] = members
    groups = list(dict.fromkeys(group_of[n] for n in order))
    sources = {g: {s for s in names for m in g if m in feeds[s] and s not in g} for g in groups}
    out: list[list[str]] = []
    placed: set[str] = set()
    while groups:  # Kahn's sort of the groups (their graph has no cycle), ties in graph order
        g = next(g for g in groups if sources[g] <= placed)
        groups.remove(g)
        out.append(list(g))
        placed.update(g)
    return out


def _reachable(start: str, feeds: dict[str, set[str]]) -> set[str]:
    """The slaves reachable from ``start`` along one link or more (``start`` itself only through a cycle)."""
    seen: set[str] = set()
    stack = list(feeds[start])
    while stack:
        n = stack.pop()
        if n not in seen:
            seen.add(n)
            stack.extend(feeds[n])
    return seen


def feedthrough_links(slaves: Mapping[str, Any], links: Iterable) -> list:
    """The links whose source outputs depend directly on inputs of the source that links feed.

    Parameters
    ----------
    slaves : mapping of str to Slave
        The slaves by name (``direct_inputs``: an FMU answers from its model structure, None
        meaning every input).
    links : iterable
        Objects with ``source``, ``source_scalars``, ``target`` and ``target_scalars``
        (:class:`cosim.core.exchange.Link`).

    Returns
    -------
    list
        Those links, in order: the source's values there change when its connected inputs move,
        so those inputs must move before the link is read. A link from an output that depends on
        no connected input (a state, or unconnected inputs only) is left out: its order does not
        matter.
    """
    links = list(links)
    fed: dict[str, set[str]] = {}
    for link in links:
        fed.setdefault(link.target, set()).update(link.target_scalars)
    out = []
    for link in links:
        moved = fed.get(link.source, set())
        for y in link.source_scalars:
            d = slaves[link.source].direct_inputs(y)
            if moved and (d is None or moved & set(d)):
                out.append(link)
                break
    return out
