"""FMI 2.0 co-simulation FMUs as slaves: :class:`FMUSlave`, the FMI 2.0 bindings on :class:`cosim.slaves.fmu.FMUBase`.

Any FMI 2.0 co-simulation FMU, ours or a third party's, through fmpy; its ports
come from the model description (``x[1]..x[n]`` grouped into the vector port
``x``, :func:`cosim.slaves.base.group_ports`). Types are FMI 2.0's own: ``Real``,
``Integer``, ``Enumeration`` (set and read as integers), ``Boolean``, ``String``.

The hot path (:mod:`cosim.slaves.fastfmi`): each reader and writer owns a
value-reference array and a value buffer made once, and calls the FMU's own
``fmi2Get<Type>`` / ``fmi2Set<Type>`` / ``fmi2DoStep`` function pointers, no
allocation per call; every call is checked by the error rule of
:mod:`cosim.slaves.fmu`. Strings and the other calls go through fmpy.
"""

from __future__ import annotations

import zipfile
from ctypes import c_int
from pathlib import Path
from typing import Any, Callable, Sequence
from xml.etree import ElementTree

import numpy as np

from components.base import short_repr
from components.errors import PortError

from cosim.errors import FMUError, TerminationRequested
from cosim.slaves.archive import validate_variables
from cosim.slaves.base import group_ports, VarInfo
from cosim.slaves.fastfmi import Channel, RawFMI2
from cosim.slaves.fmu import FMUBase, carries_own_binary, start_value

__all__ = ["FMUSlave", "annotated_input_order"]

_NUMERIC = ("Real", "Integer", "Enumeration", "Boolean")


def annotated_input_order(path: Path) -> int | None:
    """``maxOrder`` of ``<VendorAnnotations><Tool name="hooptruss-cosim"><InputDerivatives>`` in the FMU at
    ``path`` (an integer >= 1), or None when absent or not such an integer."""
    try:
        with zipfile.ZipFile(path) as z:
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ElementTree.ParseError):
        return None
    el = root.find("VendorAnnotations/Tool[@name='hooptruss-cosim']/InputDerivatives")
    text = el.get("maxOrder", "") if el is not None else ""
    return int(text) if text.isdigit() and int(text) >= 1 else None


def _import_builder_first() -> None:
    """Import the installed pythonfmu before any FMU can put its private copy on ``sys.path``
    (see :func:`fmus.adapter.pythonfmu_builder`); harmless where pythonfmu is absent."""
    try:
        import pythonfmu.builder  # noqa: F401
    except ImportError:
        pass


class FMUSlave(FMUBase):
    """Any FMI 2.0 co-simulation FMU, through fmpy (see the module docstring).

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    """

    fmi_major = 2
    _SCAN = True
    _INTERFACES = (("model exchange", "modelExchange"),)
    _STATE_FLAGS = ("canGetAndSetFMUstate", "canSerializeFMUstate")
    _STATE_CALLS = (("fmi2GetFMUstate", "getFMUstate"), ("fmi2SerializeFMUstate", "serializeFMUstate"),
                    ("fmi2DeSerializeFMUstate", "deSerializeFMUstate"), ("fmi2SetFMUstate", "setFMUstate"),
                    ("fmi2FreeFMUstate", "freeFMUstate"))
    _FREE_INSTANCE = "fmi2FreeInstance"
    #: the prefix of the FMI function names in messages (``fmi2GetReal``, ...)
    _FN = "fmi2"
    #: the C type of the version's Boolean (FMI 2.0: an int)
    _BOOLEAN: Any = c_int

    # -- the model description ---------------------------------------------------------------
    def _check_version(self, md: Any) -> None:
        if md.fmiVersion != "2.0":
            raise FMUError(f"slave {self.name!r}: {self.path} is FMI {md.fmiVersion}; only FMI 2.0 is supported "
                           "by this class (cosim.slaves.fmi3.open_fmu picks the class of a file)")

    def _variable_problems(self, md: Any) -> list[str]:
        return validate_variables(md.modelVariables)

    def _declare(self, md: Any) -> None:
        for v in md.modelVariables:
            unit, lo, hi = self._limits(v)
            self.variables[v.name] = VarInfo(v.name, v.causality, v.type, unit, v.start, v.description or "",
                                             v.valueReference, v.initial, v.variability, lo, hi)
        self.ports = group_ports([v for v in self.variables.values()
                                  if v.causality in ("parameter", "input", "output")])
        self._raw: RawFMI2 | None = None  # the hot path's raw functions, while instantiated
        self._callbacks: Any = None

    @property
    def can_interpolate_inputs(self) -> bool:  # type: ignore[override]
        """Whether the FMU declares ``canInterpolateInputs`` (FMI 2.0): :meth:`derivative_writer` then
        sets its Real inputs' time derivatives (``fmi2SetRealInputDerivatives``)."""
        return bool(getattr(self.md.coSimulation, "canInterpolateInputs", False))

    @property
    def max_input_derivative_order(self) -> int | None:
        """The highest input derivative order the FMU takes, or None when it does not say (FMI 2.0 has no
        attribute for it; hooptruss-cosim's FMUs name it in a tool annotation, :func:`annotated_input_order`):
        an explicit algorithm's extrapolation sends no higher order."""
        if not self.can_interpolate_inputs:
            return None
        if not hasattr(self, "_max_input_order"):
            self._max_input_order = annotated_input_order(self.path)
        return self._max_input_order

    def derivative_writer(self, scalars: Sequence[str], order: int) -> Callable[[np.ndarray], None]:
        """A function setting the ``order``-th time derivative of Real inputs ``scalars``
        (``fmi2SetRealInputDerivatives``, under the error rule), for the next step.

        Raises
        ------
        PortError
            The FMU does not declare ``canInterpolateInputs``, a scalar is not a Real input, or
            ``order`` is not an integer >= 1.
        """
        if not self.can_interpolate_inputs:
            raise PortError(f"slave {self.name!r}: its inputs take no time derivatives (the FMU does not declare "
                            "canInterpolateInputs)")
        bad = [s for s in scalars if s not in self.variables or self.variables[s].type != "Real"
               or self.variables[s].causality != "input"]
        if bad:
            raise PortError(f"slave {self.name!r}: input derivatives are for Real inputs; "
                            f"{', '.join(bad[:3])} {'is' if len(bad) == 1 else 'are'} not")
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
            raise PortError(f"slave {self.name!r}: input derivative order {order!r}: expected an integer >= 1")
        vrs = [self.variables[s].vr for s in scalars]
        orders = [int(order)] * len(vrs)
        names = list(scalars)

        def write(a: np.ndarray) -> None:
            fmu = self._live()
            self._value_call(self._FN + "SetRealInputDerivatives", names, fmu.setRealInputDerivatives, vrs, orders,
                             [float(x) for x in a])
        return write

    def direct_inputs(self, scalar: str) -> frozenset[str] | None:
        """The inputs output ``scalar`` depends on directly (``<ModelStructure>``), None for all of them."""
        for u in self.md.outputs:
            if u.variable.name == scalar:
                if u.dependencies is None:
                    return None
                return frozenset(v.name for v in u.dependencies if v.causality == "input")
        return None  # not listed in <Outputs>: assume the worst

    # -- life cycle ------------------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        """Extract, load and instantiate the FMU; fmi2SetupExperiment from ``start_time``."""
        _import_builder_first()
        super().setup(start_time, stop_time)

    def _open_library(self) -> Any:
        from fmpy.fmi2 import FMU2Slave

        return FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzip,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _own_binary(self) -> bool:
        """Whether this FMU runs our own binary (its raw calls then keep the GIL: it takes it anyway)."""
        return carries_own_binary(self._unzip)

    def _instantiate(self) -> None:
        from ctypes import byref

        from fmpy.fmi2 import (calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.componentEnvironment = self._log_route()  # the log reaches this slave (see FMUSlaveBase._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(cb))
        except Exception:  # pragma: no cover - optional in fmpy
            pass
        self._callbacks = cb  # keep alive: the FMU holds pointers into it
        self._call("fmi2Instantiate", self._fmu.instantiate, False, cb, True)
        self._raw = RawFMI2(self._fmu.dll, self._fmu.component, holds_gil=self._own_binary())
        self._call("fmi2SetupExperiment", lambda: self._fmu.setupExperiment(tolerance=self.tolerance,
                                                                            startTime=self._t0))

    def enter_initialization(self) -> None:
        """fmi2EnterInitializationMode, once (start values are set before it, as FMI 2.0 allows)."""
        if not self._in_init:
            self._call("fmi2EnterInitializationMode", self._live().enterInitializationMode)
            self._in_init = True

    def _vector(self, key: str) -> tuple[list[str], tuple[int, ...]] | None:
        port = self.ports.get(key)
        return (port.scalars, (len(port.scalars),)) if port is not None and port.size else None

    def _convert(self, scalar: str, x: Any) -> Any:
        typ = self.variables[scalar].type
        return start_value(f"slave {self.name!r}", scalar, typ, typ, x)

    def _set_start(self, key: str, value: Any, items: list[tuple[str, Any, Any]]) -> None:
        fmu = self._live()
        setters = {"Real": fmu.setReal, "Integer": fmu.setInteger,
                   "Enumeration": fmu.setInteger,  # FMI 2: enumerations are set as integers
                   "Boolean": fmu.setBoolean, "String": fmu.setString}
        for n, x, conv in items:
            v = self.variables[n]
            what = "parameter" if v.causality == "parameter" else "start value"
            self._call(f"setting {what} {n} = {short_repr(x)}", setters[v.type], [v.vr], [conv])

    def do_step(self, t: float, h: float) -> None:
        """One raw fmi2DoStep under the error rule; fmi2Discard with fmi2Terminated is a termination request."""
        raw = self._raw
        if raw is None:
            raise self._step_not_instantiated(t)
        if self._log:
            self._log.clear()
        self._errors = 0
        status = raw.doStep(raw.component, t, h, 1)
        if status <= 1 and not self._errors:
            return
        # fmi2Discard without an error logged: a termination request? (pythonfmu 0.7.0
        # answers a failed step with fmi2Discard and fmi2Terminated too, but logs the error)
        if status == 2 and not self._errors:
            self._terminated_at(t, h)
        raise self._step_error(t, self._FN + "DoStep", status)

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
        """fmi2Terminate and fmi2FreeInstance; readers and writers raise from then on, never call."""
        self._raw = None
        super().terminate()

    # -- values ----------------------------------------------------------------------------------
    def _refs(self, scalars: Sequence[str]) -> tuple[list[int], str]:
        types = {self.variables[s].type for s in scalars}
        if len(types) != 1:
            raise PortError(f"slave {self.name!r}: cannot move variables of mixed types {sorted(types)} at once")
        return [self.variables[s].vr for s in scalars], types.pop()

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
            if typ not in _NUMERIC:
                raise PortError(f"slave {self.name!r}: {typ} variables cannot be {what} numerically")
            out.append((np.array(pos), Channel(typ, [self.variables[scalars[p]].vr for p in pos], self._BOOLEAN)))
        return out

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """A function returning the current values of ``scalars`` as a new float array.

        One raw ``fmi2Get<Type>`` per FMI type into a buffer made here, under the
        error rule (a bad status, or an error the FMU logged).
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
            vra, bufa, n, values, f = ch.vr_address, ch.buffer_address, ch.n, ch.values, ch.function
            fn = self._FN + "Get" + f
            # the positions of a single group are 0..n-1: the buffer is the result
            convert = ch.fmi_type != "Real"
            copy = fresh or convert

            def read_one() -> np.ndarray:
                raw = self._raw
                if raw is None or ch is None:  # (ch referenced: its buffers must outlive the closure)
                    raise self._not_instantiated()
                status = raw.get[f](raw.component, vra, n, bufa)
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
                    raise self._value_error(self._FN + "Get" + f, status, [names[p] for p in pos])
                out[pos] = values
            return out.copy() if fresh else out
        return read

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        """A function setting ``scalars`` (inputs of one FMI type) from an array.

        The values are copied into a buffer made here (Integer and Enumeration
        rounded half to even, Boolean true where non-zero) and set with one raw
        ``fmi2Set<Type>``, under the error rule.
        """
        vrs, typ = self._refs(scalars)
        if typ not in _NUMERIC:
            raise PortError(f"slave {self.name!r}: cannot connect {typ} inputs")
        ch = Channel(typ, vrs, self._BOOLEAN)
        vra, bufa, n, values, f = ch.vr_address, ch.buffer_address, ch.n, ch.values, ch.function
        fn = self._FN + "Set" + f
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
        """A function returning String variables ``scalars`` (fmi2GetString, under the error rule)."""
        vrs, typ = self._refs(scalars)
        if typ != "String":
            raise PortError(f"slave {self.name!r}: {typ} variables are not text")
        names = list(scalars)

        def read() -> list[str]:
            fmu = self._live()
            return [x.decode("utf-8", "replace") if isinstance(x, bytes) else ("" if x is None else str(x))
                    for x in self._value_call(self._FN + "GetString", names, fmu.getString, vrs)]
        return read

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        """A function setting String inputs ``scalars`` (fmi2SetString, under the error rule)."""
        vrs, typ = self._refs(scalars)
        if typ != "String":
            raise PortError(f"slave {self.name!r}: {typ} inputs are not text")
        names = list(scalars)

        def write(a: Sequence[str]) -> None:
            fmu = self._live()
            self._value_call(self._FN + "SetString", names, fmu.setString, vrs, [str(x) for x in a])
        return write
