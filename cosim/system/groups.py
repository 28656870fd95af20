"""Groups of model-exchange members in a system, integrated as one (:class:`GroupSpec`).

A system names a group by its members (``System.group("plant", ["a", "b"])``, a system
file's ``[groups.plant]`` table with ``members = ["a", "b"]``): model-exchange FMU members
that are integrated as one system by one solver
(:class:`~cosim.slaves.me_group.MEGroupSlave`) instead of each by its own with its inputs
held over the macro step. The members stay members of the system description: their
parameters, ``--set a.k=v``, their connections and ``order`` and ``record`` name them. When
the system is built (:func:`grouped_system`) each group becomes one member of the master,
named after the group:

* the connections between two members of the group become its inner connections,
  evaluated at every right-hand side; the others name the group's ports ``plant.a.y``;
* its parameters are the members' ``a.k``, its columns ``plant.a.y``;
* its solver options are the group's ``solver`` table, or the one its members give
  (members' tables that differ from one another or from the group's are refused);
* its ``step_multiple``, ``isolate`` are the members' (they must agree); a group of FMUs not
  built by this project runs in a worker process by default, all its FMUs in the one worker.

Every problem is one line naming the group: a member that is not a model-exchange FMU
(a co-simulation FMU or interface, a model, a component object), an unknown member, a member
in two groups, a group of one, mismatched solver tables or step multiples, an inner
connection of one element or with a conversion.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from components.errors import CosimError
from cosim.errors import ArgumentTypeError, ConfigurationError

__all__ = ["GroupSpec", "SystemGroups", "grouped_system", "group_problems"]


@dataclass
class GroupSpec:
    """A group of model-exchange members (module docstring).

    Parameters
    ----------
    name : str
        The group's name: its member name in the master and its columns' prefix.
    members : list of str
        The system's members in the group, in the group's order.
    solver : dict, optional
        The group's solver options (:class:`~cosim.slaves.me_solver.SolverOptions`); None:
        the members' own (which must then agree).
    """

    name: str
    members: list[str]
    solver: dict[str, Any] | None = None


class SystemGroups:
    """What :class:`cosim.system.System` has of groups and of system files (:meth:`from_toml`, :meth:`to_toml`)."""

    name: str
    components: dict[str, Any]
    groups: dict[str, GroupSpec]

    def group(self, name: str, members: Sequence[str], solver: dict[str, Any] | None = None) -> Any:
        """Integrate the model-exchange members ``members`` as one group named ``name`` (:mod:`cosim.system.groups`).

        Parameters
        ----------
        name : str
            The group's name (not a member's).
        members : sequence of str
            Two or more of the system's model-exchange FMU members.
        solver : dict, optional
            The group's solver options; default: its members' ``solver``.

        Returns
        -------
        System
            The system itself. Problems with the group are reported when it is built.

        Raises
        ------
        ArgumentTypeError
            An argument of the wrong type (the message names it).
        """
        if not isinstance(name, str):
            raise ArgumentTypeError(f"System.group: name must be a group name string, got {type(name).__name__} {name!r}")
        if isinstance(members, str) or not isinstance(members, Sequence) or not all(isinstance(m, str) for m in members):
            raise ArgumentTypeError(f"System.group({name!r}): members must be a list of member names, got {members!r}")
        if solver is not None and not isinstance(solver, dict):
            raise ArgumentTypeError(f"System.group({name!r}): solver must be a table of solver options, got {solver!r}")
        if name in self.groups:
            raise ArgumentTypeError(f"System.group: group {name!r} is defined twice")
        self.groups[name] = GroupSpec(name, list(members), None if solver is None else dict(solver))
        return self

    @classmethod
    def from_toml(cls, path: str | Path) -> Any:
        """Read a system file (see ``examples/oscillator.toml`` for the format; :mod:`cosim.system.files`)."""
        from cosim.system.files import system_from_toml

        return system_from_toml(cls, path)

    def to_toml(self, path: str | Path | None = None) -> str:
        """The system as a system file (:func:`cosim.system.tomlout.system_toml`), written to ``path`` if given."""
        from cosim.system.tomlout import system_toml

        text = system_toml(self, Path(path).resolve().parent if path is not None else None)
        if path is not None:
            Path(path).write_text(text)
        return text

    def _build_grouped(self, *args: Any) -> Any:
        """Build the system with each group one member (:func:`grouped_system`)."""
        flat = grouped_system(self)
        try:
            return flat.build(*args)
        finally:
            self.times_note = flat.times_note


def _member_of(groups: dict[str, GroupSpec]) -> dict[str, str]:
    return {m: g.name for g in groups.values() for m in (g.members if isinstance(g.members, list) else [])}


def group_problems(system: Any) -> list[str]:
    """What is wrong with the system's groups, each in one line (module docstring)."""
    p: list[str] = []
    seen: dict[str, str] = {}
    comps = system.components
    for g in system.groups.values():
        where = f"group {g.name!r}"
        if not g.name.isidentifier():
            p.append(f"{where}: the name is not an identifier")
        if g.name in comps:
            p.append(f"{where}: {g.name!r} is a member's name too; give the group a name of its own")
        if len(g.members) < 2:
            p.append(f"{where}: a group of {len(g.members)} ({', '.join(g.members) or 'no member'}) integrates "
                     "nothing together; give two or more members, or no group")
        for m in g.members:
            if m in seen:
                p.append(f"{where}: member {m!r} is in group {seen[m]!r} too" if seen[m] != g.name
                         else f"{where}: member {m!r} is listed twice")
                continue
            seen[m] = g.name
            spec = comps.get(m)
            if spec is None:
                p.append(f"{where}: no member {m!r}; the members are: {', '.join(comps)}")
            elif spec.fmu is None:
                what = f"the model {spec.model!r}" if spec.model is not None else "a component object"
                p.append(f"{where}: member {m!r} is {what}; a group holds model-exchange FMU files ('fmu')")
            elif spec.interface == "co-simulation":
                p.append(f"{where}: member {m!r} has interface = 'co-simulation'; a group integrates "
                         "model-exchange members (interface = 'model-exchange', or none)")
            elif Path(spec.fmu).is_file():
                from cosim.slaves.me import interfaces

                have = interfaces(spec.fmu)
                if have and "model-exchange" not in have:
                    p.append(f"{where}: member {m!r} ({Path(spec.fmu).name}) is a co-simulation FMU only; "
                             "a group integrates model-exchange FMUs")
        p += _agreement(system, g, where)
    p += _inner_problems(system)
    return p


def _agreement(system: Any, g: GroupSpec, where: str) -> list[str]:
    """The members' solver tables, step multiples and isolation must agree (and with the group's solver)."""
    specs = [system.components[m] for m in g.members if m in system.components]
    p = []
    tables = {s.name: s.solver for s in specs if s.solver is not None}
    if g.solver is not None:
        p += [f"{where}: member {m!r} has solver {t!r}, the group {g.solver!r}; give one (the group's)"
              for m, t in tables.items() if t != g.solver]
    elif len({repr(sorted(t.items())) for t in tables.values()}) > 1:
        p.append(f"{where}: the members' solver tables differ ({'; '.join(f'{m}: {t!r}' for m, t in tables.items())}); "
                 "give them one, or the group a solver table")
    for key in ("step_multiple", "isolate"):
        vals = {s.name: getattr(s, key) for s in specs if getattr(s, key) is not None}
        if len(set(map(repr, vals.values()))) > 1:
            p.append(f"{where}: the members' {key} differ ({', '.join(f'{m} = {v!r}' for m, v in vals.items())}); "
                     "a group steps as one member")
    return p


def _inner_problems(system: Any) -> list[str]:
    member_of = _member_of(system.groups)
    p = []
    for c in system.connections:
        a, b = (str(r).partition(".")[0] for r in (c.source, c.target))
        if a in member_of and member_of[a] == member_of.get(b):
            if "[" in c.source or "[" in c.target or c.convert is not None:
                p.append(f"group {member_of[a]!r}: inner connection {c.source} -> {c.target}: connect whole ports "
                         "of the same type inside a group (no element, no convert)")
    return p


def grouped_system(system: Any) -> Any:
    """A copy of ``system`` with each group one member (a :class:`~cosim.slaves.me_group.MEGroupSlave`).

    Parameters
    ----------
    system : System
        A system with groups.

    Returns
    -------
    System
        Without groups; connections, ``order`` and a ``record`` list naming the group's ports.

    Raises
    ------
    ConfigurationError
        Every problem of the groups (:func:`group_problems`), or a member FMU that cannot be opened.
    """
    from cosim.slaves.me import open_member
    from cosim.slaves.me_group import MEGroupSlave

    problems = group_problems(system)
    if problems:
        raise ConfigurationError(problems, what=system.name)
    member_of = _member_of(system.groups)
    inner: dict[str, list[tuple[str, str]]] = {g: [] for g in system.groups}
    outer = []
    for c in system.connections:
        a, b = (str(r).partition(".")[0] for r in (c.source, c.target))
        if a in member_of and member_of[a] == member_of.get(b):
            inner[member_of[a]].append((c.source, c.target))
        else:
            outer.append(dataclasses.replace(c, source=_outer(c.source, member_of), target=_outer(c.target, member_of)))
    slaves: dict[str, Any] = {}
    for g in system.groups.values():
        opened: dict[str, Any] = {}
        try:
            for m in g.members:
                spec = system.components[m]
                opened[m] = open_member(m, spec.fmu, "model-exchange", None)
            given = [system.components[m].solver for m in g.members if system.components[m].solver is not None]
            slaves[g.name] = MEGroupSlave(g.name, opened, inner[g.name], g.solver if g.solver is not None
                                          else (given[0] if given else None))
        except CosimError as exc:
            problems.append(f"group {g.name!r}: {exc}")
            for s in opened.values():
                s.terminate()
    if problems:
        for s in slaves.values():
            s.terminate()
        raise ConfigurationError(problems, what=system.name)
    flat = copy.copy(system)
    flat.groups, flat.connections, flat._times = {}, outer, dict(system._times)
    flat.components = {}
    for name, spec in system.components.items():
        g = member_of.get(name)
        if g is None:
            flat.components[name] = spec
        elif g not in flat.components:
            first = [system.components[m] for m in system.groups[g].members]
            isolate = next((s.isolate for s in first if s.isolate is not None), None)
            flat.components[g] = dataclasses.replace(
                spec, name=g, fmu=None, model=None, instance=slaves[g], interface=None, solver=None, isolate=isolate,
                parameters={f"{s.name}.{k}": v for s in first for k, v in s.parameters.items()})
    if isinstance(system.order, list):
        flat.order = list(dict.fromkeys(member_of.get(n, n) for n in system.order))
    if isinstance(system.record, (list, tuple)):
        flat.record = [_outer(r, member_of) if isinstance(r, str) else r for r in system.record]
    return flat


def _outer(ref: str, member_of: dict[str, str]) -> str:
    """``a.y`` of a grouped member ``a`` as the group's port ``plant.a.y``."""
    comp = ref.partition(".")[0] if isinstance(ref, str) else ""
    return f"{member_of[comp]}.{ref}" if comp in member_of else ref
