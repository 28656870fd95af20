"""A system: components or FMUs, parameters, connections, steps and times.

Built in a script::

    sys = System(stop_time=10.0, macro_step=1e-3, algorithm="gauss-seidel")
    sys.add("mass1", model="CoupledMass", parameters={"x0": 1.0})
    sys.add("mass2", fmu="other_tool.fmu", step_multiple=2)
    sys.connect("mass1.x", "mass2.x_other")
    ex = sys.build(master="inprocess")      # every check happens here
    result = ex.run()

or read from TOML with :meth:`System.from_toml` (see ``examples/oscillator.toml``).
``model`` names are resolved by the registry (:mod:`cosim.registry`: whatever
the installed applications registered), ``fmu`` files by the FMU loader, and
component objects run in process (:mod:`cosim.resolve`). The algorithm is a
name of the registry (``"jacobi"``, ``"gauss-seidel"``) or an
:class:`~cosim.algorithms.Algorithm` object.
Connections name whole ports (``a.x``, vector or scalar) or single elements
(``a.x[2]``, 1-based as in FMI). Every problem is collected and raised at once
as a :class:`~cosim.errors.ConfigurationError` before the first step.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from components.base import split_element
from components.errors import CosimError
from components.units import parse_unit

from .algorithms import Algorithm
from .errors import ConfigurationError
from .execution import Execution, Link, Member
from .registry import registry
from .resolve import DEFAULT_RESOLVERS, Resolver, resolve_member
from .slaves import FMUSlave, InProcessSlave, Slave

__all__ = ["System", "ComponentSpec", "Connection", "MASTERS"]

MASTERS = ("fmu", "inprocess")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")


@dataclass
class ComponentSpec:
    """One member of a system."""

    name: str
    model: str | None = None
    fmu: Path | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    step_multiple: int = 1
    instance: Any = None
    base_dir: Path | None = None  # relative paths among the parameters (a Table's file) start here
    isolate: bool | None = None  # None: as the system says (cosim.isolation)


#: Explicit type conversions a connection may ask for (``convert = "real"``), by target type.
CONVERSIONS = {"real": "Real", "integer": "Integer", "boolean": "Boolean"}
_NUMERIC = ("Real", "Integer", "Boolean", "Enumeration")


@dataclass(frozen=True)
class Connection:
    """``source`` (an output) drives ``target`` (an input).

    ``convert`` asks for an explicit type conversion of a numeric source
    (Real, Integer, Boolean, Enumeration): ``"real"`` (``float``), ``"integer"``
    (rounded to the nearest integer) or ``"boolean"`` (``x != 0``); the target must
    have that type. Without it the types must agree (Integer and Enumeration
    interchange).
    """

    source: str
    target: str
    convert: str | None = None


class System:
    """A co-simulation system (see module docstring).

    Parameters
    ----------
    start_time, stop_time : float
        Seconds; ``stop_time - start_time`` must be a whole number of macro steps.
    macro_step : float
        Base communication step (s); each slave steps every ``step_multiple`` of it.
    algorithm : str or Algorithm
        A registered name (``'jacobi'``, ``'gauss-seidel'``) or an algorithm object.
    order : sequence of str, optional
        Stepping order for a named algorithm; default from the connection graph.
    record : 'outputs', 'connected' or list of str
        What the results table and recorders log: every output (default), only
        connected signals, or the listed ports/elements.
    record_every : int
        Record every n-th base step.
    isolate : bool
        Run every FMU slave in its own worker process (:mod:`cosim.isolation`); a
        member's own ``isolate`` overrides it.
    """

    #: The master's times when neither the system nor (single-FMU system) the FMU gives them.
    DEFAULT_TIMES = {"start_time": 0.0, "stop_time": 1.0, "macro_step": 1e-3}

    def __init__(self, start_time: float | None = None, stop_time: float | None = None,
                 macro_step: float | None = None,
                 algorithm: str | Algorithm = "jacobi", order: Sequence[str] | None = None,
                 record: str | Sequence[str] = "outputs", record_every: int = 1,
                 name: str = "system", isolate: bool = False) -> None:
        self.name = name
        self.isolate = isolate
        #: times not given (None): from a single FMU's DefaultExperiment, else DEFAULT_TIMES
        self._times = {"start_time": start_time, "stop_time": stop_time, "macro_step": macro_step}
        #: where the times came from, set by :meth:`build` (a sentence, for the CLI)
        self.times_note = ""
        self.algorithm = algorithm
        self.order = (list(order) if isinstance(order, (list, tuple)) else order) if order else None
        self.record = record
        self.record_every = record_every
        self.components: dict[str, ComponentSpec] = {}
        self.connections: list[Connection] = []
        self._duplicates: list[str] = []
        self.base_dir = Path.cwd()

    # ------------------------------------------------------------------ times
    def _time(self, key: str) -> Any:
        v = self._times[key]
        return self.DEFAULT_TIMES[key] if v is None else v

    start_time = property(lambda self: self._time("start_time"),
                          lambda self, v: self._times.__setitem__("start_time", v), doc="Start time (s).")
    stop_time = property(lambda self: self._time("stop_time"),
                         lambda self, v: self._times.__setitem__("stop_time", v), doc="Stop time (s).")
    macro_step = property(lambda self: self._time("macro_step"),
                          lambda self, v: self._times.__setitem__("macro_step", v), doc="Base macro step (s).")

    def _default_times(self) -> None:
        """Fill the times not given from a single FMU member's DefaultExperiment; say where they come from."""
        unset = [k for k, v in self._times.items() if v is None]
        self.times_note = ""
        if not unset:
            return
        specs = list(self.components.values())
        names = ", ".join(k.replace("_", " ") for k in unset)
        if len(specs) == 1 and specs[0].fmu is not None and Path(specs[0].fmu).is_file():
            try:
                from fmpy import read_model_description

                de = read_model_description(str(specs[0].fmu), validate=False).defaultExperiment
            except Exception:
                de = None
            if de is not None:
                got = {"start_time": de.startTime, "stop_time": de.stopTime, "macro_step": de.stepSize}
                used = []
                for k in unset:
                    if got[k] is not None:
                        self._times[k] = float(got[k])
                        used.append(f"{k.replace('_', ' ')} {float(got[k]):g} s")
                if used:
                    self.times_note = (f"{self.name}: {', '.join(used)} from the DefaultExperiment of "
                                       f"{Path(specs[0].fmu).name}")
                unset = [k for k in unset if self._times[k] is None]
                names = ", ".join(k.replace("_", " ") for k in unset)
        if unset:
            why = ("a single FMU without them in its DefaultExperiment" if len(specs) == 1 and specs[0].fmu is not None
                   else "DefaultExperiments are used for single-FMU systems only")
            note = (f"{self.name}: no {names} given ({why}): using the master's default "
                    + ", ".join(f"{k.replace('_', ' ')} {self.DEFAULT_TIMES[k]:g} s" for k in unset))
            self.times_note = f"{self.times_note}; {note}" if self.times_note else note

    # ------------------------------------------------------------------ building
    def add(self, name: str, model: str | None = None, fmu: str | Path | None = None,
            parameters: dict[str, Any] | None = None, step_multiple: int = 1,
            component: Any = None, isolate: bool | None = None) -> "System":
        """Add a member: a catalogued ``model``, an ``fmu`` file, or a ``component`` object.

        A component object (any :class:`components.base.Component`) always runs
        as an in-process slave, whichever master is chosen.
        """
        if name in self.components:
            self._duplicates.append(name)
        self.components[name] = ComponentSpec(name, model, Path(fmu) if fmu is not None else None,
                                              dict(parameters or {}), step_multiple, component, self.base_dir,
                                              isolate)
        return self

    def connect(self, source: str, target: str, convert: str | None = None) -> "System":
        """Connect output ``source`` to input ``target`` (``comp.port`` or ``comp.port[i]``).

        ``convert`` (``"real"``, ``"integer"``, ``"boolean"``) converts a numeric source of
        another type explicitly (see :class:`Connection`).
        """
        self.connections.append(Connection(source, target, convert))
        return self

    @classmethod
    def from_toml(cls, path: str | Path) -> "System":
        """Read a system file (see ``examples/oscillator.toml`` for the format)."""
        path = Path(path)
        if not path.exists():
            raise ConfigurationError([f"system file not found: {path}"])
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ConfigurationError([f"{path}: not valid TOML: {exc}"]) from None
        problems = []
        known_top = {"system", "components", "connections"}
        for k in data:
            if k not in known_top:
                problems.append(f"{path.name}: unknown table [{k}]; expected {sorted(known_top)}")
        s = data.get("system", {})
        if not isinstance(s, dict):
            problems.append(f"{path.name}: 'system' must be a table [system], got {type(s).__name__}")
            s = {}
        s = dict(s)
        known_sys = {"name", "start_time", "stop_time", "macro_step", "algorithm", "order", "record", "record_every",
                     "isolate"}
        for k in list(s):
            if k not in known_sys:
                problems.append(f"[system]: unknown key {k!r}; keys are {sorted(known_sys)}")
                s.pop(k)
        system = cls(**s)
        system.base_dir = path.parent.resolve()
        comps = data.get("components", {})
        if not isinstance(comps, dict):
            problems.append(f"{path.name}: 'components' must be tables [components.NAME]")
            comps = {}
        if not comps:
            problems.append(f"{path.name}: no [components.NAME] tables")
        known_comp = {"model", "fmu", "parameters", "step_multiple", "isolate"}
        for name, spec in comps.items():
            if not isinstance(spec, dict):
                problems.append(f"components.{name}: must be a table [components.{name}], got {type(spec).__name__}")
                continue
            bad = set(spec) - known_comp
            if bad:
                problems.append(f"[components.{name}]: unknown key(s) {sorted(bad)}; keys are {sorted(known_comp)}")
            params = spec.get("parameters", {})
            if not isinstance(params, dict):
                problems.append(f"[components.{name}]: 'parameters' must be a table, got {type(params).__name__}")
                params = {}
            fmu = spec.get("fmu")
            if fmu is not None:
                if not isinstance(fmu, str):
                    problems.append(f"[components.{name}]: 'fmu' must be a file path string")
                    continue
                fmu = Path(fmu)
                if not fmu.is_absolute():
                    fmu = system.base_dir / fmu
            system.add(name, spec.get("model"), fmu, params, spec.get("step_multiple", 1),
                       isolate=spec.get("isolate"))
        conns = data.get("connections", [])
        if not isinstance(conns, list):
            problems.append(f"{path.name}: 'connections' must be an array of tables [[connections]]")
            conns = []
        for i, c in enumerate(conns):
            if not isinstance(c, dict) or not {"from", "to"} <= set(c) or set(c) - {"from", "to", "convert"}:
                got = sorted(c) if isinstance(c, dict) else type(c).__name__
                problems.append(f"connections[{i}]: expected a table with keys 'from' and 'to' "
                                f"(and optionally 'convert'), got {got}")
                continue
            system.connect(c["from"], c["to"], c.get("convert"))
        if problems:
            raise ConfigurationError(problems, what=str(path))
        return system

    # ------------------------------------------------------------------ checks
    def _check_settings(self) -> list[str]:
        p = []
        h, t0, t1 = self.macro_step, self.start_time, self.stop_time
        if not _number(h) or not math.isfinite(h) or h <= 0:
            p.append(f"macro step must be a number > 0 s, got {h!r}")
        if not all(_number(x) and math.isfinite(x) for x in (t0, t1)):
            p.append(f"start and stop time must be finite numbers, got {t0!r} and {t1!r}")
        elif t1 <= t0:
            p.append(f"stop time {t1!r} s must be after start time {t0!r} s")
        elif not p:
            n = (t1 - t0) / h
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                p.append(f"stop time - start time = {t1 - t0!r} s is not a whole number of macro steps of {h!r} s")
        if not isinstance(self.algorithm, Algorithm) and (not isinstance(self.algorithm, str)
                                                           or self.algorithm not in registry.algorithms):
            p.append(f"algorithm {self.algorithm!r} is unknown; algorithms are: {', '.join(registry.algorithms)}")
        if not isinstance(self.record_every, int) or isinstance(self.record_every, bool) or self.record_every < 1:
            p.append(f"record_every must be an integer >= 1, got {self.record_every!r}")
        rec = self.record
        if not (rec in ("outputs", "connected") or (isinstance(rec, (list, tuple))
                                                       and all(isinstance(r, str) for r in rec))):
            p.append(f"record must be 'outputs', 'connected' or a list of 'component.port' names, got {rec!r}")
        if not isinstance(self.name, str):
            p.append(f"name must be a string, got {self.name!r}")
        if self.order is not None and not (isinstance(self.order, list) and all(isinstance(o, str) for o in self.order)):
            p.append(f"order must be a list of component names, got {self.order!r}")
            self.order = None
        for d in self._duplicates:
            p.append(f"component name {d!r} is used twice")
        if not isinstance(self.isolate, bool):
            p.append(f"isolate must be true or false, got {self.isolate!r}")
        p += [f"{s.name}: isolate must be true or false, got {s.isolate!r}" for s in self.components.values()
              if s.isolate is not None and not isinstance(s.isolate, bool)]
        for spec in self.components.values():
            if not spec.name.isidentifier():
                p.append(f"component name {spec.name!r} is not an identifier")
            if not isinstance(spec.step_multiple, int) or isinstance(spec.step_multiple, bool) or spec.step_multiple < 1:
                p.append(f"{spec.name}: step_multiple must be an integer >= 1, got {spec.step_multiple!r}")
            if sum(x is not None for x in (spec.model, spec.fmu, spec.instance)) != 1:
                p.append(f"{spec.name}: give exactly one of 'model' (one of "
                         f"{', '.join(registry.model_names())}) or 'fmu' (a file)")
            elif spec.model is not None and not isinstance(spec.model, str):
                p.append(f"{spec.name}: 'model' must be a model name string, got {spec.model!r}")
        if self.order is not None:
            unknown = [o for o in self.order if o not in self.components]
            missing = [c for c in self.components if c not in self.order]
            if unknown:
                p.append(f"order names unknown component(s) {unknown}; components are: {', '.join(self.components)}")
            if missing:
                p.append(f"order must list every component; missing {missing}")
        return p

    def _algorithm(self) -> Algorithm:
        if isinstance(self.algorithm, Algorithm):
            if self.order is not None:
                raise ConfigurationError(["give the order to the algorithm object, not to the system"],
                                         what=self.name)
            return self.algorithm
        return registry.algorithm(self.algorithm, order=self.order)

    def build(self, master: str = "inprocess", fmu_dir: str | Path | None = None,
              observers: Sequence[Any] = (), resolvers: Sequence[Resolver] = DEFAULT_RESOLVERS,
              isolate: bool | None = None) -> Execution:
        """Check everything, create the slaves and return a ready :class:`~cosim.execution.Execution`.

        Parameters
        ----------
        master : {'fmu', 'inprocess'}
            ``fmu`` runs registered models as FMUs (built on demand into a
            cache, or taken from ``fmu_dir``); ``inprocess`` calls them directly.
            Components given as ``fmu`` files always run as FMUs.
        fmu_dir : path, optional
            Folder with prebuilt ``<Model>.fmu`` files to use instead of the cache.
        observers : sequence
            Observers to attach (see :mod:`cosim.observers`).
        resolvers : sequence of Resolver
            How members become slaves (default :data:`cosim.resolve.DEFAULT_RESOLVERS`).
        isolate : bool, optional
            Run every FMU slave in its own worker process (:mod:`cosim.isolation`);
            ``None``: as the system and its members say.
        """
        self._default_times()
        problems = self._check_settings()
        if master not in MASTERS:
            problems.append(f"master {master!r} is unknown; masters are: {', '.join(MASTERS)}")
        if problems:
            raise ConfigurationError(problems, what=self.name)
        members: dict[str, Member] = {}
        fdir = Path(fmu_dir) if fmu_dir else None
        for spec in self.components.values():
            try:
                members[spec.name] = resolve_member(spec, master, fdir, resolvers)
            except CosimError as exc:
                problems.append(str(exc))

        def give_up() -> None:
            for m in members.values():
                m.slave.terminate()
            raise ConfigurationError(problems, what=self.name)

        if problems:
            give_up()
        for spec in self.components.values():  # FMU slaves into worker processes, where asked
            want = isolate if isolate is not None else spec.isolate if spec.isolate is not None else self.isolate
            if want:
                from .isolation import isolated

                try:
                    members[spec.name].slave = isolated(members[spec.name].slave)
                except CosimError as exc:
                    problems.append(str(exc))
        if problems:
            give_up()
        problems += self._check_parameters(members)
        links, p2 = self._resolve_connections({n: m.slave for n, m in members.items()})
        problems += p2
        if problems:
            give_up()
        try:
            return Execution(members, links, self._algorithm(), start_time=self.start_time,
                             stop_time=self.stop_time, macro_step=self.macro_step, record=self.record,
                             record_every=self.record_every, name=self.name, observers=list(observers))
        except CosimError:
            for m in members.values():
                m.slave.terminate()
            raise

    def _check_parameters(self, members: dict[str, Member]) -> list[str]:
        """Start values: names, settability (FMI 2.0: parameters, inputs, initial exact/approx)
        and, for FMUs, the declared min/max."""
        p = []
        for name, member in members.items():
            s = member.slave
            params = [n for n, port in s.ports.items() if port.causality == "parameter"]
            settable_ports = [n for n, port in s.ports.items() if port.causality in ("parameter", "input")]
            spec_params = self.components[name].parameters
            for k, val in spec_params.items():
                if k in s.variables:
                    scalars, values = [k], [val]
                elif k in s.ports:
                    scalars = list(s.ports[k].scalars)
                    values = list(val) if isinstance(val, (list, tuple)) and len(val) == len(scalars) else [val] * len(scalars)
                elif split_element(k)[0] in s.ports and split_element(k)[0] in params:
                    scalars, values = [], []  # an element of a structural/vector parameter
                else:
                    p.append(f"{name}: no parameter {k!r}; parameters are: {', '.join(params) or '(none)'}"
                             + (f" (inputs and variables with initial exact/approx take start values too)"
                                if isinstance(s, FMUSlave) else ""))
                    continue
                for sc, x in zip(scalars, values):
                    v = s.variables.get(sc)
                    if v is None:
                        continue
                    if not v.settable:
                        p.append(f"{name}: {sc} cannot take a start value ({v.causality}, variability "
                                 f"{v.variability or '-'}, initial {v.initial or '-'}); FMI 2.0 sets parameters, "
                                 "inputs and variables with initial exact or approx")
                        break
                    if isinstance(s, FMUSlave) and v.type in ("Real", "Integer", "Enumeration") \
                            and _number(x) and (v.min is not None and x < v.min or v.max is not None and x > v.max):
                        p.append(f"{name} ({s.path.name}): start value {sc} = {x!r} is outside its range "
                                 f"{v.range_text()}")
                        break
            if isinstance(s, InProcessSlave):
                # validate the values now, with the component's own validators
                settable = {k: v for k, v in member.parameters.items() if split_element(k)[0] in settable_ports}
                try:
                    s.set_parameters(settable)
                except CosimError as exc:
                    p.append(str(exc))
        return p

    def _parse_ref(self, ref: str, slaves: dict[str, Slave], want: str) -> tuple[Any, list[str]] | str:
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

    def _resolve_connections(self, slaves: dict[str, Slave]):
        problems: list[str] = []
        links = []
        driven: dict[tuple[str, str], str] = {}
        for c in self.connections:
            src = self._parse_ref(c.source, slaves, "output")
            dst = self._parse_ref(c.target, slaves, "input")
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


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _units_agree(a: str, b: str) -> bool:
    """Whether two units are compatible. No unit is *not declared* in FMI (not
    "dimensionless"), so a variable without one connects to any unit."""
    if (a or "") == (b or "") or not a or not b:
        return True
    try:
        return parse_unit(a).same_as(parse_unit(b))
    except CosimError:
        return False
