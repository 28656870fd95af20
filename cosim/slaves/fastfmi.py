"""The FMU slave's hot path: raw FMI 2.0 get/set/doStep through cached ctypes buffers.

fmpy's Pythonic layer (``FMU2Slave.getReal(vrs)``) builds two ctypes arrays and
a list on every call; in a co-simulation the same value references are moved
every macro step. Here each reader or writer owns, once and for all, its
value-reference array and a value buffer with a numpy view on it
(:class:`Channel`), and calls the FMU's own ``fmi2GetReal`` .. ``fmi2DoStep``
function pointers (:class:`RawFMI2`, bound from the loaded library with plain
integer-address prototypes: C builtins of :mod:`cosim.slaves.fmicall` where its
helper compiles, else ctypes function pointers, which convert nothing but ints and floats).
No allocation per call; the status is checked on every call by the caller.
"""

from __future__ import annotations

import ctypes
from ctypes import CFUNCTYPE, PYFUNCTYPE, c_double, c_int, c_size_t, c_ubyte, c_uint, c_void_p
from typing import Any, Sequence

import numpy as np

from cosim.slaves.fmicall import binder

__all__ = ["RawFMI2", "RawFMI1", "Channel", "STATUS"]

#: FMI 2.0 status names by code
STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")

# fmi2Status f(fmi2Component, const fmi2ValueReference*, size_t, value*), all pointers as ints
_GETSET = CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
# fmi2Status fmi2DoStep(fmi2Component, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
_DOSTEP = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
# the same, called with the GIL held: for a binary that runs Python itself and takes the GIL for
# the whole call anyway (our own, fmus/native), releasing it first only to take it back is waste
_GETSET_GIL = PYFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_DOSTEP_GIL = PYFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
# fmiStatus <id>_fmiDoStep(fmiComponent, fmiReal t, fmiReal h, fmiBoolean newStep): FMI 1.0's Boolean is a char
_DOSTEP1 = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_ubyte)

#: ctypes element type of each FMI 2.0 numeric type (fmi2Boolean is an int)
_CTYPE = {"Real": c_double, "Integer": c_int, "Enumeration": c_int, "Boolean": c_int}
#: the get/set function suffix of each type
_FN = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}


class RawFMI2:
    """The raw numeric get/set and doStep functions of one FMI 2.0 instance.

    Parameters
    ----------
    dll : ctypes.CDLL
        The FMU's loaded shared library (fmpy's ``FMU2Slave.dll``).
    component : int
        The ``fmi2Component`` returned by ``fmi2Instantiate``.
    holds_gil : bool
        Call with the GIL held (only for a binary that runs its model in this process's Python
        and takes the GIL for each whole call: our own, fmus/native). Default: released during
        each call, as for any C binary.
    """

    __slots__ = ("component", "get", "set", "doStep")

    def __init__(self, dll: Any, component: int, holds_gil: bool = False) -> None:
        self.component = int(component)
        getset, dostep = (_GETSET_GIL, _DOSTEP_GIL) if holds_gil else (_GETSET, _DOSTEP)
        # the same calls as C builtins where the helper module compiles (cosim.slaves.fmicall)
        fast = {getset: binder("getset", holds_gil), dostep: binder("dostep", holds_gil)}

        def bind(proto: Any, name: str) -> Any:
            address = ctypes.cast(getattr(dll, name), c_void_p).value
            make = fast[proto]
            return proto(address) if make is None else make(address)

        self.get = {t: bind(getset, f"fmi2Get{t}") for t in ("Real", "Integer", "Boolean")}
        self.set = {t: bind(getset, f"fmi2Set{t}") for t in ("Real", "Integer", "Boolean")}
        # a model-exchange-only library has no fmi2DoStep (the model-exchange slave never steps it)
        self.doStep = bind(dostep, "fmi2DoStep") if hasattr(dll, "fmi2DoStep") else None


class RawFMI1:
    """The raw numeric get/set and doStep functions of one FMI 1.0 co-simulation instance.

    FMI 1.0 prefixes every function with the model identifier
    (``<id>_fmiGetReal``); the signatures are FMI 2.0's, with ``fmiBoolean`` a
    ``char`` (its buffers are made with ``Channel(..., boolean=ctypes.c_ubyte)``).
    The attributes are :class:`RawFMI2`'s.

    Parameters
    ----------
    dll : ctypes.CDLL
        The FMU's loaded shared library (fmpy's ``FMU1Slave.dll``).
    component : int
        The ``fmiComponent`` returned by ``fmiInstantiateSlave``.
    identifier : str
        The model identifier (the functions' prefix).
    """

    __slots__ = ("component", "get", "set", "doStep")

    def __init__(self, dll: Any, component: int, identifier: str) -> None:
        self.component = int(component)

        def bind(proto: Any, name: str) -> Any:
            return proto(ctypes.cast(getattr(dll, f"{identifier}_{name}"), c_void_p).value)

        self.get = {t: bind(_GETSET, f"fmiGet{t}") for t in ("Real", "Integer", "Boolean")}
        self.set = {t: bind(_GETSET, f"fmiSet{t}") for t in ("Real", "Integer", "Boolean")}
        # a model-exchange library has no fmiDoStep
        self.doStep = bind(_DOSTEP1, "fmiDoStep") if hasattr(dll, f"{identifier}_fmiDoStep") else None


class Channel:
    """Value references of one FMI type and a value buffer for them, with a numpy view.

    ``vr_address`` and ``buffer_address`` are what the raw functions take;
    :attr:`values` (float64 for Real, int32 otherwise) is the buffer itself.

    Parameters
    ----------
    fmi_type : str
        ``Real``, ``Integer``, ``Enumeration`` or ``Boolean``.
    vrs : sequence of int
        The value references, in the order of the buffer.
    boolean : ctypes type
        The C type of a Boolean (FMI 2.0's ``int``; FMI 1.0's is a ``char``).
    """

    def __init__(self, fmi_type: str, vrs: Sequence[int], boolean: Any = c_int) -> None:
        n = len(vrs)
        self.fmi_type = fmi_type
        self.function = _FN[fmi_type]
        self.n = n
        self._vr = (c_uint * max(n, 1))(*vrs)
        self._buf = ((boolean if fmi_type == "Boolean" else _CTYPE[fmi_type]) * max(n, 1))()
        self.values = np.ctypeslib.as_array(self._buf)[:n]
        self.vr_address = ctypes.addressof(self._vr)
        self.buffer_address = ctypes.addressof(self._buf)
