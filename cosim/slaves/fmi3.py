"""FMI 3.0 co-simulation FMUs as slaves of the master, through fmpy's FMI 3 layer.

:class:`FMU3Slave` implements the same :class:`cosim.slaves.base.Slave` interface as
:class:`cosim.slaves.base.FMUSlave` (FMI 2.0). :func:`open_fmu` reads an FMU's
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

import os
import re
import zipfile
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from components.errors import ComponentError, PortError

from cosim.errors import one_line, FMUError, SlaveStepError, TerminationRequested
from cosim.slaves.archive import C_IDENTIFIER, read_description, safe_extract
from cosim.slaves.base import FMUSlave, PortInfo, Slave, VarInfo, mark_fmu_loaded, start_value

__all__ = ["FMU3Slave", "open_fmu", "fmi_version", "FMI3_KIND", "element_names"]

#: Our type of each FMI 3 type (what connections and recorders see).
FMI3_KIND = {"Float32": "Real", "Float64": "Real", "Int8": "Integer", "UInt8": "Integer",
             "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer",
             "Int64": "Integer", "UInt64": "Integer", "Boolean": "Boolean", "String": "String",
             "Enumeration": "Enumeration", "Binary": "Binary", "Clock": "Clock"}
_INT_RANGE = {"Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1),
              "UInt16": (0, 2**16 - 1), "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
              "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1)}
_LIVE: list[Any] = []  # FMU instances stay referenced until exit (see FMUSlave.terminate)


def fmi_version(path: str | Path) -> str:
    """The ``fmiVersion`` attribute of an FMU's modelDescription.xml (``""`` if unreadable)."""
    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("modelDescription.xml")[:4000].decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return ""
    m = re.search(r'fmiVersion\s*=\s*["\']([^"\']*)["\']', head)
    return m.group(1) if m else ""


def open_fmu(name: str, path: str | Path) -> Slave:
    """The slave of an FMU file: :class:`FMU3Slave` for FMI 3.x, else :class:`cosim.slaves.base.FMUSlave`."""
    if Path(path).is_file() and fmi_version(path).startswith("3."):
        return FMU3Slave(name, path)
    return FMUSlave(name, path)


def element_names(name: str, shape: Sequence[int]) -> list[str]:
    """Scalar names of an array variable: ``x[1]..x[n]``; ``A[1,1], A[1,2], ..`` (row-major) for more dimensions."""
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


class FMU3Slave(Slave):
    """Any FMI 3.0 co-simulation FMU, through fmpy (see the module docstring for the mapping).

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
        md = read_description(self.path, f"slave {name!r}", scan=False)  # the FMI 2 raw scan does not apply
        if not str(md.fmiVersion).startswith("3."):
            raise FMUError(f"slave {name!r}: {self.path} is FMI {md.fmiVersion}, not FMI 3")
        if md.coSimulation is None:
            kinds = [k for k, v in (("model exchange", md.modelExchange),
                                    ("scheduled execution", md.scheduledExecution)) if v is not None]
            raise FMUError(f"slave {name!r}: {self.path.name} has no co-simulation interface "
                           f"({' and '.join(kinds) or 'none'} only); only FMI 3 co-simulation is supported")
        ident = md.coSimulation.modelIdentifier
        if not isinstance(ident, str) or not C_IDENTIFIER.fullmatch(ident):
            # the modelIdentifier names the shared library: "../x", "/abs", "a\\b" could load one
            # from outside the archive
            raise FMUError(f"slave {name!r}: {self.path}: modelIdentifier {ident!r} is not a C identifier; "
                           "refusing to load a library by that name")
        seen: set[str] = set()
        for v in md.modelVariables:
            if not isinstance(v.name, str) or not v.name.strip():
                raise FMUError(f"slave {name!r}: {self.path.name}: invalid modelDescription.xml: a variable "
                               "has an empty name")
            if v.name in seen:
                raise FMUError(f"slave {name!r}: {self.path.name}: invalid modelDescription.xml: variable "
                               f"{v.name!r} is declared twice; names must be unique")
            seen.add(v.name)
            vr = v.valueReference
            if not isinstance(vr, int) or not 0 <= vr < 2**32:
                raise FMUError(f"slave {name!r}: {self.path.name}: invalid modelDescription.xml: variable "
                               f"{v.name!r}: valueReference {vr} is outside 0..{2**32 - 1}")
        clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
        if clocks:
            raise FMUError(f"slave {name!r}: {self.path.name} declares Clock variable {clocks[0]!r}"
                           f"{f' (and {len(clocks) - 1} more)' if len(clocks) > 1 else ''}; FMI 3 clocks "
                           "(clocked co-simulation, event mode) are not supported")
        self.md = md
        self.model_name = md.modelName
        self.variables: dict[str, VarInfo] = {}
        #: FMI 3 type of every scalar (``Float32``, ``UInt8``, ...)
        self.fmi_types: dict[str, str] = {}
        #: FMI 3 variable by name (arrays included), and by scalar name: (variable, flat index)
        self._vars: dict[str, _Array] = {}
        self._where: dict[str, tuple[_Array, int]] = {}
        self._vars_by_vr: dict[int, str] = {}
        #: structural parameters: value reference -> name (their values fix the array sizes)
        self._structural = {v.valueReference: v.name for v in md.modelVariables
                            if v.causality == "structuralParameter"}
        self.ports: dict[str, PortInfo] = {}
        for v in md.modelVariables:
            if getattr(v, "alias", None) is not None:  # an <Alias> of another variable
                continue
            self._add(v)
        self._fmu = None
        self._unzip = None
        self._log: list[str] = []
        self._errors = 0
        self._in_init = False
        self._t0 = 0.0

    def _add(self, v: Any) -> None:
        dt = v.declaredType
        ftype = v.type
        kind = FMI3_KIND.get(ftype, ftype)
        shape = tuple(int(s) for s in (v.shape or ()))
        size = int(np.prod(shape)) if shape else 1
        scalars = element_names(v.name, shape)
        unit = v.unit or (dt.unit if dt is not None and getattr(dt, "unit", None) else "") or ""
        lo = _num(v.min if v.min is not None else getattr(dt, "min", None))
        hi = _num(v.max if v.max is not None else getattr(dt, "max", None))
        if ftype == "Enumeration" and dt is not None and getattr(dt, "items", None):
            values = [int(it.value) for it in dt.items]
            lo = min(values) if lo is None else lo
            hi = max(values) if hi is None else hi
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
            self.ports[v.name] = PortInfo(v.name, causality, kind, unit, list(scalars))

    # -- capabilities --------------------------------------------------------------------
    @property
    def can_get_set_state(self) -> bool:
        cs = self.md.coSimulation
        return bool(cs.canGetAndSetFMUstate and cs.canSerializeFMUstate)

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        deps = {u.variable.name: u.dependencies for u in self.md.outputs}
        return all(s in self._where and deps.get(self._where[s][0].name) == [] for s in scalars)

    # -- FMI calls with the FMU's own log in the error -----------------------------------
    def _call(self, what: str, fn: Callable, *args: Any) -> Any:
        self._log.clear()
        self._errors = 0
        try:
            out = fn(*args)
        except Exception as exc:
            raise FMUError(f"slave {self.name!r}: {what} failed: {self._detail() or exc}") from None
        if self._errors:
            raise FMUError(f"slave {self.name!r}: {what} failed: {self._detail()}")
        return out

    def _detail(self) -> str:
        return "; ".join(m for m in self._log if "Traceback" not in m)[-400:]

    def _logger(self, env: Any, status: int, category: Any, message: Any) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        if status >= 1:
            self._log.append(text.strip())
        if status >= 3:
            self._errors += 1

    # -- life cycle ---------------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        from fmpy.fmi3 import FMU3Slave as _Lib

        self._unzip = safe_extract(self.path, f"slave {self.name!r}")  # size, ratio and entry checks
        mark_fmu_loaded(self._unzip)
        self._t0, self._stop = float(start_time), float(stop_time)
        cwd = os.getcwd()
        try:
            self._fmu = _Lib(guid=self.md.instantiationToken, unzipDirectory=self._unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        except Exception as exc:
            raise FMUError(f"slave {self.name!r}: cannot load the binary of {self.path} for this platform: "
                           f"{one_line(exc, limit=300)}") from None
        finally:
            if os.getcwd() != cwd:  # fmpy changes into the library's folder and may stay there on failure
                os.chdir(cwd)
        self._call("fmi3InstantiateCoSimulation", lambda: self._fmu.instantiate(
            visible=False, loggingOn=True, eventModeUsed=False, earlyReturnAllowed=False,
            logMessage=self._logger))
        self._in_init = False

    def enter_initialization(self) -> None:
        """fmi3EnterInitializationMode with the start and stop time, once."""
        if not self._in_init:
            self._call("fmi3EnterInitializationMode", lambda: self._fmu.enterInitializationMode(
                startTime=self._t0, stopTime=self._stop))
            self._in_init = True

    def set_parameters(self, values: dict[str, Any]) -> None:
        for key, val in values.items():
            if key in self._vars and (self._vars[key].size > 1 or self._vars[key].scalars != [key]):
                arr = self._vars[key]
                flat = list(np.asarray(val, dtype=object).ravel()) if not isinstance(val, (str, bytes)) else [val]
                if len(flat) == 1 and arr.size > 1:
                    flat = flat * arr.size
                if len(flat) != arr.size:
                    raise FMUError(f"slave {self.name!r}: parameter {key} = {val!r}: expected {arr.size} values "
                                   f"(shape {self.md_shape(key)})")
                items = [(arr, i, x, arr.scalars[i]) for i, x in enumerate(flat)]
            elif key in self._where:
                arr, i = self._where[key]
                items = [(arr, i, val, key)]
            else:
                known = ", ".join(n for n, p in self.ports.items() if p.causality == "parameter")
                raise FMUError(f"slave {self.name!r}: no parameter {key!r}; parameters are: {known or '(none)'}")
            touched: list[_Array] = []
            for arr, i, x, sc in items:
                x = self._convert(sc, arr.ftype, x)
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
                self._call(f"setting {what} {key} = {val!r}", self._setter(arr.ftype), [arr.vr], list(arr.value))

    def md_shape(self, name: str) -> tuple[int, ...]:
        """Shape of FMI 3 variable ``name`` (``()`` for a scalar)."""
        v = next(v for v in self.md.modelVariables if v.name == name)
        return tuple(int(s) for s in (v.shape or ()))

    def _current(self, arr: _Array) -> list[Any]:
        return list(self._getter(arr.ftype)([arr.vr], arr.size))

    def _convert(self, name: str, ftype: str, x: Any) -> Any:
        """A start value as FMI 3 type ``ftype`` wants it, or a one-line FMUError naming the variable."""
        kind = FMI3_KIND[ftype]
        bad = FMUError(f"slave {self.name!r}: parameter {name} = {x!r}: expected "
                       f"{'an' if ftype[0] in 'IUE' else 'a'} {ftype}")
        if ftype == "Binary":
            if isinstance(x, (bytes, bytearray)):
                return bytes(x)
            if isinstance(x, str):
                try:
                    return bytes.fromhex(x)
                except ValueError:
                    raise FMUError(f"slave {self.name!r}: parameter {name} = {x!r}: expected bytes or a hex string") from None
            raise bad
        x = start_value(f"slave {self.name!r}", name, kind, ftype, x)
        if kind in ("Integer", "Enumeration") and ftype in _INT_RANGE \
                and not _INT_RANGE[ftype][0] <= x <= _INT_RANGE[ftype][1]:
            lo, hi = _INT_RANGE[ftype]
            raise FMUError(f"slave {self.name!r}: parameter {name} = {x!r} does not fit {ftype} [{lo}, {hi}]")
        return x

    def _getter(self, ftype: str) -> Callable:
        name = "getInt64" if ftype == "Enumeration" else f"get{ftype}"
        return getattr(self._fmu, name)

    def _setter(self, ftype: str) -> Callable:
        name = "setInt64" if ftype == "Enumeration" else f"set{ftype}"
        return getattr(self._fmu, name)

    def initialize(self) -> None:
        self.enter_initialization()
        self._call("fmi3ExitInitializationMode", self._fmu.exitInitializationMode)

    def _step_outputs(self) -> tuple:
        """The out-arguments of fmi3DoStep, made once (a step costs no allocation)."""
        from ctypes import byref

        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._step_out = (flags, fmi3Boolean(True), tuple(byref(x) for x in flags))
        return self._step_out

    def do_step(self, t: float, h: float) -> None:
        (event, term, early, last), no_set_prior, refs = getattr(self, "_step_out", None) or self._step_outputs()
        term.value = early.value = False
        last.value = t + h
        self._log.clear()
        self._errors = 0
        status = 0
        try:
            self._fmu.fmi3DoStep(self._fmu.component, t, h, no_set_prior, *refs)
        except Exception as exc:
            status = getattr(exc, "status", 3)
            if not (status == 2 and term.value and not self._errors):
                detail = next((m for m in reversed(self._log) if "Traceback" not in m), str(exc))
                raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {detail}",
                                     slave=self.name, time=t) from None
        if self._errors:
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {self._detail()}",
                                 slave=self.name, time=t)
        if term.value:
            # fmpy records the row at the step's end (or at lastSuccessfulTime after an early return)
            tl = float(last.value) if early.value else t + h
            why = next((m for m in reversed(self._log) if "Traceback" not in m), "")
            raise TerminationRequested(
                f"slave {self.name!r} requested termination at t={tl:.9g} s (terminateSimulation in "
                f"fmi3DoStep from t={t:.9g} s{', status discard' if status == 2 else ''})"
                f"{': ' + why if why else ''}", slave=self.name, time=tl)

    def terminate(self) -> None:
        if self._fmu is not None:
            fmu, self._fmu = self._fmu, None
            try:
                fmu.terminate()
            except Exception:
                pass
            try:
                # free the instance, never unload the library (see FMUSlave.terminate)
                fmu.fmi3FreeInstance(fmu.component)
            except Exception:
                pass
            _LIVE.append(fmu)
        self._unzip = None

    # -- values ------------------------------------------------------------------------------------
    def _plan(self, scalars: Sequence[str]) -> list[tuple[str, list[int], list[int], np.ndarray]]:
        """Per FMI type: value references, element counts, and where each wanted scalar sits
        in the concatenated values (``pos`` in the output, ``at`` in the values)."""
        groups: dict[str, dict[int, _Array]] = {}
        for s in scalars:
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

    def _buffers(self, ftype: str, vrs: list[int], total: int) -> tuple[Any, Any, np.ndarray, Callable, Callable]:
        """Cached ctypes arrays for one type's value references and values (a numpy view on the
        values), and the raw fmi3Get/fmi3Set functions' names' callers (status checked by fmpy)."""
        from ctypes import c_size_t

        import fmpy.fmi3 as f3

        ctype = f3.fmi3Int64 if ftype == "Enumeration" else getattr(f3, f"fmi3{ftype}")
        name = "Int64" if ftype == "Enumeration" else ftype
        vr_arr = (f3.fmi3ValueReference * len(vrs))(*vrs)
        buf = (ctype * total)()
        view = np.ctypeslib.as_array(buf)
        nvr, nval = c_size_t(len(vrs)), c_size_t(total)

        names = ", ".join(self._vars_by_vr[vr] for vr in vrs)

        def get() -> None:
            fmu = self._fmu
            k = len(self._log)
            try:
                getattr(fmu, f"fmi3Get{name}")(fmu.component, vr_arr, nvr, buf, nval)
            except Exception as exc:
                why = "; ".join(self._log[k:])[-400:]
                raise FMUError(f"slave {self.name!r}: fmi3Get{name} of {names} failed: {why or exc}") from None

        def put() -> None:
            fmu = self._fmu
            k = len(self._log)
            try:
                getattr(fmu, f"fmi3Set{name}")(fmu.component, vr_arr, nvr, buf, nval)
            except Exception as exc:
                why = "; ".join(self._log[k:])[-400:]
                raise FMUError(f"slave {self.name!r}: fmi3Set{name} of {names} failed: {why or exc}") from None
        return vr_arr, buf, view, get, put

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        if not scalars:
            return lambda: np.zeros(0)
        for s in scalars:
            k = self.variables[s].type
            if k in ("String", "Binary"):
                raise PortError(f"slave {self.name!r}: {k} variable {s} cannot be recorded or connected numerically")
        plan = []
        for ft, vrs, _, pos, at, total in self._plan(scalars):
            _, _, view, get, _ = self._buffers(ft, vrs, total)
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
        for s in scalars:
            k = self.variables[s].type
            if k in ("String", "Binary"):
                raise PortError(f"slave {self.name!r}: cannot connect {k} input {s} numerically")
        steps = []
        for ftype, vrs, _, pos, at, total in self._plan(scalars):
            _, _, view, get, put = self._buffers(ftype, vrs, total)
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

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        for s in scalars:
            if self.fmi_types[s] != "String":
                raise PortError(f"slave {self.name!r}: {self.fmi_types[s]} variable {s} is not text")
        plan = self._plan(scalars)
        n = len(scalars)

        def read() -> list[str]:
            out = [""] * n
            for _, vrs, _, pos, at, total in plan:
                vals = self._fmu.getString(vrs, total)
                for p, i in zip(pos, at):
                    out[p] = "" if vals[i] is None else str(vals[i])
            return out
        return read

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        for s in scalars:
            if self.fmi_types[s] != "String":
                raise PortError(f"slave {self.name!r}: {self.fmi_types[s]} input {s} is not text")
        plan = self._plan(scalars)

        def write(a: Sequence[str]) -> None:
            for _, vrs, _, pos, at, total in plan:
                whole = sorted(at.tolist()) == list(range(total))
                vals = [""] * total if whole else list(self._fmu.getString(vrs, total))
                for p, i in zip(pos, at):
                    vals[i] = str(a[p])
                self._fmu.setString(vrs, vals)
        return write

    # -- state ---------------------------------------------------------------------------------------
    def get_state(self) -> Any:
        if not self.can_get_set_state:
            raise ComponentError(f"slave {self.name!r}: the FMU cannot get/set and serialize its state "
                                 "(canGetAndSetFMUState/canSerializeFMUState false)")
        st = self._call("fmi3GetFMUState", self._fmu.getFMUState)
        try:
            return bytes(self._call("fmi3SerializeFMUState", self._fmu.serializeFMUState, st))
        finally:
            self._fmu.freeFMUState(st)

    def set_state(self, state: Any) -> None:
        st = self._call("fmi3DeserializeFMUState", self._fmu.deserializeFMUState, state)
        try:
            self._call("fmi3SetFMUState", self._fmu.setFMUState, st)
        finally:
            self._fmu.freeFMUState(st)


def _num(x: Any) -> float | None:
    if x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return int(x) if isinstance(x, str) and re.fullmatch(r"[+-]?\d+", x.strip()) else v
