"""What FMI 2.0 and FMI 3.0 co-simulation slaves share: :class:`FMUBase`.

:class:`cosim.slaves.fmi2.FMUSlave` (FMI 2.0) and :class:`cosim.slaves.fmi3.FMU3Slave`
(FMI 3.0) derive from :class:`FMUBase`, as fmpy's ``_FMU2`` and ``_FMU3`` derive
from ``_FMU``. The base holds everything that does not depend on the FMI version:
the model-description checks (co-simulation interface, ``modelIdentifier``), the
variable information, the capture of the FMU's log and the error rule, the life
cycle's skeleton (extract, load, instantiate, terminate), parameter expansion and
start-value conversion, the state skeleton, and the rules of this process for FMU
libraries. A subclass adds its version's bindings and type mapping only.

The error rule
--------------
One rule for every FMI call of both versions (instantiation, parameters, reads,
writes, steps, states): a call fails when its status is above warning (discard,
error, fatal) **or** when the FMU logged a message with status error or worse
while making it (FMUs built with pythonfmu log an error and return OK). The
failure is one line naming the slave and the call, with the FMU's own messages
(warnings and worse, collected by the logger callback) or else the status:
``slave 'm': fmi2SetReal of x_other failed: fmi2SetReal failed with status 3
(error): <the FMU's message>``. A step that fails is a
:class:`~cosim.errors.SlaveStepError` (``slave 'm': step at t=0.5 s failed: ...``);
a step answered with discard and the FMU's "terminated" flag, nothing logged as
an error, is a termination request instead
(:class:`~cosim.errors.TerminationRequested`).

FMU libraries in this process
-----------------------------
An FMU's shared library is never unloaded: ``terminate`` frees the instance and
keeps fmpy's FMU object referenced until the interpreter exits (a Python FMU's
objects can outlive its instance, and the garbage collector would otherwise run
code that is no longer mapped). Extracted folders are removed at exit, not at
``terminate`` (another instance of the same FMU may still import its modules).
Once an FMU carrying pythonfmu's binary was loaded (an FMU built without a C
compiler, or by an older version), :func:`exit_without_teardown` leaves the process
with ``os._exit``: that binary has a use-after-free at exit (its static
``shared_ptr`` to the Python state is destroyed, then reset again by its ELF
destructor), which intermittently aborts the process after all work was done,
whether Python was finalised or not. Our own binary (fmus/native) has no exit
code at all, so processes that loaded only it (or C FMUs) exit normally.
"""

from __future__ import annotations

import atexit
import itertools
import os
import re
import shutil
import weakref
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from components.base import INT_MAX, TypeRule, short_repr, split_element, typed_scalar
from components.errors import ComponentError

from cosim.errors import FMUError, SlaveStepError, one_line
from cosim.slaves.archive import C_IDENTIFIER, read_description, safe_extract
from cosim.slaves.base import PortInfo, Slave, VarInfo
from cosim.slaves.fastfmi import STATUS

__all__ = ["FMUBase", "start_value", "mark_fmu_loaded", "fmus_loaded", "exit_without_teardown",
           "carries_pythonfmu_binary"]

_EXTRACTED: list[str] = []  # folders of extracted FMUs, removed at exit
_KEPT: list[Any] = []  # fmpy FMU objects of terminated slaves: their libraries stay loaded until exit

#: the step-failure prefix our own FMUs log (fmus/slave_common.py), dropped from the master's line
_OWN_STEP_PREFIX = re.compile(r"^[A-Za-z_][\w.]*: step at t=\S+ failed: ")
_STATE = {"loaded": False, "pythonfmu": False}


def carries_pythonfmu_binary(folder: str | Path) -> bool:
    """Whether the extracted FMU in ``folder`` runs Python through pythonfmu's binary.

    A pythonfmu FMU names its slave module in ``resources/slavemodule.txt``; ours
    (fmus/native) also has ``resources/cosim_native.txt``, the record of its own binary.
    """
    res = Path(folder) / "resources"
    return (res / "slavemodule.txt").is_file() and not (res / "cosim_native.txt").is_file()


def carries_own_binary(folder: str | Path | None) -> bool:
    """Whether the extracted FMU in ``folder`` carries our own binary (fmus/native): the record of
    its binary (``resources/cosim_native.txt``) and its Python bridge (``resources/cosim_bridge.so``)."""
    if folder is None:
        return False
    res = Path(folder) / "resources"
    return (res / "cosim_native.txt").is_file() and (res / "cosim_bridge.so").is_file()


def mark_fmu_loaded(folder: str, remove: bool = True) -> None:
    """Note that an FMU was extracted to ``folder`` (removed at exit unless not ``remove``) and that
    its binary is being loaded.

    If it carries pythonfmu's binary (:func:`carries_pythonfmu_binary`),
    :func:`exit_without_teardown` leaves the process with ``os._exit`` from then on.

    Parameters
    ----------
    folder : str
        The folder :func:`cosim.slaves.archive.safe_extract` made.
    remove : bool
        False for a lasting copy (:func:`cosim.slaves.cache.unpacked_entry`): kept at exit.
    """
    if remove:
        _EXTRACTED.append(folder)
    _STATE["loaded"] = True
    if carries_pythonfmu_binary(folder):
        _STATE["pythonfmu"] = True


def fmus_loaded(pythonfmu: bool = False) -> bool:
    """Whether this process has loaded (or tried to load) any FMU binary, or with ``pythonfmu``
    one carrying pythonfmu's binary (what :func:`exit_without_teardown` leaves for)."""
    return _STATE["pythonfmu" if pythonfmu else "loaded"]


def exit_without_teardown(code: int, force: bool = False) -> None:
    """Flush and leave the process at once if an FMU with pythonfmu's binary was loaded (or ``force``).

    pythonfmu 0.7.0's binary has a use-after-free at exit: its static
    ``shared_ptr`` to the Python state is destroyed, then its ELF destructor
    (``finalizePythonInterpreter``) resets it again. In a process that loaded its
    FMUs this intermittently ends in a heap-corruption abort (``corrupted
    double-linked list``) *after* all work was done and saved, finalised Python
    or not. Leaving with ``os._exit`` skips the exit handlers (files are closed
    and flushed first by our observers; here we flush stdio and remove the
    extracted FMU folders). FMUs carrying our own binary (fmus/native) or C
    binaries need none of this: the process then returns and exits normally.
    pythonfmu's binary is in one of our FMUs only when it was built where no C
    compiler was found.

    Parameters
    ----------
    code : int
        The exit status.
    force : bool
        Leave even if no FMU was loaded.
    """
    if not (fmus_loaded(pythonfmu=True) or force):
        return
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
    for d in _EXTRACTED:
        shutil.rmtree(d, ignore_errors=True)
    _EXTRACTED.clear()


#: route number -> the FMI 2.0 slave whose FMU logs with it as environment (FMUSlaveBase._log_route)
_LOGGERS: dict[int, "weakref.ReferenceType[Any]"] = {}
_ROUTES = itertools.count(1)


def start_value(who: str, name: str, kind: str, type_name: str, x: Any) -> Any:
    """``x`` as a start value of an FMU variable, or a one-line :class:`~cosim.errors.FMUError`.

    Parameters
    ----------
    who : str
        Start of the message (``slave 'm'``).
    name : str
        The variable, named in the message.
    kind : str
        Its base type: ``Real``, ``Integer``, ``Enumeration``, ``Boolean`` or ``String``.
    type_name : str
        Its FMI type as declared (``Real``, ``Int8``, ...), named in the message.
    x : Any
        The value given.

    Returns
    -------
    float, int, bool or str
        The value as the FMI type wants it (an integral float as ``int``, bytes decoded).
    """
    if kind == "String" and isinstance(x, bytes):
        x = x.decode("utf-8", errors="replace")
    base = "Integer" if kind == "Enumeration" else kind
    try:  # the type rule of the in-process master too (components.base.typed_scalar)
        value = typed_scalar(base, x, int_max=INT_MAX if type_name in ("Integer", "Enumeration") else None)
    except TypeRule as exc:
        why = exc.expected if type_name == base else f"expected {'an' if type_name[0] in 'IUE' else 'a'} {type_name}"
        hint = " (a Boolean is not a number)" if isinstance(x, (bool, np.bool_)) and base != "Boolean" else ""
        raise FMUError(f"{who}: parameter {name} = {short_repr(x)}: {why}{hint}") from None
    return value


def _num(x: Any) -> float | int | None:
    """A declared min/max as a number: an integer text exactly (Int64/UInt64 bounds), else a float; None if absent or unreadable."""
    if x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return int(x) if isinstance(x, str) and re.fullmatch(r"[+-]?\d+", x.strip()) else v


def _status_text(function: str, status: int) -> str:
    label = STATUS[status] if 0 <= status < len(STATUS) else "illegal return code"
    return f"{function} failed with status {status} ({label})"


def _restore_cwd(cwd: str) -> None:
    try:
        os.chdir(cwd)
    except OSError:  # the folder is gone: nothing to go back to
        pass


def _element_hint(name: str, ports: dict[str, PortInfo]) -> str:
    base, i = split_element(name)
    port = ports.get(base)
    if i is None or port is None:
        return ""
    if port.size is None:
        return f" ({base} is a scalar: no element index)"
    return f" (elements of {base} are [1]..[{port.size}], 1-based)"


class FMUBase(Slave):
    """An FMI co-simulation FMU through fmpy: what FMI 2.0 and FMI 3.0 share (see the module docstring).

    The constructor reads and checks the model description and builds the
    variables and ports; it loads nothing (the binary is loaded by :meth:`setup`).
    A subclass sets the class attributes below and implements
    :meth:`_check_version`, :meth:`_variable_problems`, :meth:`_declare`,
    :meth:`_open_library`, :meth:`_instantiate`, :meth:`_vector`,
    :meth:`_convert`, :meth:`_set_start`, :meth:`enter_initialization`, the
    step and the accessors.

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    """

    kind = "fmu"
    #: the FMI major version (2 or 3): names the FMI functions in messages
    fmi_major = 0
    #: whether read_description scans the raw XML first (FMI 2.0's checks)
    _SCAN = True
    #: the interface this class runs: (label, fmpy attribute of the model description)
    _INTERFACE = ("co-simulation", "coSimulation")
    #: the other interfaces an FMU may declare instead of co-simulation: (label, fmpy attribute)
    _INTERFACES: tuple[tuple[str, str], ...] = (("model exchange", "modelExchange"),)
    #: the co-simulation capability flags get/set state needs (fmpy attribute names)
    _STATE_FLAGS = ("canGetAndSetFMUstate", "canSerializeFMUstate")
    #: the state calls: get, serialise, deserialise, set, free as (FMI function, fmpy method)
    _STATE_CALLS: tuple[tuple[str, str], ...] = ()
    #: the FMI function freeing the instance (fmpy's raw function of that name)
    _FREE_INSTANCE = ""

    def __init__(self, name: str, path: str | Path) -> None:
        self.name = name
        self.path = Path(path)
        md = read_description(self.path, f"slave {name!r}", scan=self._SCAN)
        self._check_version(md)
        label, attr = self._INTERFACE
        if getattr(md, attr, None) is None:
            kinds = [lb for lb, at in self._INTERFACES if getattr(md, at, None) is not None]
            raise FMUError(f"slave {name!r}: {self.path.name} has no {label} interface "
                           f"({' and '.join(kinds) or 'no interface'} only); this class runs FMI {self.fmi_major} "
                           f"{label}")
        ident = getattr(md, attr).modelIdentifier
        if not isinstance(ident, str) or not C_IDENTIFIER.fullmatch(ident):
            # the modelIdentifier is a C identifier that names the shared library; anything
            # else ("../x", "/abs", "C:x", "a\\b", NUL) could open a library outside the archive
            raise FMUError(f"slave {name!r}: {self.path}: modelIdentifier {ident!r} is not a C identifier "
                           f"(FMI {self.fmi_major}); refusing to load a library by that name")
        problems = self._variable_problems(md)
        if problems:
            more = f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""
            raise FMUError(f"slave {name!r}: {self.path.name}: invalid modelDescription.xml: "
                           + "; ".join(problems[:5]) + more)
        self.md = md
        self.model_name = md.modelName
        self.variables: dict[str, VarInfo] = {}
        self.ports: dict[str, PortInfo] = {}
        self._fmu: Any = None  # fmpy's FMU object, while instantiated
        self._unzip: str | None = None
        self._lasting = False  # _unzip is a lasting copy of a cache entry (never removed)
        self._log: list[str] = []  # the FMU's messages (warning and worse) since the last call that cleared it
        self._errors = 0  # messages with status error or worse among them
        self._in_init = False
        self._t0 = self._stop = 0.0
        self._declare(md)

    # -- what a subclass gives ----------------------------------------------------------
    def _check_version(self, md: Any) -> None:
        """Raise a one-line FMUError unless ``md`` is of this class's FMI version."""
        raise NotImplementedError

    def _variable_problems(self, md: Any) -> list[str]:
        """What is wrong with the model description's variables (empty: nothing)."""
        raise NotImplementedError

    def _declare(self, md: Any) -> None:
        """Fill :attr:`variables` and :attr:`ports` from the model description (and the version's tables)."""
        raise NotImplementedError

    def _open_library(self) -> Any:
        """fmpy's FMU object of the extracted FMU (this loads the shared library)."""
        raise NotImplementedError

    def _instantiate(self) -> None:
        """Instantiate the loaded FMU (and set up the experiment, FMI 2.0) through :meth:`_call`."""
        raise NotImplementedError

    def _vector(self, key: str) -> tuple[list[str], tuple[int, ...]] | None:
        """``(scalars, shape)`` when ``key`` names a whole vector or array, else None."""
        raise NotImplementedError

    def _convert(self, scalar: str, x: Any) -> Any:
        """``x`` as a start value of ``scalar`` (see :func:`start_value`), or a one-line FMUError."""
        raise NotImplementedError

    def _set_start(self, key: str, value: Any, items: list[tuple[str, Any, Any]]) -> None:
        """Set the ``(scalar, value given, value converted)`` items of parameter ``key`` in the FMU."""
        raise NotImplementedError

    def _declared_name(self, scalar: str) -> str | None:
        """The model-description variable of ``scalar`` (its array for an FMI 3 element), None if unknown."""
        return scalar if scalar in self.variables else None

    # -- metadata ------------------------------------------------------------------------
    @property
    def can_get_set_state(self) -> bool:
        """Whether the FMU declares it can get, set and serialise its state (both flags)."""
        return all(bool(getattr(self._iface, flag, False)) for flag in self._STATE_FLAGS)

    @property
    def _iface(self) -> Any:
        """fmpy's description of the interface this class runs (``md.coSimulation`` or ``md.modelExchange``)."""
        return getattr(self.md, self._INTERFACE[1])

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        """True when every one of these outputs is listed in ``<ModelStructure>`` with no dependencies."""
        deps = {u.variable.name: u.dependencies for u in self.md.outputs}
        return all(deps.get(self._declared_name(s)) == [] for s in scalars)

    def reopen_spec(self) -> tuple[str, tuple]:
        """``(this class's dotted path, (name, path))``: the same FMU, opened again elsewhere.

        A subclass whose constructor takes other arguments overrides it.
        """
        cls = type(self)
        return f"{cls.__module__}.{cls.__qualname__}", (self.name, str(self.path))

    def _limits(self, v: Any) -> tuple[str, Any, Any]:
        """``(unit, min, max)`` of model variable ``v``: its own, else its declared type's
        (an enumeration's range from its items when not declared)."""
        dt = v.declaredType
        unit = v.unit or (dt.unit if dt is not None and getattr(dt, "unit", None) else "") or ""
        lo = _num(v.min if v.min is not None else getattr(dt, "min", None))
        hi = _num(v.max if v.max is not None else getattr(dt, "max", None))
        if v.type == "Enumeration" and dt is not None and getattr(dt, "items", None):
            values = [int(it.value) for it in dt.items]
            lo = min(values) if lo is None else lo
            hi = max(values) if hi is None else hi
        return unit, lo, hi

    # -- the FMU's log and the error rule ------------------------------------------------
    def _log_route(self) -> int:
        """A number unique to this slave, given to the FMU as its environment pointer.

        fmpy's logger proxy (which formats the C ``printf`` arguments of a message) keeps one
        callback per process, the last one registered: every FMU's messages then came to the
        last instantiated slave, and a failure was reported by the next FMI call of another
        slave. The FMU passes its environment back with each message, so :meth:`_logger` hands
        the message to the slave it belongs to.
        """
        route = next(_ROUTES)
        _LOGGERS[route] = weakref.ref(self)
        return route

    def _logger(self, *args: Any) -> None:
        """The logger callback of both versions: ``(..., status, category, message)``.

        FMI 2.0 passes ``(componentEnvironment, instanceName, status, category, message)``,
        FMI 3.0 ``(instanceEnvironment, status, category, message)``.
        """
        status, message = args[-3], args[-1]
        target = self
        if len(args) == 5 and args[0]:
            owner = _LOGGERS.get(int(args[0]))
            target = (owner() if owner is not None else None) or self
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        if status >= 1:  # warning and worse
            target._log.append(text.strip())
        if status >= 3:
            target._errors += 1

    def _detail(self) -> str:
        return "; ".join(m for m in self._log if "Traceback" not in m)[-400:]

    def _call(self, what: str, fn: Callable, *args: Any) -> Any:
        """One FMI call through fmpy under the error rule: ``slave 'x': <what> failed: <log or exception>``."""
        self._log.clear()
        self._errors = 0
        try:
            out = fn(*args)
        except Exception as exc:  # fmpy raises for a status above warning
            self._errors = 0  # reported here: not the next call's (the raw get/set check the count)
            raise FMUError(f"slave {self.name!r}: {what} failed: {self._detail() or one_line(exc)}") from None
        if self._errors:  # logged with status error but returned OK (Python FMUs do)
            self._errors = 0
            raise FMUError(f"slave {self.name!r}: {what} failed: {self._detail()}")
        return out

    def _value_error(self, function: str, status: int | None, names: Sequence[str],
                     cause: BaseException | None = None) -> FMUError:
        """The one-line error of a failed get/set: slave, FMI function, status, first variables, FMU's log.

        ``status`` None: the call raised ``cause`` without an FMI status.
        """
        shown = ", ".join(names[:3]) + (f" (+{len(names) - 3} more)" if len(names) > 3 else "")
        log = self._detail()
        if status is None:
            detail = log or one_line(cause or "no status")
        elif status <= 1:  # the status is fine, but the FMU logged an error (Python FMUs do)
            detail = f"{function} logged an error: {log or _status_text(function, status)}"
        else:
            detail = f"{_status_text(function, status)}: {log}" if log else _status_text(function, status)
        self._log.clear()
        self._errors = 0
        return FMUError(f"slave {self.name!r}: {function} of {shown} failed: {detail}")

    def _value_call(self, function: str, names: Sequence[str], fn: Callable, *args: Any) -> Any:
        """A get or set through fmpy under the error rule (messages as :meth:`_value_error`)."""
        try:
            out = fn(*args)
        except Exception as exc:
            raise self._value_error(function, getattr(exc, "status", None), names, exc) from None
        if self._errors:
            raise self._value_error(function, 0, names)
        return out

    def _step_error(self, t: float, function: str, status: int, cause: BaseException | None = None) -> SlaveStepError:
        """The one-line error of a failed step: the FMU's last message, else the status (or ``cause``)."""
        detail = next((m for m in reversed(self._log) if m and "Traceback" not in m), "") \
            or (one_line(cause) if cause is not None and not hasattr(cause, "status")
                else _status_text(function, status))
        self._errors = 0
        # our FMUs log "<instance>: step at t=... failed: <reason>" for any host; said once here
        detail = _OWN_STEP_PREFIX.sub("", detail, count=1)
        return SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {detail}", slave=self.name, time=t)

    def _not_instantiated(self) -> FMUError:
        return FMUError(f"slave {self.name!r}: values read or set while the FMU is not instantiated "
                        "(before setup or after terminate)")

    def _step_not_instantiated(self, t: float) -> SlaveStepError:
        return SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: the FMU is not instantiated",
                              slave=self.name, time=t)

    def _live(self) -> Any:
        """fmpy's FMU object, or a one-line FMUError when the FMU is not instantiated."""
        if self._fmu is None:
            raise self._not_instantiated()
        return self._fmu

    # -- life cycle ------------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        """Extract the FMU, load its binary, instantiate it (errors: one line naming the slave)."""
        from cosim.slaves.cache import unpacked_entry

        who = f"slave {self.name!r}"
        lasting = unpacked_entry(self.path, who)  # an entry of the FMU cache: extracted once for all runs
        self._unzip = lasting or safe_extract(self.path, who)  # size, ratio and entry checks
        self._lasting = lasting is not None
        mark_fmu_loaded(self._unzip, remove=not self._lasting)
        self._t0, self._stop = float(start_time), float(stop_time)
        cwd = os.getcwd()
        try:
            try:
                self._fmu = self._open_library()
            except Exception:
                if not self._lasting:
                    raise
                _restore_cwd(cwd)  # a lasting copy someone damaged: this run extracts afresh
                self._unzip, self._lasting = safe_extract(self.path, who), False
                mark_fmu_loaded(self._unzip)
                self._fmu = self._open_library()
        except Exception as exc:
            # fmpy changes into the library's folder to load it and stays there on failure
            _restore_cwd(cwd)
            self._forget_extracted()
            raise FMUError(f"slave {self.name!r}: cannot load the binary of {self.path} for this platform: "
                           f"{one_line(exc, limit=300)}") from None
        _restore_cwd(cwd)
        self._instantiate()
        self._in_init = False

    def _forget_extracted(self) -> None:
        """Remove this slave's extracted folder now (its library was not loaded)."""
        if self._unzip is not None:
            if not self._lasting:
                shutil.rmtree(self._unzip, ignore_errors=True)
            if self._unzip in _EXTRACTED:
                _EXTRACTED.remove(self._unzip)
            self._unzip = None

    def set_parameters(self, values: dict[str, Any]) -> None:
        """Set start values: a scalar, an element (``x[2]``, ``A[1,2]``) or a whole vector/array.

        A whole one takes one value for every element, or exactly as many values
        as it has elements (a flat list, or nested in its shape).
        """
        for key, val in values.items():
            items = [(s, x, self._convert(s, x)) for s, x in self._expand(key, val)]
            self._set_start(key, val, items)

    def _expand(self, key: str, val: Any) -> list[tuple[str, Any]]:
        """``(scalar, value)`` of each element parameter ``key`` sets (one-line errors naming it)."""
        vector = self._vector(key)
        if vector is None:
            if key not in self.variables:
                raise FMUError(f"slave {self.name!r}: {self.path.name} has no variable {key!r}"
                               + _element_hint(key, self.ports))
            return [(key, val)]
        scalars, shape = vector
        n = len(scalars)
        if isinstance(val, (str, bytes, bytearray)):  # one value (a text, a Binary), not a sequence
            return [(s, val) for s in scalars]
        try:
            arr = np.asarray(val, dtype=object)
        except ValueError:  # ragged in a way numpy refuses even as objects
            arr = None
        if arr is not None and arr.ndim == 0:
            return [(s, val) for s in scalars]
        if arr is None or arr.shape not in ((n,), shape):
            raise FMUError(f"slave {self.name!r}: parameter {key} = {short_repr(val)}: expected {n} values (shape {shape})")
        return list(zip(scalars, arr.ravel()))

    def exit_initialization(self) -> None:
        """Leave initialisation mode (entering it first if needed)."""
        self.enter_initialization()
        fmu = self._live()
        self._call(f"fmi{self.fmi_major}ExitInitializationMode", fmu.exitInitializationMode)

    def terminate(self) -> None:
        """Terminate and free the instance; the library stays loaded until exit (module docstring)."""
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
                getattr(fmu, self._FREE_INSTANCE)(fmu.component)
            except Exception:
                pass
            _KEPT.append(fmu)
        # The extracted folder is removed at interpreter exit, not here: a Python FMU's
        # modules stay imported and may still be needed by other instances of the same FMU.
        self._unzip = None

    # -- state -----------------------------------------------------------------------------
    def _no_state(self) -> ComponentError:
        flags = " and ".join(self._STATE_FLAGS)
        return ComponentError(f"slave {self.name!r}: the FMU cannot get/set and serialise its state "
                              f"({flags} are not both true)")

    def _free_quietly(self, fmu: Any, state: Any) -> None:
        """Free an FMU state after another call failed (that failure is the one reported)."""
        try:
            getattr(fmu, self._STATE_CALLS[4][1])(state)
        except Exception:
            pass
        self._log.clear()
        self._errors = 0

    def get_state(self) -> bytes:
        """The FMU's serialised state (get, serialise, free), each call under the error rule."""
        if not self.can_get_set_state:
            raise self._no_state()
        fmu = self._live()
        (get, get_m), (ser, ser_m), _, _, (free, free_m) = self._STATE_CALLS
        st = self._call(get, getattr(fmu, get_m))
        try:
            data = bytes(self._call(ser, getattr(fmu, ser_m), st))
        except BaseException:
            self._free_quietly(fmu, st)
            raise
        self._call(free, getattr(fmu, free_m), st)
        return data

    def set_state(self, state: Any) -> None:
        """Restore a state from :meth:`get_state` (deserialise, set, free), each call under the error rule."""
        if not self.can_get_set_state:
            raise self._no_state()
        fmu = self._live()
        _, _, (des, des_m), (put, put_m), (free, free_m) = self._STATE_CALLS
        st = self._call(des, getattr(fmu, des_m), state)
        try:
            self._call(put, getattr(fmu, put_m), st)
        except BaseException:
            self._free_quietly(fmu, st)
            raise
        self._call(free, getattr(fmu, free_m), st)
