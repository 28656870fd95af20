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
component objects run in process (:mod:`cosim.system.resolve`). The algorithm is a
name of the registry (``"jacobi"``, ``"gauss-seidel"``) or an
:class:`~cosim.algorithms.base.Algorithm` object.
Connections name whole ports (``a.x``, vector or scalar) or single elements
(``a.x[2]``, 1-based as in FMI). Every problem is collected and raised at once
as a :class:`~cosim.errors.ConfigurationError` before the first step.
"""

from __future__ import annotations

import re

import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from components.base import split_element
from components.errors import CosimError

from cosim.algorithms import Algorithm, Jacobi, order_problems
from cosim.errors import ArgumentTypeError, ConfigurationError
from cosim.core.execution import Execution, Member
from cosim.core.initialisation import Initialization, initialization_problems
from cosim.core.timegrid import DEFAULT_MAX_STEPS, step_count
from cosim.observers.base import Observer
from cosim.registry import registry
from cosim.system.connections import CONVERSIONS, algebraic_loops, resolve_connections, unused_input_problems
from cosim.system.files import MAX_SYSTEM_FILE_BYTES
from cosim.system.groups import GroupSpec, SystemGroups
from cosim.system.resolve import DEFAULT_RESOLVERS, Resolver, resolve_member
from cosim.slaves.base import Slave
from cosim.slaves.inprocess import InProcessSlave

__all__ = ["System", "ComponentSpec", "Connection", "GroupSpec", "MASTERS", "MAX_SYSTEM_FILE_BYTES", "algebraic_loops", "foreign_fmu",
           "PROJECT_AUTHOR"]

MASTERS = ("fmu", "inprocess")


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
    isolate: bool | None = None  # None: as the system says (cosim.slaves.isolation)
    interface: str | None = None  # an FMU's: "model-exchange" or "co-simulation" (None: CS when it has it)
    solver: dict[str, Any] | None = None  # a model-exchange member's solver options (cosim.slaves.me_solver)


#: Explicit type conversions a connection may ask for (``convert = "real"``), by target type.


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


def _component_problems(specs: Sequence[ComponentSpec]) -> list[str]:
    """What is wrong with the members' specifications (names, steps, model or FMU, isolation)."""
    p = [f"{s.name}: isolate must be true or false, got {s.isolate!r}" for s in specs
         if s.isolate is not None and not isinstance(s.isolate, bool)]
    for spec in specs:
        if not spec.name.isidentifier():
            p.append(f"component name {spec.name!r} is not an identifier")
        if not _integer(spec.step_multiple) or spec.step_multiple < 1:
            p.append(f"{spec.name}: step_multiple must be an integer >= 1, got {spec.step_multiple!r}")
        if sum(x is not None for x in (spec.model, spec.fmu, spec.instance)) != 1:
            p.append(f"{spec.name}: give exactly one of 'model' (one of "
                     f"{', '.join(registry.model_names())}) or 'fmu' (a file)")
        elif spec.model is not None and not isinstance(spec.model, str):
            p.append(f"{spec.name}: 'model' must be a model name string, got {spec.model!r}")
    return p


class System(SystemGroups):
    """A co-simulation system (see module docstring); model-exchange members in groups: :meth:`group`.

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
    name : str
        Used in messages, recordings and the default CSV name.
    max_steps : int
        The most base macro steps a run may have (:data:`cosim.core.execution.DEFAULT_MAX_STEPS`);
        a longer run is refused when the system is built.
    allow_algebraic_loops : bool
        Run a loop of direct-feedthrough connections anyway (default: refuse it
        when the system is built; see :func:`algebraic_loops`).
    isolate : bool, optional
        ``True``: run every FMU slave (FMI 2.0 or 3.0) in its own worker process
        (:mod:`cosim.slaves.isolation`); in-process members stay in the master.
        ``None`` (the default): only FMUs not built by this project (:func:`foreign_fmu`:
        compiled code whose segfault, abort() or exit() would end the master), the
        project's own run in process. ``False``: none. A member's own ``isolate``
        overrides it; a member's own ``isolate = true`` on a slave that cannot run in a
        worker (neither in process nor reopenable) is refused.
    algorithm_options : dict, optional
        Keyword options of the algorithm named by ``algorithm`` (a system file's
        ``[algorithm]`` table, ``--set algorithm.KEY=VALUE``).
    step_control : dict, optional
        The options of the step-control algorithm (a system file's
        ``[step_control]`` table); given, the algorithm is ``"step-control"``.
    parallel : bool
        Overlap the steps of the FMU slaves under Jacobi: each in its own worker
        process (``isolate`` is then the default), every due worker sent its step
        before any reply is awaited (:class:`cosim.algorithms.base.Jacobi`). Same
        values as the serial run, bit for bit; refused under Gauss-Seidel.
    initialization : dict or Initialization, optional
        How slaves are initialised (``[initialization]``, :mod:`cosim.core.initialisation`):
        ``{"cycles": "sweep"}`` sweeps each cycle's inputs to a fixed point; default one by one.
    tolerance : float, optional
        The relative tolerance given to every FMU at set-up (``fmi2SetupExperiment``, FMI 3's
        ``fmi3EnterInitializationMode``; :attr:`cosim.slaves.base.Slave.tolerance`), as
        OMSimulator gives its own; default: none defined (each FMU's own).
    """

    #: The master's times when neither the system nor (single-FMU system) the FMU gives them.
    DEFAULT_TIMES = {"start_time": 0.0, "stop_time": 1.0, "macro_step": 1e-3}

    def __init__(self, start_time: float | None = None, stop_time: float | None = None,
                 macro_step: float | None = None,
                 algorithm: str | Algorithm = "jacobi", order: Sequence[str] | None = None,
                 record: str | Sequence[str] = "outputs", record_every: int = 1,
                 name: str = "system", max_steps: int = DEFAULT_MAX_STEPS,
                 allow_algebraic_loops: bool = False, isolate: bool | None = None, parallel: bool = False,
                 algorithm_options: Mapping[str, Any] | None = None,
                 step_control: Mapping[str, Any] | None = None,
                 initialization: Mapping[str, Any] | Initialization | None = None,
                 tolerance: float | None = None) -> None:
        self.isolate = isolate
        self.tolerance = tolerance
        self.initialization = initialization
        self.algorithm_options: dict[str, Any] = dict(algorithm_options or {})
        self.step_control: dict[str, Any] | None = dict(step_control) if step_control is not None else None
        self.parallel = parallel
        self.name = name
        self.max_steps = max_steps
        self.allow_algebraic_loops = allow_algebraic_loops
        #: the text of the system file and the file (set by :meth:`from_toml`)
        self.source_text: str | None = None
        self.source_path: Path | None = None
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
        self.groups: dict[str, GroupSpec] = {}  # cosim.system.groups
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
    @classmethod
    def single_fmu(cls, path: str | Path) -> "System":
        """A system of one FMU, named after its file, with the times of its DefaultExperiment
        (those it leaves out: :attr:`DEFAULT_TIMES`); what ``cosim run model.fmu`` runs."""
        stem = re.sub(r"\W", "_", Path(path).stem) or "fmu"
        name = stem if stem[0].isalpha() else f"fmu_{stem}"
        return cls(name=name).add(name, fmu=path)

    def add(self, name: str, model: str | None = None, fmu: str | Path | None = None,
            parameters: dict[str, Any] | None = None, step_multiple: int = 1,
            component: Any = None, isolate: bool | None = None, interface: str | None = None,
            solver: dict[str, Any] | None = None) -> "System":
        """Add a member: a catalogued ``model``, an ``fmu`` file, or a ``component`` object.

        A component object (any :class:`components.base.Component`) always runs as an in-process
        slave, whichever master is chosen. ``interface``, ``solver``: :func:`cosim.slaves.me.open_member`.

        Raises
        ------
        ArgumentTypeError
            (a ``TypeError``) when an argument has the wrong type; the message names it.
        """
        _expect("System.add: name", name, str, "a component name string")
        if model is not None:
            _expect("System.add: model", model, str, "a model name string")
        if fmu is not None:
            _expect("System.add: fmu", fmu, (str, Path), "an FMU file path (str or Path)")
        if parameters is not None:
            _expect("System.add: parameters", parameters, Mapping, "a dict of parameter names to values")
            bad = [k for k in parameters if not isinstance(k, str)]
            if bad:
                raise ArgumentTypeError(f"System.add({name!r}): parameter names must be strings, got {bad[0]!r}")
        if isinstance(step_multiple, (bool, np.bool_)) or not isinstance(step_multiple, numbers.Integral):
            raise ArgumentTypeError(f"System.add({name!r}): step_multiple must be an integer, got {step_multiple!r}")
        step_multiple = int(step_multiple)
        if name in self.components:
            self._duplicates.append(name)
        self.components[name] = ComponentSpec(name, model, Path(fmu) if fmu is not None else None,
                                              dict(parameters or {}), step_multiple, component, self.base_dir,
                                              isolate, interface, None if solver is None else dict(solver))
        return self

    def connect(self, source: str, target: str, convert: str | None = None) -> "System":
        """Connect output ``source`` to input ``target`` (``comp.port`` or ``comp.port[i]``).

        ``convert`` (``"real"``, ``"integer"``, ``"boolean"``) converts a numeric source of
        another type explicitly (see :class:`Connection`).
        """
        _expect("System.connect: source", source, str, "'component.output' (a string)")
        _expect("System.connect: target", target, str, "'component.input' (a string)")
        if convert is not None:
            _expect("System.connect: convert", convert, str, f"one of {', '.join(map(repr, CONVERSIONS))}")
        self.connections.append(Connection(source, target, convert))
        return self

    # ------------------------------------------------------------------ checks
    def _check_settings(self) -> list[str]:
        p = []
        _, problem = step_count(self.start_time, self.stop_time, self.macro_step, self.max_steps)
        if problem:
            p.append(problem)
        if not isinstance(self.allow_algebraic_loops, bool):
            p.append(f"allow_algebraic_loops must be true or false, got {self.allow_algebraic_loops!r}")
        if not isinstance(self.algorithm, Algorithm) and (not isinstance(self.algorithm, str)
                                                           or self.algorithm not in registry.algorithms):
            p.append(f"algorithm {self.algorithm!r} is unknown; algorithms are: {', '.join(registry.algorithms)}")
        elif self.algorithm_options or self.step_control is not None:
            try:  # the algorithm's options, checked with the other settings (one message)
                self._algorithm()
            except CosimError as exc:
                p.append(str(exc))
        p += initialization_problems(self.initialization)
        if not _integer(self.record_every) or self.record_every < 1:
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
        if self.isolate is not None and not isinstance(self.isolate, bool):
            p.append(f"isolate must be true or false, got {self.isolate!r}")
        p += _parallel_problems(self.parallel, self.algorithm)
        p += _tolerance_problems(self.tolerance)
        p += _component_problems(list(self.components.values()))
        if self.order is not None:
            p += order_problems(self.order, list(self.components))
        return p

    def _parallel(self) -> bool:
        """Whether the FMU slaves overlap their steps (the system's ``parallel`` or a parallel Jacobi object)."""
        return self.parallel is True or bool(getattr(self.algorithm, "parallel", False))

    def _algorithm(self) -> Algorithm:
        if isinstance(self.algorithm, Algorithm):
            if self.order is not None:
                raise ConfigurationError(["give the order to the algorithm object, not to the system"],
                                         what=self.name)
            if self.algorithm_options or self.step_control is not None:
                raise ConfigurationError(["give the options to the algorithm object, not to the system "
                                          "(algorithm_options, step_control)"], what=self.name)
            return self.algorithm
        options = _algorithm_options(self.algorithm_options, self.name)
        if self.step_control is not None:
            if self.algorithm != "step-control":
                raise ConfigurationError([f"[step_control] holds the options of algorithm 'step-control'; "
                                          f"the algorithm is {self.algorithm!r}"], what=self.name)
            options.update(self.step_control)
        alg = registry.algorithm(self.algorithm, order=self.order, **options)
        if self.parallel is True:
            if not isinstance(alg, Jacobi):
                raise ConfigurationError([f"parallel = true: the algorithm registered as {self.algorithm!r} is "
                                          f"a {type(alg).__name__}, not a Jacobi"], what=self.name)
            alg.parallel = True
        return alg

    def build(self, master: str = "inprocess", fmu_dir: str | Path | None = None,
              observers: Sequence[Observer] = (), resolvers: Sequence[Resolver] = DEFAULT_RESOLVERS,
              isolate: bool | None = None) -> Execution:
        """Check everything, create the slaves and return a ready :class:`~cosim.core.execution.Execution`.

        Parameters
        ----------
        master : {'fmu', 'inprocess'}
            ``fmu`` runs registered models as FMUs (built on demand into a
            cache, or taken from ``fmu_dir``); ``inprocess`` calls them directly.
            Components given as ``fmu`` files always run as FMUs.
        fmu_dir : path, optional
            Folder with prebuilt ``<Model>.fmu`` files to use instead of the cache.
        observers : sequence
            Observers to attach (see :mod:`cosim.observers.base`).
        resolvers : sequence of Resolver
            How members become slaves (default :data:`cosim.system.resolve.DEFAULT_RESOLVERS`).
        isolate : bool, optional
            Run every FMU slave (FMI 2.0 or 3.0) in its own worker process
            (:mod:`cosim.slaves.isolation`), or none (``False``); ``None``: as the system
            and its members say (with ``parallel``: isolated; by default the FMUs not
            built by this project).
        """
        if self.groups:  # each group one member (cosim.system.groups)
            return self._build_grouped(master, fmu_dir, observers, resolvers, isolate)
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
            want = (isolate if isolate is not None else spec.isolate if spec.isolate is not None
                    else self.isolate or self._parallel()
                    or (self.isolate is None and foreign_fmu(members[spec.name].slave)))
            if want:
                from cosim.slaves.isolation import isolated

                try:  # a member's own isolate = true refuses a slave that cannot be isolated
                    members[spec.name].slave = isolated(members[spec.name].slave, explicit=spec.isolate is True)
                except CosimError as exc:
                    problems.append(str(exc))
        if problems:
            give_up()
        if self.tolerance is not None:
            for m in members.values():
                m.slave.tolerance = float(self.tolerance)
        problems += self._check_parameters(members)
        links, p2 = resolve_connections(self.connections, {n: m.slave for n, m in members.items()})
        problems += p2 + unused_input_problems(links, _model_classes(self.components.values()))
        if problems:
            give_up()
        if not self.allow_algebraic_loops:
            loops = algebraic_loops({n: m.slave for n, m in members.items()}, links)
            if loops:
                problems += [f"algebraic loop: {loop} (direct feedthrough), which neither jacobi nor "
                             "gauss-seidel solves; break it with a slave without direct feedthrough or set "
                             "allow_algebraic_loops = true (docs/cosim.md)" for loop in loops]
                give_up()
        try:
            return Execution(members, links, self._algorithm(), start_time=self.start_time,
                             stop_time=self.stop_time, macro_step=self.macro_step,
                             record=self.record, record_every=int(self.record_every), name=self.name,
                             observers=list(observers), max_steps=int(self.max_steps),
                             initialization=Initialization.of(self.initialization))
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
                             + (" (inputs and variables with initial exact/approx take start values too)"
                                if s.kind == "fmu" else ""))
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
                    if s.kind == "fmu" and v.type in ("Real", "Integer", "Enumeration") \
                            and _number(x) and (v.min is not None and x < v.min or v.max is not None and x > v.max):
                        p.append(f"{name} ({Path(getattr(s, 'path', s.name)).name}): start value {sc} = {x!r} is outside its range "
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


#: The ``author`` this project's FMU builder writes into every model description (fmus/).
PROJECT_AUTHOR = "hooptruss-cosim"


def _parallel_problems(parallel: Any, alg: Any) -> list[str]:
    """The problems of a system's ``parallel`` with its ``algorithm``."""
    if not isinstance(parallel, bool):
        return [f"parallel must be true or false, got {parallel!r}"]
    if not parallel:
        return []
    name = alg.name if isinstance(alg, Algorithm) else alg
    if isinstance(alg, Algorithm) and not (isinstance(alg, Jacobi) and alg.parallel):
        return [f"parallel = true with an algorithm object ({type(alg).__name__}): give Jacobi(parallel=True) "
                "as the algorithm instead"]
    if not isinstance(alg, Algorithm) and name != "jacobi":
        return [f"parallel = true needs algorithm = \"jacobi\", got {name!r}: under {name} each slave steps "
                "from the outputs of those before it, so no two steps can overlap"]
    return []


def _tolerance_problems(tol: Any) -> list[str]:
    """The problem of a system's ``tolerance``: None or a positive finite number below 1."""
    if tol is None or (_number(tol) and 0 < tol < 1):
        return []
    return [f"tolerance must be a number between 0 and 1 (the relative tolerance given to the FMUs), got {tol!r}"]


def foreign_fmu(slave: Any) -> bool:
    """Whether ``slave`` is an FMU not built by this project (isolated by default).

    This project's FMUs (built by :mod:`fmus`) run Python, whose failures come back as
    FMI errors; another tool's FMU is compiled code that can segfault, abort() or exit()
    and take the master with it. Told apart by the model description's ``author``.
    """
    if getattr(slave, "kind", None) == "model-exchange group":  # a group of FMUs: any foreign one
        return any(foreign_fmu(m) for m in slave.members.values())
    if getattr(slave, "kind", None) != "fmu":
        return False
    md = getattr(slave, "md", None)
    return md is not None and getattr(md, "author", None) != PROJECT_AUTHOR


def _model_classes(specs: Any) -> dict[str, tuple[type, dict[str, Any]]]:
    """Member name -> (component class, parameters) for the members that are models or components."""
    out: dict[str, tuple[type, dict[str, Any]]] = {}
    for spec in specs:
        if spec.instance is not None and not isinstance(spec.instance, Slave):  # a slave object is no model
            out[spec.name] = (type(spec.instance), {**spec.instance.parameters(), **spec.parameters})
        elif spec.model is not None:
            try:
                out[spec.name] = (registry.model(spec.model).load(), dict(spec.parameters))
            except CosimError:
                continue  # reported by the resolver
    return out


def _number(x: Any) -> bool:
    """A real number (Python or numpy), not a boolean."""
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _integer(x: Any) -> bool:
    """An integer (Python or numpy), not a boolean."""
    return isinstance(x, numbers.Integral) and not isinstance(x, (bool, np.bool_))


def _expect(arg: str, value: Any, types: Any, what: str) -> None:
    if not isinstance(value, types):
        raise ArgumentTypeError(f"{arg} must be {what}, got {type(value).__name__} {value!r}")


def _algorithm_options(options: dict, name: str) -> dict:
    """A copy of the ``[algorithm]`` options; ``order`` is refused in one line (it is the system's)."""
    if "order" in options:
        raise ConfigurationError(["algorithm option 'order': the stepping order is not an algorithm option; "
                                  "give it as [system] order = [...]"], what=name)
    return dict(options)
