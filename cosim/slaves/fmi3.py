"""FMI 3.0 co-simulation FMUs as slaves of the master, through fmpy's FMI 3 layer.

:class:`FMU3Slave` is the FMI 3.0 sibling of :class:`cosim.slaves.fmi2.FMUSlave`
(FMI 2.0): both derive from :class:`cosim.slaves.fmu.FMUBase`, which holds the
checks, the log and error rule, the life cycle and the state skeleton; this
module adds FMI 3's bindings and type mapping. :func:`open_fmu` reads an FMU's
``fmiVersion`` and returns the right one.

How FMI 3 maps onto the master's scalar view
--------------------------------------------
* **Types.** ``Float32``/``Float64`` are ``Real``; ``Int8`` .. ``UInt64`` are
  ``Integer``; ``Boolean``, ``String`` and ``Enumeration`` keep their names. The
  FMI 3 type of every variable is in :attr:`FMU3Slave.fmi_types`; values move
  with the getter and setter of that type. Numbers are read as float64 (Int64
  and UInt64 beyond 2**53 lose digits). ``Binary`` variables take start values
  (``bytes`` or a hex string) but are neither recorded nor connectable: they are
  left out of :attr:`~FMU3Slave.ports`.
* **Arrays.** An array variable ``x`` of shape ``(n,)`` is the vector port ``x``
  with scalars ``x[1]`` .. ``x[n]`` (the structured naming convention our FMI 2
  FMUs use, 1-based); a matrix ``A`` of shape ``(n, m)`` has scalars ``A[1,1]``,
  ``A[1,2]`` .. ``A[n,m]`` in FMI 3's row-major order, and ``A[k]`` in a
  connection picks the k-th of them. A whole array parameter may be given as a
  flat or a nested list. Sizes are those the structural parameters' start values
  give; changing a structural parameter (FMI 3 Configuration Mode) is refused.
* **Stepping.** Instantiated with ``eventModeUsed=false`` and
  ``earlyReturnAllowed=false`` and no intermediate-update callback: the FMU
  handles its events inside ``fmi3DoStep``. ``terminateSimulation`` true ends the
  run normally at the step's end (``lastSuccessfulTime``, as fmpy records it).
* **Not supported** (refused with a one-line error naming the FMU and the
  variable): Clock variables (clocked co-simulation and scheduled execution
  need event mode), model-exchange-only FMUs.
"""

from __future__ import annotations

import re
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from components.base import short_repr
from components.errors import PortError

from cosim.errors import FMUError, TerminationRequested
from cosim.slaves.base import group_ports, PortInfo, Slave, VarInfo
from cosim.slaves.fmi2 import FMUSlave
from cosim.slaves.fmu import FMUBase, start_value

__all__ = ["FMU3Slave", "open_fmu", "fmi_version", "FMI3_KIND", "element_names"]

#: Our type of each FMI 3 type (what connections and recorders see).
FMI3_KIND = {"Float32": "Real", "Float64": "Real", "Int8": "Integer", "UInt8": "Integer",
             "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer",
             "Int64": "Integer", "UInt64": "Integer", "Boolean": "Boolean", "String": "String",
             "Enumeration": "Enumeration", "Binary": "Binary", "Clock": "Clock"}
_INT_RANGE = {"Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1),
              "UInt16": (0, 2**16 - 1), "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
              "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1)}


def fmi_version(path: str | Path) -> str:
    """The ``fmiVersion`` attribute of an FMU's modelDescription.xml (``""`` if unreadable).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file; only the start of its model description is read.

    Returns
    -------
    str
        ``"2.0"``, ``"3.0"``, ..., or ``""`` when the archive or the attribute cannot be read.
    """
    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("modelDescription.xml")[:4000].decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return ""
    m = re.search(r'fmiVersion\s*=\s*["\']([^"\']*)["\']', head)
    return m.group(1) if m else ""


def open_fmu(name: str, path: str | Path) -> Slave:
    """The slave of an FMU file: :class:`FMU3Slave` for FMI 3.x, :class:`cosim.slaves.fmi1.FMU1Slave`
    for FMI 1.0, else :class:`cosim.slaves.fmi2.FMUSlave`.

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.

    Returns
    -------
    Slave
        Not yet set up (nothing loaded).
    """
    version = fmi_version(path) if Path(path).is_file() else ""
    if version.startswith("3."):
        return FMU3Slave(name, path)
    if version == "1.0":
        from cosim.slaves.fmi1 import FMU1Slave

        return FMU1Slave(name, path)
    return FMUSlave(name, path)


def element_names(name: str, shape: Sequence[int]) -> list[str]:
    """Scalar names of an array variable: ``x[1]..x[n]``; ``A[1,1], A[1,2], ..`` (row-major) for more dimensions.

    Parameters
    ----------
    name : str
        The variable's name.
    shape : sequence of int
        Its shape (``()`` for a scalar).

    Returns
    -------
    list of str
        ``[name]`` for a scalar, else one 1-based name per element in FMI 3's order.
    """
    if not shape:
        return [name]
    return [f"{name}[{','.join(str(i + 1) for i in idx)}]" for idx in np.ndindex(*shape)]


def _parse_start(text: Any, ftype: str, n: int) -> list[Any] | None:
    """Start value(s) from the XML text (arrays: space separated), as Python values; None if absent."""
    if text is None:
        return None
    if ftype == "String":
        return [str(text)] * n if n > 1 else [str(text)]
    if ftype == "Binary":
        return [bytes.fromhex(str(text))] * n
    parts = str(text).split()
    if ftype == "Boolean":
        vals: list[Any] = [p in ("true", "1") for p in parts]
    elif ftype in ("Float32", "Float64"):
        vals = [float(p) for p in parts]
    else:
        vals = [int(p) for p in parts]
    if len(vals) == 1 and n > 1:
        vals = vals * n
    return vals


def _element_clashes(md: Any, names: set[str]) -> list[str]:
    """Variables named as an element of an array (``x[1]`` beside an array ``x``): here an array's
    elements are named so, and such a variable would be hidden."""
    elements = {}
    for v in md.modelVariables:
        if v.shape and isinstance(v.name, str) and getattr(v, "alias", None) is None:
            try:
                shape = tuple(int(k) for k in v.shape)
            except (TypeError, ValueError):
                continue
            elements.update((e, v.name) for e in element_names(v.name, shape))
    return [f"variable {name!r} has the name of an element of array {elements[name]!r}"
            for name in sorted(names & set(elements))]


def _group_ports(pending: list[PortInfo | VarInfo]) -> dict[str, PortInfo]:
    """The ports: each array's, and the scalar variables grouped by the structured naming
    convention (``x[1]`` .. ``x[n]`` into the vector port ``x``, as FMI 2 FMUs are read, see
    :func:`cosim.slaves.base.group_ports`), in the order of their first variable. A group whose
    name is an array's keeps its elements as scalar ports."""
    arrays = {p.name for p in pending if isinstance(p, PortInfo)}
    scalars = [v for v in pending if isinstance(v, VarInfo)]
    grouped = group_ports(scalars)
    for key in [k for k, port in grouped.items() if k in arrays and port.scalars != [k]]:
        for sc in grouped.pop(key).scalars:
            v = next(x for x in scalars if x.name == sc)
            grouped[sc] = PortInfo(sc, v.causality, v.type, v.unit, [sc])
    first = {}
    for k, port in grouped.items():
        first[port.scalars[0]] = port
    out: dict[str, PortInfo] = {}
    for item in pending:
        port = item if isinstance(item, PortInfo) else first.get(item.name)
        if port is not None:
            out[port.name] = port
    return out


class _Array:
    """One FMI 3 variable: its value reference, type, shape and (for parameters) its value to set."""

    __slots__ = ("name", "vr", "ftype", "size", "scalars", "value")

    def __init__(self, name: str, vr: int, ftype: str, size: int, scalars: list[str],
                 value: list[Any] | None) -> None:
        self.name = name
        self.vr = vr
        self.ftype = ftype
        self.size = size
        self.scalars = scalars
        self.value = value


class FMU3Slave(FMUBase):
    """Any FMI 3.0 co-simulation FMU, through fmpy (see the module docstring for the mapping).

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.

    Attributes
    ----------
    fmi_types : dict of str to str
        The FMI 3 type of every scalar (``Float32``, ``UInt8``, ...).
    """

    fmi_major = 3
    _SCAN = False  # the FMI 2 raw scan does not apply
    #: FMI 3.0 has no input derivatives for co-simulation: ``fmi2SetRealInputDerivatives`` was
    #: removed, replaced by setting inputs in Intermediate Update Mode (the importer evaluates the
    #: input polynomial at the FMU's intermediate points), which this slave does not drive; the
    #: explicit algorithms give it the held mean of their extrapolation instead
    can_interpolate_inputs = False
    _INTERFACES = (("model exchange", "modelExchange"), ("scheduled execution", "scheduledExecution"))
    _STATE_FLAGS = ("canGetAndSetFMUstate", "canSerializeFMUstate")
    _STATE_CALLS = (("fmi3GetFMUState", "getFMUState"), ("fmi3SerializeFMUState", "serializeFMUState"),
                    ("fmi3DeserializeFMUState", "deserializeFMUState"), ("fmi3SetFMUState", "setFMUState"),
                    ("fmi3FreeFMUState", "freeFMUState"))
    _FREE_INSTANCE = "fmi3FreeInstance"

    # -- the model description ---------------------------------------------------------------
    def _check_version(self, md: Any) -> None:
        if not str(md.fmiVersion).startswith("3."):
            raise FMUError(f"slave {self.name!r}: {self.path} is FMI {md.fmiVersion}, not FMI 3")

    def _variable_problems(self, md: Any) -> list[str]:
        problems: list[str] = []
        seen: set[str] = set()
        for v in md.modelVariables:
            if not isinstance(v.name, str) or not v.name.strip():
                problems.append("a variable has an empty name")
                continue
            if v.name in seen:
                problems.append(f"variable {v.name!r} is declared twice; names must be unique")
            seen.add(v.name)
            vr = v.valueReference
            if not isinstance(vr, int) or not 0 <= vr < 2**32:
                problems.append(f"variable {v.name!r}: valueReference {vr} is outside 0..{2**32 - 1}")
        return problems + _element_clashes(md, seen)

    def _declare(self, md: Any) -> None:
        clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
        if clocks:
            raise FMUError(f"slave {self.name!r}: {self.path.name} declares Clock variable {clocks[0]!r}"
                           f"{f' (and {len(clocks) - 1} more)' if len(clocks) > 1 else ''}; FMI 3 clocks "
                           "(clocked co-simulation, event mode) are not supported")
        self.fmi_types: dict[str, str] = {}
        #: FMI 3 variable by name (arrays included), and by scalar name: (variable, flat index)
        self._vars: dict[str, _Array] = {}
        self._where: dict[str, tuple[_Array, int]] = {}
        self._vars_by_vr: dict[int, str] = {}
        #: structural parameters: value reference -> name (their values fix the array sizes)
        self._structural = {v.valueReference: v.name for v in md.modelVariables
                            if v.causality == "structuralParameter"}
        self._step_out: tuple | None = None
        #: the ports in declaration order: an array's port, or a scalar variable to group
        self._pending: list[PortInfo | VarInfo] = []
        for v in md.modelVariables:
            if getattr(v, "alias", None) is not None:  # an <Alias> of another variable
                continue
            self._add(v)
        self.ports = _group_ports(self._pending)
        del self._pending

    def _add(self, v: Any) -> None:
        ftype = v.type
        kind = FMI3_KIND.get(ftype, ftype)
        shape = tuple(int(s) for s in (v.shape or ()))
        size = int(np.prod(shape)) if shape else 1
        scalars = element_names(v.name, shape)
        unit, lo, hi = self._limits(v)
        try:
            start = _parse_start(v.start, ftype, size)
        except ValueError:
            raise FMUError(f"slave {self.name!r}: {self.path.name}: variable {v.name} has an unreadable "
                           f"start value {v.start!r} for type {ftype}") from None
        if start is not None and len(start) != size:
            raise FMUError(f"slave {self.name!r}: {self.path.name}: variable {v.name} of shape {shape} has "
                           f"{len(start)} start values, expected {size}")
        arr = _Array(v.name, v.valueReference, ftype, size, scalars, list(start) if start is not None else None)
        self._vars[v.name] = arr
        self._vars_by_vr[v.valueReference] = v.name
        desc = v.description or ""
        for i, sc in enumerate(scalars):
            self.variables[sc] = VarInfo(sc, v.causality, kind, unit, None if start is None else start[i],
                                         desc, v.valueReference, v.initial, v.variability, lo, hi)
            self.fmi_types[sc] = ftype
            self._where[sc] = (arr, i)
        causality = "parameter" if v.causality == "structuralParameter" else v.causality
        if causality in ("parameter", "input", "output") and kind != "Binary":
            if shape:
                self._pending.append(PortInfo(v.name, causality, kind, unit, list(scalars)))
            else:  # a scalar variable: grouped with its siblings x[1]..x[n] (see _group_ports)
                self._pending.append(replace(self.variables[v.name], causality=causality))

    def _declared_name(self, scalar: str) -> str | None:
        return self._where[scalar][0].name if scalar in self._where else None

    def md_shape(self, name: str) -> tuple[int, ...]:
        """Shape of FMI 3 variable ``name`` (``()`` for a scalar)."""
        v = next(v for v in self.md.modelVariables if v.name == name)
        return tuple(int(s) for s in (v.shape or ()))

    # -- life cycle ------------------------------------------------------------------------------
    def _open_library(self) -> Any:
        from fmpy.fmi3 import FMU3Slave as _Lib

        return _Lib(guid=self.md.instantiationToken, unzipDirectory=self._unzip,
                    modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _instantiate(self) -> None:
        self._call("fmi3InstantiateCoSimulation", lambda: self._fmu.instantiate(
            visible=False, loggingOn=True, eventModeUsed=False, earlyReturnAllowed=False,
            logMessage=self._logger))

    def enter_initialization(self) -> None:
        """fmi3EnterInitializationMode with the start and stop time, once."""
        if not self._in_init:
            fmu = self._live()
            self._call("fmi3EnterInitializationMode", lambda: fmu.enterInitializationMode(
                tolerance=self.tolerance, startTime=self._t0, stopTime=self._stop))
            self._in_init = True

    def _vector(self, key: str) -> tuple[list[str], tuple[int, ...]] | None:
        arr = self._vars.get(key)
        if arr is not None and (arr.size > 1 or arr.scalars != [key]):
            return arr.scalars, self.md_shape(key)
        port = self.ports.get(key)
        if arr is None and port is not None and port.size:  # scalars x[1]..x[n] grouped into port x
            return list(port.scalars), (len(port.scalars),)
        return None

    def _convert(self, scalar: str, x: Any) -> Any:
        """A start value as the FMI 3 type of ``scalar`` wants it, or a one-line FMUError naming it."""
        ftype = self.fmi_types[scalar]
        if ftype == "Binary":
            if isinstance(x, (bytes, bytearray)):
                return bytes(x)
            if isinstance(x, str):
                try:
                    return bytes.fromhex(x)
                except ValueError:
                    raise FMUError(f"slave {self.name!r}: parameter {scalar} = {short_repr(x)}: expected bytes or a hex "
                                   "string") from None
            raise FMUError(f"slave {self.name!r}: parameter {scalar} = {short_repr(x)}: expected a Binary")
        kind = FMI3_KIND[ftype]
        x = start_value(f"slave {self.name!r}", scalar, kind, ftype, x)
        if kind in ("Integer", "Enumeration") and ftype in _INT_RANGE \
                and not _INT_RANGE[ftype][0] <= x <= _INT_RANGE[ftype][1]:
            lo, hi = _INT_RANGE[ftype]
            raise FMUError(f"slave {self.name!r}: parameter {scalar} = {short_repr(x)} does not fit {ftype} [{lo}, {hi}]")
        return x

    def _set_start(self, key: str, value: Any, items: list[tuple[str, Any, Any]]) -> None:
        """Set whole FMI 3 variables (an element: the others as they are); structural ones must keep their value."""
        fmu = self._live()
        touched: list[_Array] = []
        for sc, _, x in items:
            arr, i = self._where[sc]
            if arr.vr in self._structural and (arr.value is None or x != arr.value[i]):
                raise FMUError(f"slave {self.name!r}: {sc} is a structural parameter (it fixes array sizes); "
                               f"changing it from {arr.value[i] if arr.value else '?'} is not supported "
                               "(FMI 3 Configuration Mode)")
            if arr.value is None:
                arr.value = [x] * arr.size if arr.size == 1 else self._current(arr)
            arr.value[i] = x
            if arr not in touched:
                touched.append(arr)
        for arr in touched:
            if arr.vr in self._structural:
                continue
            what = "parameter" if self.variables[arr.scalars[0]].causality == "parameter" else "start value"
            self._call(f"setting {what} {key} = {short_repr(value)}", getattr(fmu, self._method("set", arr.ftype)),
                       [arr.vr], list(arr.value))

    def _current(self, arr: _Array) -> list[Any]:
        """The FMU's current values of a whole variable (fmpy's getter, under the error rule)."""
        get = getattr(self._live(), self._method("get", arr.ftype))
        return list(self._value_call(f"fmi3{self._method('Get', arr.ftype)}", [arr.name], get, [arr.vr], arr.size))

    @staticmethod
    def _method(prefix: str, ftype: str) -> str:
        """fmpy's getter or setter of an FMI 3 type (Enumerations move as Int64)."""
        return f"{prefix}{'Int64' if ftype == 'Enumeration' else ftype}"

    def _step_outputs(self) -> tuple:
        """The out-arguments of fmi3DoStep, made once (a step costs no allocation)."""
        from ctypes import byref

        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._step_out = (flags, fmi3Boolean(True), tuple(byref(x) for x in flags))
        return self._step_out

    def do_step(self, t: float, h: float) -> None:
        """fmi3DoStep under the error rule; ``terminateSimulation`` true ends the run (TerminationRequested)."""
        fmu = self._fmu
        if fmu is None:
            raise self._step_not_instantiated(t)
        (event, term, early, last), no_set_prior, refs = self._step_out or self._step_outputs()
        term.value = early.value = False
        last.value = t + h
        self._log.clear()
        self._errors = 0
        status = 0
        try:
            fmu.fmi3DoStep(fmu.component, t, h, no_set_prior, *refs)
        except Exception as exc:  # fmpy raises for a status above warning
            status = getattr(exc, "status", 3)
            if not (status == 2 and term.value and not self._errors):
                raise self._step_error(t, "fmi3DoStep", status, exc) from None
        if self._errors:  # logged an error, returned OK or warning
            raise self._step_error(t, "fmi3DoStep", status)
        if term.value:
            # fmpy records the row at the step's end (or at lastSuccessfulTime after an early return)
            tl = float(last.value) if early.value else t + h
            why = next((m for m in reversed(self._log) if "Traceback" not in m), "")
            raise TerminationRequested(
                f"slave {self.name!r} requested termination at t={tl:.9g} s (terminateSimulation in "
                f"fmi3DoStep from t={t:.9g} s{', status discard' if status == 2 else ''})"
                f"{': ' + why if why else ''}", slave=self.name, time=tl)

    # -- values ------------------------------------------------------------------------------------
    def _plan(self, scalars: Sequence[str]) -> list[tuple[str, list[int], list[int], np.ndarray, np.ndarray, int]]:
        """Per FMI type: value references, element counts, and where each wanted scalar sits
        in the concatenated values (``pos`` in the output, ``at`` in the values)."""
        groups: dict[str, dict[int, _Array]] = {}
        for s in scalars:
            if s not in self._where:
                raise PortError(f"slave {self.name!r}: no variable {s!r}")
            arr, _ = self._where[s]
            groups.setdefault(arr.ftype, {})[arr.vr] = arr
        plan = []
        for ftype, arrs in groups.items():
            offset, base = 0, {}
            for vr, arr in arrs.items():
                base[vr] = offset
                offset += arr.size
            pos = [k for k, s in enumerate(scalars) if self._where[s][0].ftype == ftype]
            at = np.array([base[self._where[scalars[k]][0].vr] + self._where[scalars[k]][1] for k in pos])
            plan.append((ftype, list(arrs), [a.size for a in arrs.values()], np.array(pos), at, offset))
        return plan

    def _buffers(self, ftype: str, vrs: list[int], total: int) -> tuple[np.ndarray, Callable[[], None],
                                                                         Callable[[], None]]:
        """A value buffer for one type's value references (a numpy view on cached ctypes
        arrays) and the functions getting it from and putting it into the FMU (raw
        fmi3Get/fmi3Set through fmpy, under the error rule)."""
        from ctypes import c_size_t

        import fmpy.fmi3 as f3

        ctype = f3.fmi3Int64 if ftype == "Enumeration" else getattr(f3, f"fmi3{ftype}")
        getter, setter = (f"fmi3{self._method(p, ftype)}" for p in ("Get", "Set"))
        vr_arr = (f3.fmi3ValueReference * len(vrs))(*vrs)
        buf = (ctype * total)()
        view = np.ctypeslib.as_array(buf)
        nvr, nval = c_size_t(len(vrs)), c_size_t(total)
        names = [self._vars_by_vr[vr] for vr in vrs]

        def get() -> None:
            fmu = self._fmu
            if fmu is None:
                raise self._not_instantiated()
            self._value_call(getter, names, getattr(fmu, getter), fmu.component, vr_arr, nvr, buf, nval)

        def put() -> None:
            fmu = self._fmu
            if fmu is None:
                raise self._not_instantiated()
            self._value_call(setter, names, getattr(fmu, setter), fmu.component, vr_arr, nvr, buf, nval)
        return view, get, put

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """A function returning the current values of ``scalars`` as a new float array (one get per FMI type)."""
        if not scalars:
            return lambda: np.zeros(0)
        for s in scalars:
            k = self.variables[s].type if s in self.variables else None
            if k in ("String", "Binary"):
                raise PortError(f"slave {self.name!r}: {k} variable {s} cannot be recorded or connected numerically")
        plan = []
        for ft, vrs, _, pos, at, total in self._plan(scalars):
            view, get, _ = self._buffers(ft, vrs, total)
            plan.append((get, view, pos, at))
        n = len(scalars)
        if len(plan) == 1 and np.array_equal(plan[0][2], np.arange(n)):
            get, view, _, at = plan[0]

            def read_one() -> np.ndarray:
                get()
                return view[at].astype(float)
            return read_one

        def read() -> np.ndarray:
            out = np.empty(n)
            for get, view, pos, at in plan:
                get()
                out[pos] = view[at]
            return out
        return read

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        """A function setting ``scalars`` from an array: one set per FMI type of whole variables
        (an element's variable read first, so its other elements keep their values)."""
        for s in scalars:
            k = self.variables[s].type if s in self.variables else None
            if k in ("String", "Binary"):
                raise PortError(f"slave {self.name!r}: cannot connect {k} input {s} numerically")
        steps = []
        for ftype, vrs, _, pos, at, total in self._plan(scalars):
            view, get, put = self._buffers(ftype, vrs, total)
            whole = sorted(at.tolist()) == list(range(total))
            kind = FMI3_KIND[ftype]
            conv = (lambda x: x) if kind == "Real" else (lambda x: np.asarray(x) != 0) if kind == "Boolean" \
                else np.rint
            steps.append((get, put, view, pos, at, whole, conv))

        def write(a: np.ndarray) -> None:
            a = np.asarray(a, dtype=float)
            for get, put, view, pos, at, whole, conv in steps:
                if not whole:  # a part of an array: read the rest first (FMI 3 sets whole arrays)
                    get()
                view[at] = conv(a[pos])
                put()
        return write

    def _text_plan(self, scalars: Sequence[str], what: str) -> list:
        for s in scalars:
            if self.fmi_types.get(s) != "String":
                raise PortError(f"slave {self.name!r}: {self.fmi_types.get(s, 'unknown')} {what} {s} is not text")
        return self._plan(scalars)

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        """A function returning String variables ``scalars`` (fmi3GetString, under the error rule)."""
        plan = self._text_plan(scalars, "variable")
        n = len(scalars)

        def read() -> list[str]:
            fmu = self._live()
            out = [""] * n
            for _, vrs, _, pos, at, total in plan:
                names = [self._vars_by_vr[vr] for vr in vrs]
                vals = self._value_call("fmi3GetString", names, fmu.getString, vrs, total)
                for p, i in zip(pos, at):
                    out[p] = "" if vals[i] is None else str(vals[i])
            return out
        return read

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        """A function setting String inputs ``scalars`` (fmi3SetString of whole variables, under the error rule)."""
        plan = self._text_plan(scalars, "input")

        def write(a: Sequence[str]) -> None:
            fmu = self._live()
            for _, vrs, _, pos, at, total in plan:
                names = [self._vars_by_vr[vr] for vr in vrs]
                whole = sorted(at.tolist()) == list(range(total))
                vals = [""] * total if whole else list(self._value_call("fmi3GetString", names, fmu.getString,
                                                                        vrs, total))
                for p, i in zip(pos, at):
                    vals[i] = str(a[p])
                self._value_call("fmi3SetString", names, fmu.setString, vrs, vals)
        return write
