"""Stepping orders: the connection graph's order and the check of a given order."""

from __future__ import annotations

from typing import Iterable, Sequence

__all__ = ["graph_order", "order_problems"]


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
