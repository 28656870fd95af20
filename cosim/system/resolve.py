"""Model resolution: how a system member becomes a slave.

A system names each member by one of: a component object (``component=``), an
FMU file (``fmu=``) or a registered model name (``model=``). A *resolver*
turns such a description into a :class:`cosim.core.execution.Member` (the slave plus
the parameter values still to set), or returns ``None`` when the description
is not its kind. :class:`cosim.system.system.System` asks its resolvers in turn
(:data:`DEFAULT_RESOLVERS` unless given), much as libcosim's
``model_uri_resolver`` does. The system description itself knows nothing of
how models are found.

* :class:`ComponentResolver`: a component object, run in process.
* :class:`FMUFileResolver`: any FMI 1.0, 2.0 or 3.0 co-simulation FMU file, or an FMI 2.0 or 3.0
  model-exchange one (integrated by the member, :mod:`cosim.slaves.me`), through fmpy.
* :class:`ModelResolver`: a model name of :data:`cosim.registry.registry`, run
  in process (``master="inprocess"``) or as an FMU built on demand into the
  content-addressed cache (``master="fmu"``, :mod:`cosim.slaves.cache`).

Structural parameters (those that fix port sizes) are consumed here, once: a
model's go to its constructor (in process) or into the FMU build; what is
left in :attr:`Member.parameters` is set before initialisation.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Protocol, Sequence

from components.errors import ComponentError, ParameterError, PortError
from cosim.errors import ConfigurationError

from cosim.core.execution import Member
from cosim.slaves.fmi3 import open_fmu
from cosim.slaves.me import open_member
from cosim.registry import Registry, registry as _default_registry
from cosim.slaves.base import Slave
from cosim.slaves.inprocess import InProcessSlave

__all__ = ["Resolver", "ComponentResolver", "FMUFileResolver", "ModelResolver", "DEFAULT_RESOLVERS",
           "resolve_member", "MemberSpec"]


class MemberSpec(Protocol):
    """What a resolver reads of a system member (:class:`cosim.system.ComponentSpec`)."""

    name: str
    model: str | None
    fmu: Any
    instance: Any
    parameters: dict[str, Any]
    step_multiple: int


class Resolver(Protocol):
    """Turns a member description into a :class:`Member`, or ``None`` if it is not its kind."""

    def resolve(self, spec: MemberSpec, master: str, fmu_dir: Path | None) -> Member | None:
        """``spec`` has ``name``, ``model``, ``fmu``, ``instance``, ``parameters``, ``step_multiple``."""


def _no_fmu_keys(spec: MemberSpec, kind: str) -> None:
    """Refuse the FMU-file keys ``interface`` and ``solver`` on a member that is not an FMU file (one line)."""
    given = [k for k in ("interface", "solver") if getattr(spec, k, None) is not None]
    if given:
        raise ConfigurationError([f"{spec.name}: {' and '.join(repr(k) for k in given)} "
                                  f"{'are' if len(given) > 1 else 'is'} for members given as an FMU file "
                                  f"('fmu'); this member is {kind}"])


class ComponentResolver:
    """A component object given to the system: an in-process slave (a :class:`~cosim.slaves.base.Slave` object: itself)."""

    def resolve(self, spec: MemberSpec, master: str, fmu_dir: Path | None) -> Member | None:
        """An :class:`InProcessSlave` of ``spec.instance``; structural values must match it."""
        if spec.instance is None:
            return None
        _no_fmu_keys(spec, "a component object")
        if isinstance(spec.instance, Slave):  # a slave object (a model-exchange group) runs as itself
            return Member(spec.instance, spec.step_multiple, dict(spec.parameters))
        comp = spec.instance
        structural, rest = type(comp).split_structural(spec.parameters)
        differ = {k: v for k, v in structural.items() if comp.structural.get(k) != v}
        if differ:
            raise ComponentError(f"{spec.name}: structural parameter(s) {differ} differ from the component "
                                 f"object's {comp.structural}; build the object with them")
        return Member(InProcessSlave(spec.name, comp), spec.step_multiple, rest)


class FMUFileResolver:
    """An FMU file: every parameter is set through FMI."""

    def resolve(self, spec: MemberSpec, master: str, fmu_dir: Path | None) -> Member | None:
        """The slave of ``spec.fmu`` (:func:`cosim.slaves.me.open_member`: its ``interface`` and ``solver``)."""
        if spec.fmu is None:
            return None
        return Member(open_member(spec.name, spec.fmu, getattr(spec, "interface", None), getattr(spec, "solver", None)),
                      spec.step_multiple, dict(spec.parameters))


class ModelResolver:
    """A registered model name (see :mod:`cosim.registry`).

    Parameters
    ----------
    models : Registry, optional
        Where names are looked up (default: the process-wide registry).
    """

    def __init__(self, models: Registry | None = None) -> None:
        self.models = models or _default_registry

    def resolve(self, spec: MemberSpec, master: str, fmu_dir: Path | None) -> Member | None:
        """In process or as a cached FMU, by ``master``."""
        if spec.model is None:
            return None
        _no_fmu_keys(spec, f"the model {spec.model!r}")
        try:
            entry = self.models.model(spec.model)
            cls = entry.load()
        except ComponentError as exc:
            raise ComponentError(f"{spec.name}: {exc}") from None
        params = dict(spec.parameters)
        base = getattr(spec, "base_dir", None)
        for k in getattr(cls, "path_parameters", ()):  # relative to the system file's folder
            if isinstance(params.get(k), str) and params[k] and base is not None and not Path(params[k]).is_absolute():
                params[k] = str(Path(base) / params[k])
        structural, rest = cls.split_structural(params)
        if master == "inprocess" or entry.inprocess_only:
            return Member(InProcessSlave(spec.name, cls(instance_name=spec.name, **structural)),
                          spec.step_multiple, rest)
        from cosim.slaves.cache import fmu_for

        cls.canonical_structural(structural, spec.name)  # refused naming the member, as in process
        try:
            path = fmu_for(entry.name, structural, fmu_dir, cls=cls)
        except (ParameterError, PortError) as exc:  # the build's checks name the model: name the member
            raise type(exc)(re.sub(rf"(^|; ){re.escape(cls.model_name)}\.", rf"\g<1>{spec.name}.", str(exc))) from None
        return Member(open_fmu(spec.name, path), spec.step_multiple, rest)


#: The resolvers a system uses unless told otherwise, asked in this order.
DEFAULT_RESOLVERS: tuple[Resolver, ...] = (ComponentResolver(), FMUFileResolver(), ModelResolver())


def resolve_member(spec: MemberSpec, master: str, fmu_dir: Path | None,
                   resolvers: Sequence[Resolver] = DEFAULT_RESOLVERS) -> Member:
    """The first resolver's answer for ``spec``; an error naming the member if none has one."""
    for r in resolvers:
        member = r.resolve(spec, master, fmu_dir)
        if member is not None:
            return member
    raise ComponentError(f"{spec.name}: no resolver knows this member (give 'model', 'fmu' or a component)")
