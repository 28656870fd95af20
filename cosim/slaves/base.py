"""The one slave interface of the master, and its two implementations.

* :class:`InProcessSlave` calls a :class:`components.base.Component` directly:
  running a system with these is the reference master (no FMI boundary).
* :class:`FMUSlave` runs any FMI 2.0 co-simulation FMU through fmpy, ours or a
  third party's, and learns its ports from the model description.

Both expose the same *scalar-variable* view (FMI names such as ``T_mean[3]``),
grouped into ports (``T_mean`` of size 64) so that systems can connect whole
vectors or single elements. Values move through precompiled accessors
(:meth:`Slave.reader` / :meth:`Slave.writer`) so the hot loop does no name
look-ups.
"""

from __future__ import annotations

import atexit
import os
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from components.base import Component, split_element
from components.errors import ComponentError, CosimError, PortError

from cosim.errors import one_line, FMUError, SlaveStepError, TerminationRequested
from cosim.slaves.archive import C_IDENTIFIER, read_description, safe_extract, validate_variables
from cosim.slaves.fastfmi import STATUS, Channel, RawFMI2

__all__ = ["VarInfo", "PortInfo", "Slave", "InProcessSlave", "FMUSlave", "group_ports", "start_value"]

_EXTRACTED: list[str] = []
_LOADED: list[Any] = []  # FMU libraries stay loaded until the interpreter exits
_STATE = {"loaded": False}


def mark_fmu_loaded(folder: str) -> None:
    """Note that an FMU was extracted to ``folder`` (removed at exit) and its binary is being loaded.

    For slaves of other FMI versions (:mod:`cosim.slaves.fmi3`): :func:`exit_without_teardown` then applies.
    """
    _EXTRACTED.append(folder)
    _STATE["loaded"] = True


def fmus_loaded() -> bool:
    """Whether this process has loaded any FMU binary (see :func:`exit_without_teardown`)."""
    return _STATE["loaded"]


def exit_without_teardown(code: int, force: bool = False) -> None:
    """Flush and leave the process at once if an FMU was loaded (or ``force``), else return.

    pythonfmu 0.7.0's binary runs C++ static destructors that touch Python after
    the interpreter has been finalised; in a process that loaded many of its
    FMUs this intermittently ends in a heap-corruption abort *after* all work
    was done and saved. Leaving with ``os._exit`` skips that teardown (files
    are closed and flushed first by our observers; here we flush stdio and
    remove the extracted FMU folders). ``cosim run`` forces it: Python's finalisation puts the
    default signal handlers back, so a late Ctrl-C would otherwise kill a finished run by the
    signal after its one-line message.
    """
    if not (fmus_loaded() or force):
        return
    import os
    import sys

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:
            pass
    _remove_extracted()
    os._exit(int(code))


@atexit.register
def _remove_extracted() -> None:
    import shutil

    for d in _EXTRACTED:
        shutil.rmtree(d, ignore_errors=True)
    _EXTRACTED.clear()


@dataclass(frozen=True)
class VarInfo:
    """One FMI scalar variable (or component port element)."""

    name: str
    causality: str  # parameter | input | output | local | calculatedParameter | independent
    type: str  # Real | Integer | Boolean | String | Enumeration
    unit: str = ""
    start: Any = None
    description: str = ""
    vr: int = -1
    initial: str | None = None  # exact | approx | calculated (FMI 2.0; None: not given)
    variability: str | None = None
    min: Any = None
    max: Any = None

    @property
    def settable(self) -> bool:
        """Whether a start value may be set (FMI 2.0: an input, or not constant with initial exact/approx)."""
        return self.causality in ("parameter", "input") or (
            self.variability != "constant" and self.initial in ("exact", "approx"))

    def range_text(self) -> str:
        """``[min, max]`` (``-inf``/``inf`` where not declared)."""
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        return f"[{lo}, {hi}]"


@dataclass
class PortInfo:
    """Scalar variables grouped into a port: ``x`` or ``x[1]..x[n]``."""

    name: str
    causality: str
    type: str
    unit: str
    scalars: list[str] = field(default_factory=list)

    @property
    def size(self) -> int | None:
        return None if self.scalars == [self.name] else len(self.scalars)


def group_ports(variables: Sequence[VarInfo]) -> dict[str, PortInfo]:
    """Group scalar variables into ports by the structured naming convention.

    ``x[1]``..``x[n]`` (contiguous, same causality, type and unit) form the vector
    port ``x``; anything else stays a scalar port under its own name.
    """
    groups: dict[str, list[tuple[int, VarInfo]]] = {}
    order: list[str] = []
    for v in variables:
        key, i = split_element(v.name)
        idx = 0 if i is None else i
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append((idx, v))
    ports: dict[str, PortInfo] = {}
    for key in order:
        items = groups[key]
        first = items[0][1]
        same = all(v.causality == first.causality and v.type == first.type and v.unit == first.unit
                   for _, v in items)
        idx = [i for i, _ in items]
        if len(items) == 1 and idx[0] == 0:
            ports[key] = PortInfo(key, first.causality, first.type, first.unit, [first.name])
        elif same and sorted(idx) == list(range(1, len(idx) + 1)):
            scal = [v.name for _, v in sorted(items, key=lambda t: t[0])]
            ports[key] = PortInfo(key, first.causality, first.type, first.unit, scal)
        else:  # irregular: every element is its own scalar port
            for _, v in items:
                ports[v.name] = PortInfo(v.name, v.causality, v.type, v.unit, [v.name])
    return ports


class Slave(ABC):
    """What the master needs of a simulator (see module docstring)."""

    name: str
    kind: str
    model_name: str
    variables: dict[str, VarInfo]
    ports: dict[str, PortInfo]

    # life cycle ------------------------------------------------------------
    @abstractmethod
    def setup(self, start_time: float, stop_time: float) -> None:
        """Instantiate and set up the experiment."""

    @abstractmethod
    def set_parameters(self, values: dict[str, Any]) -> None:
        """Set parameters (scalar FMI names or whole vector ports) before initialisation."""

    def enter_initialization(self) -> None:
        """Enter initialisation mode (after the start values are set; default: nothing)."""

    @abstractmethod
    def initialize(self) -> None:
        """Leave initialisation mode (entering it first if :meth:`enter_initialization` was not called)."""

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h``; raise :class:`SlaveStepError` on failure."""

    #: True when :meth:`begin_step` only starts the step and :meth:`finish_step` waits for it
    #: (a slave in a worker process): an algorithm may then begin the steps of several such
    #: slaves before finishing any, so they overlap. False: :meth:`begin_step` is the whole step.
    overlaps_steps: bool = False

    def begin_step(self, t: float, h: float) -> None:
        """Start the step from ``t`` to ``t + h``; :meth:`finish_step` completes it.

        Between the two calls no other method of this slave may be called. The
        default steps at once (:meth:`do_step`). A failure may be raised by
        either call.
        """
        self.do_step(t, h)

    def finish_step(self) -> None:
        """Complete the step started by :meth:`begin_step` (default: nothing left to do)."""

    @abstractmethod
    def terminate(self) -> None:
        """End the simulation and free resources (safe to call twice)."""

    # values ------------------------------------------------------------------
    @abstractmethod
    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """A function returning the current values of ``scalars`` as a float array."""

    @abstractmethod
    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        """A function setting ``scalars`` (inputs) from an array."""

    def transfer_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`, for a caller that uses the result at once and keeps no reference.

        An implementation may then return the same buffer on every call, valid
        until the next one (the FMU slave does: no allocation per transfer).
        """
        return self.reader(scalars)

    def direct_transfer(self, scalars: Sequence[str], target: "Slave",
                        target_scalars: Sequence[str]) -> Callable[[], None] | None:
        """A function moving ``scalars`` of this slave into inputs ``target_scalars`` of ``target``, or None.

        For a pair of slaves that can move values without the master's array in
        between (the same values as ``target.writer(target_scalars)(self.reader(scalars)())``).
        The default is None: the master reads and writes.
        """
        return None

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        """A function returning the current values of String variables ``scalars``."""
        raise PortError(f"slave {self.name!r}: String variables cannot be read")

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        """A function setting String inputs ``scalars``."""
        raise PortError(f"slave {self.name!r}: String inputs cannot be set")

    # state ------------------------------------------------------------------------
    @abstractmethod
    def get_state(self) -> Any:
        """Opaque snapshot of the slave's whole state."""

    @abstractmethod
    def set_state(self, state: Any) -> None:
        """Restore a snapshot from :meth:`get_state`."""

    @property
    def can_get_set_state(self) -> bool:
        return True

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        """True when these outputs change only when the slave steps (not when inputs are set)."""
        return False


# ------------------------------------------------------------------------------ in-process
class InProcessSlave(Slave):
    """A component object called directly (the reference master's slave)."""

    kind = "inprocess"

    def __init__(self, name: str, component: Component) -> None:
        self.name = name
        self.component = component
        component.instance_name = name
        self.model_name = component.model_name
        self.variables = {}
        for sname, port, idx in component.scalar_variables():
            start = None
            if port.causality != "output":
                sv = port.start_value()
                start = sv if idx is None else sv[idx]
            self.variables[sname] = VarInfo(sname, port.causality, port.type, port.unit, start,
                                            port.description)
        self.ports = {p.name: PortInfo(p.name, p.causality, p.type, p.unit, p.scalar_names())
                      for p in component.ports.values()}
        self._t0 = 0.0

    def setup(self, start_time: float, stop_time: float) -> None:
        self._t0 = float(start_time)

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        # components compute outputs in initialize/step only; inputs are written
        # straight into the port values without recomputing anything
        return True

    def set_parameters(self, values: dict[str, Any]) -> None:
        c = self.component
        for key, val in values.items():
            base, i = split_element(key)
            if i is not None and base in c.ports:
                size = c.ports[base].size
                if size is None:
                    raise PortError(f"{self.name}.{key}: {base} is a scalar; set it as {base} (no element index)")
                if not 1 <= i <= size:
                    raise PortError(f"{self.name}.{key}: element [{i}] out of range; {base} has elements "
                                    f"[1]..[{size}] (1-based)")
                arr = c.get(base)
                arr[i - 1] = c.ports[base].coerce([val] * size, self.name)[0]  # type-checked element
                c.set(base, arr)
            else:
                c.set(key, val)

    def initialize(self) -> None:
        self.component.initialize(self._t0)

    def do_step(self, t: float, h: float) -> None:
        try:
            self.component.step(t, h)
        except CosimError as exc:
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {exc}",
                                 slave=self.name, time=t) from exc
        except Exception as exc:  # a bug or a numerical failure inside the model
            raise SlaveStepError(
                f"slave {self.name!r}: step at t={t:.9g} s failed: {type(exc).__name__}: {exc}",
                slave=self.name, time=t) from exc

    def terminate(self) -> None:
        pass

    def _locate(self, scalars: Sequence[str]) -> list[tuple[str, int | None]]:
        out = []
        for s in scalars:
            base, i = split_element(s)
            if i is not None and base in self.component.ports and self.component.ports[base].size:
                out.append((base, i - 1))
            else:
                out.append((s, None))
        return out

    def _segments(self, scalars: Sequence[str]) -> list[tuple[str, slice, np.ndarray | None]]:
        """Runs of consecutive scalars of one port: ``(port, slice of scalars, element indices or None)``."""
        segs: list[tuple[str, int, list[int] | None]] = []
        for k, (p, i) in enumerate(self._locate(scalars)):
            if segs and segs[-1][0] == p and i is not None and segs[-1][2] is not None:
                segs[-1][2].append(i)
            else:
                segs.append((p, k, None if i is None else [i]))
        out = []
        for j, (p, start, idx) in enumerate(segs):
            stop = segs[j + 1][1] if j + 1 < len(segs) else len(scalars)
            out.append((p, slice(start, stop), None if idx is None else np.array(idx)))
        return out

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        return self._reader(scalars, fresh=True)

    def transfer_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`, but the array returned is the reader's own buffer (no copy per call)."""
        return self._reader(scalars, fresh=False)

    def _reader(self, scalars: Sequence[str], fresh: bool) -> Callable[[], np.ndarray]:
        # The port values are looked up per call (``put`` stores a new array, set_state a new
        # dict); runs of consecutive elements are read as slices (no fancy indexing per call).
        segs = [(p, sl, _as_slice(idx)) for p, sl, idx in self._segments(scalars)]
        comp = self.component
        ports = comp.ports
        if len(segs) == 1 and segs[0][2] is not None:  # one vector port, or a part of it
            pname, _, src = segs[0]
            if isinstance(src, slice) and src == slice(0, ports[pname].size):
                return lambda: np.array(comp._values[pname], dtype=float)
            if fresh:
                return lambda: np.array(comp._values[pname][src], dtype=float)
        n = len(scalars)
        out = np.empty(n)
        if all(src is None for _, _, src in segs):  # scalar ports only
            names = [(k, p) for k, (p, _, _) in enumerate(segs)]

            def read_scalars() -> np.ndarray:
                v = comp._values
                for k, p in names:
                    out[k] = float(v[p])
                return out.copy() if fresh else out
            return read_scalars
        # kind 0: a scalar port; 1: a whole vector port (assigned without a view of it); 2: a part
        plan = [(p, sl.start if src is None else sl,
                 0 if src is None else 1 if isinstance(src, slice) and src == slice(0, ports[p].size) else 2, src)
                for p, sl, src in segs]

        def read() -> np.ndarray:
            v = comp._values
            for p, sl, kind, src in plan:
                if kind == 1:
                    out[sl] = v[p]
                elif kind == 0:
                    out[sl] = float(v[p])
                else:
                    out[sl] = v[p][src]
            return out.copy() if fresh else out
        return read

    def direct_transfer(self, scalars: Sequence[str], target: Slave,
                        target_scalars: Sequence[str]) -> Callable[[], None] | None:
        """Port to port between two in-process components: Real values copied in place, no array in between.

        Only where every run of consecutive source elements lands on a run of
        the same length of one Real target port (else None: the master reads and
        writes). The values are those the reader and writer would move: a Real
        scalar as ``float``, vector elements copied into the target's array.
        """
        if not isinstance(target, InProcessSlave) or len(scalars) != len(target_scalars) or not scalars:
            return None
        src, dst = self._segments(scalars), target._segments(target_scalars)
        if len(src) != len(dst):
            return None
        sports, tports = self.component.ports, target.component.ports
        moves = []
        for (p, sl, idx), (q, tsl, tidx) in zip(src, dst):
            if sl != tsl or (idx is None) != (tidx is None) or p not in sports or q not in tports \
                    or sports[p].type != "Real" or tports[q].type != "Real":
                return None
            moves.append((p, _as_slice(idx), q, _as_slice(tidx)))
        a, b = self.component, target.component
        # a whole port into a whole port of its size: assigned without slicing either side
        whole = [isinstance(s, slice) and isinstance(d, slice) and s == slice(0, sports[p].size) == d
                 and sports[p].size == tports[q].size for p, s, q, d in moves]
        if len(moves) == 1 and moves[0][1] is not None:
            p, s, q, d = moves[0]
            if whole[0]:
                def move_port() -> None:
                    b._values[q][:] = a._values[p]
                return move_port

            def move_one() -> None:
                b._values[q][d] = a._values[p][s]
            return move_one
        plan = [(p, s, q, d, w) for (p, s, q, d), w in zip(moves, whole)]

        def move() -> None:
            sv, tv = a._values, b._values  # looked up per call: set_state replaces the dicts
            for p, s, q, d, w in plan:
                if w:
                    tv[q][:] = sv[p]
                elif s is None:
                    tv[q] = float(sv[p])
                else:
                    tv[q][d] = sv[p][s]
        return move

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        segs = [(p, sl, _as_slice(idx)) for p, sl, idx in self._segments(scalars)]
        comp = self.component
        ports = comp.ports
        if len(segs) == 1 and segs[0][2] is not None:
            pname, _, dst = segs[0]

            def write_vec(a: np.ndarray) -> None:
                comp._values[pname][dst] = a
            return write_vec
        conv = {p: {"Real": float, "Integer": int, "Boolean": bool}.get(ports[p].type, float)
                for p, _, dst in segs if dst is None}
        plan = [(p, sl.start if dst is None else sl, dst, conv.get(p)) for p, sl, dst in segs]

        def write(a: np.ndarray) -> None:
            v = comp._values
            for p, sl, dst, cv in plan:
                if dst is None:
                    v[p] = cv(a[sl])
                else:
                    v[p][dst] = a[sl]
        return write

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        loc = self._locate(scalars)

        def read() -> list[str]:
            v = self.component._values
            return [str(v[p]) if i is None else str(v[p][i]) for p, i in loc]
        return read

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        loc = self._locate(scalars)

        def write(a: Sequence[str]) -> None:
            v = self.component._values
            for (p, i), x in zip(loc, a):
                if i is None:
                    v[p] = str(x)
                else:
                    v[p][i] = str(x)
        return write

    def get_state(self) -> Any:
        return self.component.get_state()

    def set_state(self, state: Any) -> None:
        self.component.set_state(state)


def _as_slice(idx: np.ndarray | None) -> slice | np.ndarray | None:
    """Element indices as a slice when they are one ascending run (``a[s]`` is then a view, no gather)."""
    if idx is None or len(idx) == 0:
        return idx
    a = int(idx[0])
    if np.array_equal(idx, np.arange(a, a + len(idx))):
        return slice(a, a + len(idx))
    return idx


def _element_hint(name: str, ports: dict[str, PortInfo]) -> str:
    base, i = split_element(name)
    port = ports.get(base)
    if i is None or port is None:
        return ""
    if port.size is None:
        return f" ({base} is a scalar: no element index)"
    return f" (elements of {base} are [1]..[{port.size}], 1-based)"


def _import_builder_first() -> None:
    """Import the installed pythonfmu before any FMU can put its private copy on ``sys.path``
    (see :func:`fmus.adapter.pythonfmu_builder`); harmless where pythonfmu is absent."""
    try:
        import pythonfmu.builder  # noqa: F401
    except ImportError:
        pass


# ------------------------------------------------------------------------------ FMU
def _restore_cwd(cwd: str) -> None:
    try:
        os.chdir(cwd)
    except OSError:  # the folder is gone: nothing to go back to
        pass


def _status_text(function: str, status: int) -> str:
    label = STATUS[status] if 0 <= status < len(STATUS) else "illegal return code"
    return f"{function} failed with status {status} ({label})"


def _number_or_none(x: Any) -> float | None:
    if x is None:
        return None
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def start_value(who: str, name: str, kind: str, type_name: str, x: Any) -> Any:
    """``x`` as a start value of an FMU variable of base ``kind`` (Real, Integer, Enumeration,
    Boolean, String), or a one-line :class:`FMUError` starting with ``who`` and naming
    the variable and its ``type_name`` (the FMI type as declared: ``Real``, ``Int8``, ...)."""
    bad = FMUError(f"{who}: parameter {name} = {x!r}: expected {'an' if type_name[0] in 'IUE' else 'a'} {type_name}")
    if kind == "String":
        if isinstance(x, bytes):
            return x.decode("utf-8")
        if not isinstance(x, str):
            raise bad
        return x
    if kind == "Boolean":
        if isinstance(x, (bool, np.bool_)) or (isinstance(x, (int, np.integer)) and x in (0, 1)):
            return bool(x)
        raise bad
    if isinstance(x, (str, bytes, bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise bad
    if kind in ("Integer", "Enumeration"):
        if float(x) != int(x):
            raise bad
        return int(x)
    return float(x)


class FMUSlave(Slave):
    """Any FMI 2.0 co-simulation FMU, through fmpy.

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : path
        The ``.fmu`` file.
    """

    kind = "fmu"

    def __init__(self, name: str, path: str | Path) -> None:
        self.name = name
        self.path = Path(path)
        md = read_description(self.path, f"slave {name!r}", scan=True)
        if md.fmiVersion != "2.0":
            raise FMUError(f"slave {name!r}: {self.path} is FMI {md.fmiVersion}; only FMI 2.0 is supported")
        if md.coSimulation is None:
            raise FMUError(f"slave {name!r}: {self.path} has no co-simulation interface (model exchange only)")
        ident = md.coSimulation.modelIdentifier
        if not isinstance(ident, str) or not C_IDENTIFIER.fullmatch(ident):
            # FMI 2.0: the modelIdentifier is a C identifier that names the shared library;
            # anything else ("../x", "/abs", "C:x", "a\\b", NUL) could open a library outside the archive
            raise FMUError(f"slave {name!r}: {self.path}: modelIdentifier {ident!r} is not a C identifier "
                           "(FMI 2.0); refusing to load a library by that name")
        problems = validate_variables(md.modelVariables)
        if problems:
            more = f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""
            raise FMUError(f"slave {name!r}: {self.path.name}: invalid modelDescription.xml: "
                           + "; ".join(problems[:5]) + more)
        self.md = md
        self.model_name = md.modelName
        self.variables = {}
        for v in md.modelVariables:
            dt = v.declaredType
            unit = v.unit or (dt.unit if dt is not None and getattr(dt, "unit", None) else "")
            lo = _number_or_none(v.min if v.min is not None else getattr(dt, "min", None))
            hi = _number_or_none(v.max if v.max is not None else getattr(dt, "max", None))
            if v.type == "Enumeration" and dt is not None and getattr(dt, "items", None):
                values = [int(it.value) for it in dt.items]
                lo = min(values) if lo is None else lo
                hi = max(values) if hi is None else hi
            self.variables[v.name] = VarInfo(v.name, v.causality, v.type, unit or "", v.start,
                                             v.description or "", v.valueReference,
                                             v.initial, v.variability, lo, hi)
        self.ports = group_ports([v for v in self.variables.values()
                                  if v.causality in ("parameter", "input", "output")])
        self._fmu = None
        self._raw: RawFMI2 | None = None  # the hot path's raw functions, while instantiated
        self._unzip = None
        self._log: list[str] = []
        self._errors = 0
        self._callbacks = None

    @property
    def can_get_set_state(self) -> bool:
        return bool(self.md.coSimulation.canGetAndSetFMUstate)

    def _forget_extracted(self) -> None:
        """Remove this slave's extracted folder now (its library was never loaded)."""
        import shutil

        if self._unzip is not None:
            shutil.rmtree(self._unzip, ignore_errors=True)
            if self._unzip in _EXTRACTED:
                _EXTRACTED.remove(self._unzip)
            self._unzip = None

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        deps = {u.variable.name: u.dependencies for u in self.md.outputs}
        return all(deps.get(s) == [] for s in scalars)

    # -- FMI calls with the FMU's own log in the error -----------------------------
    def _call(self, what: str, fn: Callable, *args: Any) -> Any:
        """One FMI call; an error status, or an error the FMU logged, raises :class:`FMUError`."""
        self._log.clear()
        self._errors = 0
        try:
            out = fn(*args)
        except Exception as exc:
            self._errors = 0  # reported here: not the next call's (the raw get/set check the count)
            raise FMUError(f"slave {self.name!r}: {what} failed: {self._detail() or exc}") from None
        if self._errors:  # logged with status error but returned OK (Python FMUs do)
            self._errors = 0
            raise FMUError(f"slave {self.name!r}: {what} failed: {self._detail()}")
        return out

    def _detail(self) -> str:
        return "; ".join(m for m in self._log if "Traceback" not in m)[-400:]

    def _logger(self, component, instance_name, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        if status >= 1:  # warning and worse
            self._log.append(text.strip())
        if status >= 3:
            self._errors += 1

    def setup(self, start_time: float, stop_time: float) -> None:
        from ctypes import byref

        from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE, free)

        _import_builder_first()
        self._unzip = safe_extract(self.path, f"slave {self.name!r}")
        _EXTRACTED.append(self._unzip)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(cb))
        except Exception:  # pragma: no cover - optional in fmpy
            pass
        self._callbacks = cb  # keep alive: the FMU holds pointers into it
        cwd = os.getcwd()
        try:
            _STATE["loaded"] = True
            self._fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzip,
                                  modelIdentifier=self.md.coSimulation.modelIdentifier,
                                  instanceName=self.name)
        except Exception as exc:
            # fmpy changes into the library's folder to load it and stays there on failure
            _restore_cwd(cwd)
            self._forget_extracted()
            raise FMUError(f"slave {self.name!r}: cannot load the binary of {self.path} for this platform: "
                           f"{one_line(exc, limit=300)}") from None
        _restore_cwd(cwd)
        self._call("fmi2Instantiate", self._fmu.instantiate, False, cb, True)
        self._raw = RawFMI2(self._fmu.dll, self._fmu.component)
        self._call("fmi2SetupExperiment", lambda: self._fmu.setupExperiment(startTime=start_time))
        self._in_init = False

    def enter_initialization(self) -> None:
        """fmi2EnterInitializationMode, once (start values are set before it, as FMI 2.0 allows)."""
        if not self._in_init:
            self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)
            self._in_init = True

    def set_parameters(self, values: dict[str, Any]) -> None:
        for key, val in values.items():
            port = self.ports.get(key)
            if port is not None and port.size:
                names = port.scalars
                arr = np.asarray(val, dtype=object)
                if arr.ndim == 0:
                    arr = np.full(len(names), val, dtype=object)
                if arr.shape != (len(names),):
                    raise FMUError(f"slave {self.name!r}: parameter {key} = {val!r}: expected {len(names)} values")
                vals = list(arr)
            else:
                names, vals = [key], [val]
            for n, x in zip(names, vals):
                v = self.variables.get(n)
                if v is None:
                    raise FMUError(f"slave {self.name!r}: {self.path.name} has no variable {n!r}"
                                   + _element_hint(n, self.ports))
                setter = {"Real": self._fmu.setReal, "Integer": self._fmu.setInteger,
                          "Enumeration": self._fmu.setInteger,  # FMI 2: enumerations are set as integers
                          "Boolean": self._fmu.setBoolean, "String": self._fmu.setString}.get(v.type)
                if setter is None:
                    raise FMUError(f"slave {self.name!r}: {self.path.name}: {n} is of type {v.type}; "
                                   "it cannot be given a value")
                what = "parameter" if v.causality == "parameter" else "start value"
                self._call(f"setting {what} {n} = {x!r}", setter, [v.vr], [self._convert(n, v.type, x)])

    def _convert(self, name: str, typ: str, x: Any) -> Any:
        """A parameter value as the FMI type wants it, or a one-line FMUError."""
        return start_value(f"slave {self.name!r}", name, typ, typ, x)

    def initialize(self) -> None:
        self.enter_initialization()
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        raw = self._raw
        if raw is None:
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: the FMU is not instantiated",
                                 slave=self.name, time=t)
        if self._log:
            self._log.clear()
        self._errors = 0
        status = raw.doStep(raw.component, t, h, 1)
        if status <= 1:
            self._errors = 0  # an error logged by a step that succeeded is not the next call's
            return
        # fmi2Discard without an error logged: a termination request? (pythonfmu 0.7.0
        # answers a failed step with fmi2Discard and fmi2Terminated too, but logs the error)
        if status == 2 and not self._errors:
            self._terminated_at(t, h)
        detail = next((m for m in reversed(self._log) if "Traceback" not in m), _status_text("fmi2DoStep", status))
        self._errors = 0
        raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {detail}",
                             slave=self.name, time=t)

    def _terminated_at(self, t: float, h: float) -> None:
        """Raise :class:`TerminationRequested` if the FMU says fmi2Terminated (else return)."""
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

        try:
            done = bool(self._fmu.getBooleanStatus(fmi2Terminated))
        except Exception:
            return
        if not done:
            return
        try:
            tl = float(self._fmu.getRealStatus(fmi2LastSuccessfulTime))
        except Exception:
            tl = t
        why = next((m for m in reversed(self._log) if "Traceback" not in m), "")
        raise TerminationRequested(
            f"slave {self.name!r} requested termination at t={tl:.9g} s (fmi2Discard with fmi2Terminated, "
            f"in the step from t={t:.9g} s){': ' + why if why else ''}", slave=self.name, time=tl)

    def terminate(self) -> None:
        self._raw = None  # readers and writers of a terminated slave raise, never call
        if self._fmu is not None:
            fmu, self._fmu = self._fmu, None
            try:
                fmu.terminate()
            except Exception:
                pass
            try:
                # free the instance but never unload the shared library: a Python FMU's
                # objects can outlive its instance in the interpreter and the garbage
                # collector would then run code that is no longer mapped (segfault)
                fmu.fmi2FreeInstance(fmu.component)
            except Exception:
                pass
            _LOADED.append(fmu)
        # The extracted folder is removed at interpreter exit, not here: a
        # Python FMU's modules stay imported and may still be needed by other
        # instances of the same FMU in this process.
        self._unzip = None

    def _refs(self, scalars: Sequence[str]) -> tuple[list[int], str]:
        types = {self.variables[s].type for s in scalars}
        if len(types) != 1:
            raise PortError(f"slave {self.name!r}: cannot move variables of mixed types {sorted(types)} at once")
        return [self.variables[s].vr for s in scalars], types.pop()

    def _value_error(self, function: str, status: int, scalars: Sequence[str]) -> FMUError:
        """The one-line error of a failed get/set: slave, FMI function, status, first variables, FMU's log."""
        shown = ", ".join(scalars[:3]) + (f" (+{len(scalars) - 3} more)" if len(scalars) > 3 else "")
        detail = self._detail() or _status_text(function, status)
        if status <= 1:  # status fine, but the FMU logged an error (Python FMUs do)
            detail = f"{function} logged an error: {detail}"
        elif self._detail():
            detail = f"{_status_text(function, status)}: {detail}"
        self._log.clear()
        self._errors = 0
        return FMUError(f"slave {self.name!r}: {function} of {shown} failed: {detail}")

    def _not_instantiated(self) -> FMUError:
        return FMUError(f"slave {self.name!r}: values read or set while the FMU is not instantiated "
                        "(before setup or after terminate)")

    def _channels(self, scalars: Sequence[str], what: str) -> list[tuple[np.ndarray, Channel]]:
        """``(positions in scalars, channel)`` per FMI type, in first-appearance order."""
        groups: dict[str, list[int]] = {}
        for pos, s in enumerate(scalars):
            v = self.variables.get(s)
            if v is None:
                raise PortError(f"slave {self.name!r}: no variable {s!r}")
            groups.setdefault(v.type, []).append(pos)
        out = []
        for typ, pos in groups.items():
            if typ not in ("Real", "Integer", "Enumeration", "Boolean"):
                raise PortError(f"slave {self.name!r}: {typ} variables cannot be {what} numerically")
            out.append((np.array(pos), Channel(typ, [self.variables[scalars[p]].vr for p in pos])))
        return out

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """A function returning the current values of ``scalars`` as a new float array.

        One raw ``fmi2Get<Type>`` per FMI type into a buffer made here, status
        checked (and any error the FMU logged).
        """
        return self._reader(scalars, fresh=True)

    def transfer_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`, but the array returned is the reader's own buffer (no copy)."""
        return self._reader(scalars, fresh=False)

    def _reader(self, scalars: Sequence[str], fresh: bool) -> Callable[[], np.ndarray]:
        if not scalars:
            return lambda: np.zeros(0)
        parts = self._channels(scalars, "recorded or connected")
        names = list(scalars)
        if len(parts) == 1:
            ch = parts[0][1]
            vra, bufa, n, values, fn = ch.vr_address, ch.buffer_address, ch.n, ch.values, "fmi2Get" + ch.function
            # the positions of a single group are 0..n-1: the buffer is the result
            convert = ch.fmi_type != "Real"
            copy = fresh or convert

            def read_one() -> np.ndarray:
                raw = self._raw
                if raw is None:
                    raise self._not_instantiated()
                status = raw.get[ch.function](raw.component, vra, n, bufa)
                if status > 1 or self._errors:
                    raise self._value_error(fn, status, names)
                return values.astype(float) if convert else (values.copy() if copy else values)
            return read_one
        out = np.empty(len(scalars))
        # ch rides along: its ctypes arrays must live as long as the closure uses their addresses
        calls = [(pos, ch.function, ch.vr_address, ch.n, ch.buffer_address, ch.values, ch) for pos, ch in parts]

        def read() -> np.ndarray:
            raw = self._raw
            if raw is None:
                raise self._not_instantiated()
            for pos, f, vra, n, bufa, values, _ in calls:
                status = raw.get[f](raw.component, vra, n, bufa)
                if status > 1 or self._errors:
                    raise self._value_error("fmi2Get" + f, status, [names[p] for p in pos])
                out[pos] = values
            return out.copy() if fresh else out
        return read

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        """A function setting ``scalars`` (inputs of one FMI type) from an array.

        The values are copied into a buffer made here (Integer and Enumeration
        rounded half to even, Boolean true where non-zero) and set with one raw
        ``fmi2Set<Type>``, status checked.
        """
        vrs, typ = self._refs(scalars)
        if typ not in ("Real", "Integer", "Enumeration", "Boolean"):
            raise PortError(f"slave {self.name!r}: cannot connect {typ} inputs")
        ch = Channel(typ, vrs)
        vra, bufa, n, values, f = ch.vr_address, ch.buffer_address, ch.n, ch.values, ch.function
        fn = "fmi2Set" + f
        names = list(scalars)

        def check(raw: RawFMI2 | None) -> None:
            if raw is None or ch is None:  # (ch referenced: its buffers must live as long as this)
                raise self._not_instantiated()

        def send(status: int) -> None:
            if status > 1 or self._errors:
                raise self._value_error(fn, status, names)

        if typ == "Real":
            def write(a: np.ndarray) -> None:
                raw = self._raw
                if raw is None or ch is None:  # (ch referenced: its buffers must outlive the closure)
                    raise self._not_instantiated()
                values[:] = a
                status = raw.set["Real"](raw.component, vra, n, bufa)
                if status > 1 or self._errors:
                    raise self._value_error(fn, status, names)
            return write
        if typ == "Boolean":
            def write_bool(a: np.ndarray) -> None:
                raw = self._raw
                check(raw)
                values[:] = np.asarray(a) != 0
                send(raw.set[f](raw.component, vra, n, bufa))
            return write_bool

        def write_int(a: np.ndarray) -> None:
            raw = self._raw
            check(raw)
            values[:] = np.rint(a)
            send(raw.set[f](raw.component, vra, n, bufa))
        return write_int

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        vrs, typ = self._refs(scalars)
        if typ != "String":
            raise PortError(f"slave {self.name!r}: {typ} variables are not text")

        def read() -> list[str]:
            return [x.decode("utf-8", "replace") if isinstance(x, bytes) else ("" if x is None else str(x))
                    for x in self._fmu.getString(vrs)]
        return read

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        vrs, typ = self._refs(scalars)
        if typ != "String":
            raise PortError(f"slave {self.name!r}: {typ} inputs are not text")
        return lambda a: self._fmu.setString(vrs, [str(x) for x in a])

    def get_state(self) -> Any:
        if not self.can_get_set_state:
            raise ComponentError(f"slave {self.name!r}: the FMU cannot get/set its state (canGetAndSetFMUstate=false)")
        st = self._call("fmi2GetFMUstate", self._fmu.getFMUstate)
        try:
            return bytes(self._call("fmi2SerializeFMUstate", self._fmu.serializeFMUstate, st))
        finally:
            self._fmu.freeFMUstate(st)

    def set_state(self, state: Any) -> None:
        st = self._call("fmi2DeSerializeFMUstate", self._fmu.deSerializeFMUstate, state)
        try:
            self._call("fmi2SetFMUstate", self._fmu.setFMUstate, st)
        finally:
            self._fmu.freeFMUstate(st)
