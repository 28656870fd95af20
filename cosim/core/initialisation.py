"""Initialisation of a run: in which order slaves leave Initialization Mode and from which inputs.

Two ways, chosen by :class:`Initialization` (``System(initialization=...)``, a
system file's ``[initialization]`` table, ``--set initialization.KEY=VALUE``):

``cycles = "sequential"`` (the default)
    Slaves leave initialisation one after another in the connection graph's
    order (:func:`~cosim.algorithms.ordering.graph_order`), each after its
    connected inputs were set from the outputs of those already initialised.
    In a cycle of connections the first member to leave keeps the start values
    of the inputs fed by the others.

``cycles = "sweep"``
    Every slave is in Initialization Mode; the groups of
    :func:`~cosim.algorithms.ordering.cycle_groups` are initialised in order. A
    slave outside every cycle takes its inputs from the slaves before it and
    leaves, as above. The members of a cycle stay in Initialization Mode while
    their inputs are swept to a fixed point: in graph order, every link into a
    member moves the current Initialization Mode outputs of its source
    (:meth:`~cosim.slaves.base.Slave.initial_reader`: FMI 2.0 section 3.2.3,
    FMI 3.0 Initialization Mode, outputs read after inputs are set reflect
    them), and the sweep repeats until no link's values changed by more than
    ``tolerance`` relative to their size (the infinity norm of the link's
    values), at most ``max_sweeps`` times; then the members leave in order.
    A slave whose outputs do not follow its inputs in Initialization Mode (a
    foreign FMU computing them only on leaving) moves the same values twice:
    the sweep stops after its second pass. A sweep that does not converge is a
    :class:`~cosim.errors.ConfigurationError` naming the cycle and its worst
    link (``on_nonconvergence = "error"``), or a ``RuntimeWarning`` with the
    same line and the run starting from the last sweep (``"warn"``).

What a sweep did is in ``RunResult.stats["initialization"]``: per cycle, its
members, the sweeps made and whether they converged.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from components.errors import CosimError

from cosim.algorithms.ordering import cycle_groups, graph_order
from cosim.core.exchange import Exchange, Link, converted
from cosim.errors import ConfigurationError
from cosim.slaves.base import Slave

__all__ = ["Initialization", "CYCLES", "initialise", "initialization_problems"]

#: The values of :attr:`Initialization.cycles`.
CYCLES = ("sequential", "sweep")
_ON_NONCONVERGENCE = ("error", "warn")


@dataclass(frozen=True)
class Initialization:
    """How a run initialises its slaves (see the module docstring).

    Parameters
    ----------
    cycles : {'sequential', 'sweep'}
        ``"sequential"`` (default: results as before this option existed, bit
        for bit) or ``"sweep"`` (a fixed point of every cycle's inputs in
        Initialization Mode).
    tolerance : float
        A sweep has converged when every link's values changed by at most this
        much relative to their size (infinity norms). Default 1e-12.
    max_sweeps : int
        Sweeps per cycle at most (default 50).
    on_nonconvergence : {'error', 'warn'}
        A cycle that has not converged after ``max_sweeps``: a
        :class:`~cosim.errors.ConfigurationError` (default), or a
        ``RuntimeWarning`` and the run starts from the last sweep.
    """

    cycles: str = "sequential"
    tolerance: float = 1e-12
    max_sweeps: int = 50
    on_nonconvergence: str = "error"

    @classmethod
    def of(cls, value: "Initialization | Mapping[str, Any] | None") -> "Initialization":
        """The options from an :class:`Initialization`, a mapping of its fields (a system file's
        ``[initialization]`` table) or None (the defaults).

        Raises
        ------
        ConfigurationError
            Unknown keys or bad values, every one in the message.
        """
        if value is None:
            return cls()
        if isinstance(value, Initialization):
            opts = value
        elif isinstance(value, Mapping):
            known = ("cycles", "tolerance", "max_sweeps", "on_nonconvergence")
            unknown = [k for k in value if k not in known]
            if unknown:
                raise ConfigurationError([f"initialization: unknown option(s) {', '.join(map(repr, unknown))}; "
                                          f"options are {', '.join(known)}"])
            opts = cls.__new__(cls)
            for k in known:  # unchecked values: problems() names every bad one
                object.__setattr__(opts, k, value.get(k, getattr(cls, k)))
        else:
            raise ConfigurationError([f"initialization must be a table of options (cycles, tolerance, max_sweeps, "
                                      f"on_nonconvergence) or an Initialization, got {type(value).__name__}"])
        problems = opts.problems()
        if problems:
            raise ConfigurationError(problems)
        return opts

    def problems(self) -> list[str]:
        """What is wrong with these options (empty: nothing), one line each."""
        p = []
        if self.cycles not in CYCLES:
            p.append(f"initialization.cycles = {self.cycles!r}: expected one of {', '.join(map(repr, CYCLES))}")
        tol = self.tolerance
        if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not (math.isfinite(tol) and tol > 0):
            p.append(f"initialization.tolerance = {tol!r}: expected a finite number > 0")
        n = self.max_sweeps
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 2:
            p.append(f"initialization.max_sweeps = {n!r}: expected an integer >= 2 (the second sweep "
                     "checks the first)")
        if self.on_nonconvergence not in _ON_NONCONVERGENCE:
            p.append(f"initialization.on_nonconvergence = {self.on_nonconvergence!r}: expected one of "
                     f"{', '.join(map(repr, _ON_NONCONVERGENCE))}")
        return p


def initialization_problems(value: Any) -> list[str]:
    """What :meth:`Initialization.of` would refuse in ``value`` (empty: nothing), one line each."""
    try:
        Initialization.of(value)
    except ConfigurationError as exc:
        return exc.problems
    return []


def initialise(slaves: Mapping[str, Slave], links: Sequence[Link], exchange: Exchange, names: Sequence[str],
               options: Initialization, stats: dict[str, Any]) -> list[str]:
    """Initialise slaves ``names`` (all in Initialization Mode) as ``options`` say; the problems found.

    Parameters
    ----------
    slaves : mapping of str to Slave
    links : sequence of Link
        The run's links (unmerged).
    exchange : Exchange
        Its initial transfers move the inputs of the slaves initialised one by one.
    names : sequence of str
        The slaves to initialise, in declaration order (they entered Initialization Mode).
    options : Initialization
    stats : dict
        ``stats["initialization"]`` is set to what the sweeps did (cycles = "sweep" only).

    Returns
    -------
    list of str
        One line per slave that failed to initialise, or the line of a cycle
        that did not converge (``on_nonconvergence = "error"``); empty when all went well.
    """
    done: set[str] = set()
    problems: list[str] = []

    def leave(name: str) -> None:
        try:
            for move in exchange.initial_transfers(name):
                move(done)
            slaves[name].exit_initialization()
            done.add(name)
        except CosimError as exc:
            problems.append(str(exc))

    if options.cycles == "sequential":
        for name in graph_order(names, links):
            leave(name)
        return problems
    report: list[dict[str, Any]] = []
    stats["initialization"] = {"cycles": report}
    for group in cycle_groups(names, links):
        if len(group) == 1:
            leave(group[0])
            continue
        try:
            sweep = _Sweep(slaves, [link for link in links if link.target in group], group, options)
            n, worst = sweep.run()
        except CosimError as exc:
            problems.append(str(exc))
            continue
        converged = worst is None
        report.append({"members": list(group), "sweeps": n, "converged": converged})
        if not converged:
            line = (f"initialisation of the cycle of {', '.join(group)} did not converge in {n} "
                    f"sweeps: {worst}; raise initialization.max_sweeps or tolerance, or set "
                    "initialization.cycles = 'sequential'")
            if options.on_nonconvergence == "error":
                problems.append(line)
                continue
            warnings.warn(line, RuntimeWarning, stacklevel=2)
        for name in group:
            try:
                slaves[name].exit_initialization()
                done.add(name)
            except CosimError as exc:
                problems.append(str(exc))
    return problems


@dataclass
class _Move:
    """One link into a cycle member, as the sweep moves it: read the source in Initialization Mode, write."""

    link: Link
    read: Callable[[], Any]
    write: Callable[[Any], None]
    last: Any = None
    change: float = field(default=math.inf)  # relative change of the last move

    def __call__(self) -> None:
        v = self.read()
        self.write(v)
        if self.link.text:
            self.change = 0.0 if self.last is not None and list(v) == list(self.last) else math.inf
        else:
            v = np.array(v, dtype=float)  # a copy: the reader's array may be its own buffer
            self.change = math.inf if self.last is None else _relative_change(v, self.last)
        self.last = v


def _relative_change(new: np.ndarray, old: np.ndarray) -> float:
    """``|new - old|_inf / max(|new|_inf, |old|_inf)``; 0 when both are equal (zero included), inf for NaN."""
    if np.array_equal(new, old):
        return 0.0
    diff = float(np.abs(new - old).max())
    scale = max(float(np.abs(new).max()), float(np.abs(old).max()))
    return diff / scale if math.isfinite(diff) and scale > 0.0 else math.inf


class _Sweep:
    """The fixed-point sweep of one cycle's inputs (members ``group``, in graph order)."""

    def __init__(self, slaves: Mapping[str, Slave], links: Sequence[Link], group: Sequence[str],
                 options: Initialization) -> None:
        self.options = options
        self.moves: list[_Move] = []
        for name in group:  # in the members' order, each member's links in the system's order
            for link in links:
                if link.target != name:
                    continue
                src, dst = slaves[link.source], slaves[name]
                if link.text:
                    read: Callable[[], Any] = src.text_reader(link.source_scalars)
                    write: Callable[[Any], None] = dst.text_writer(link.target_scalars)
                else:
                    read = src.initial_reader(link.source_scalars)
                    write = converted(dst.writer(link.target_scalars), link.convert)
                self.moves.append(_Move(link, read, write))

    def run(self) -> tuple[int, str | None]:
        """Sweep until converged or ``max_sweeps``: ``(sweeps made, None or the worst link's line)``."""
        tol = float(self.options.tolerance)
        for n in range(1, int(self.options.max_sweeps) + 1):
            for move in self.moves:
                move()
            if n > 1 and all(m.change <= tol for m in self.moves):
                return n, None
        worst = max(self.moves, key=lambda m: m.change)
        link = worst.link
        what = f"{link.source}.{_names(link.source_scalars)} -> {link.target}.{_names(link.target_scalars)}"
        return n, f"worst link {what}, relative change {worst.change:.3g} > tolerance {tol:.3g}"


def _names(scalars: Sequence[str]) -> str:
    """A link's scalars for a message: the port when they are one port's elements, else the first and a count."""
    bases = {s.split("[")[0] for s in scalars}
    if len(bases) == 1:
        return next(iter(bases))
    return f"{scalars[0]} (+{len(scalars) - 1})"
