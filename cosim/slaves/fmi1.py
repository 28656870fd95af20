"""FMI 1.0 co-simulation FMUs as slaves: :class:`FMU1Slave`, the FMI 1.0 bindings on the FMI 2.0 slave.

FMI 1.0 co-simulation (MODELISAR, 2010) differs from FMI 2.0 in what a master
meets at run time, and in nothing else this master uses:

* every C function carries the model identifier as a prefix
  (``<id>_fmiDoStep``), and ``fmiBoolean`` is a ``char``;
* there is no initialisation mode: start values are set after
  ``fmiInstantiateSlave``, then ``fmiInitializeSlave(tStart, stopTimeDefined,
  tStop)`` initialises the slave, after which its outputs can be read. Here
  :meth:`FMU1Slave.enter_initialization` calls it, so the master's
  initialisation reads outputs and sets inputs after it, as FMI 1.0 allows
  (inputs set then are used by the first ``fmiDoStep``);
* there is no FMU state (no rollback: the implicit algorithm refuses the
  member in one line) and no termination request (``fmiDiscard`` from
  ``fmiDoStep`` means the step could not be completed: reported with the
  slave's last successful time);
* no ``<ModelStructure>``: every output is taken to depend on every input
  (the conservative reading);
* parameters are variables of causality ``internal`` and variability
  ``parameter``; fmpy's reader maps them to FMI 2.0's ``parameter`` causality,
  and the model description is read through the same archive and variable
  checks as FMI 2.0's (:func:`cosim.slaves.archive.read_description`).

This class runs the FMU's co-simulation interface (``<Implementation>``); an FMI 1.0
model-exchange FMU is :class:`cosim.slaves.me.FMU1MESlave`, integrated by the member.
"""

from __future__ import annotations

from ctypes import c_ubyte
from typing import Any, Sequence

from components.errors import ComponentError

from cosim.errors import FMUError
from cosim.slaves.fastfmi import RawFMI1
from cosim.slaves.fmi2 import FMUSlave

__all__ = ["FMU1Slave", "add_capabilities"]

#: FMI 1.0 co-simulation capability flags (``<Implementation>/*/<Capabilities>``) and their types
_CAPABILITIES = {"canHandleVariableCommunicationStepSize": bool, "canHandleEvents": bool, "canRejectSteps": bool,
                 "canInterpolateInputs": bool, "maxOutputDerivativeOrder": int, "canRunAsynchronuously": bool,
                 "canSignalEvents": bool, "canBeInstantiatedOnlyOncePerProcess": bool,
                 "canNotUseMemoryManagementFunctions": bool}


def add_capabilities(md: Any, path: Any) -> None:
    """Set the co-simulation capability flags of an FMI 1.0 FMU on fmpy's model description.

    fmpy's FMI 1.0 reader leaves ``<Capabilities>`` out; the flags FMI 2.0 shares
    (``canHandleVariableCommunicationStepSize``, ``canInterpolateInputs``, ...) are set
    from the XML, the others mean nothing to this master and are skipped.

    Parameters
    ----------
    md : fmpy ModelDescription
        Of the FMU at ``path``; left as it is when it has no co-simulation interface.
    path : str or Path
        The ``.fmu`` file (its archive already checked by the reader).
    """
    if md.coSimulation is None:
        return
    for key, value in _capabilities(path).items():
        if hasattr(md.coSimulation, key):
            setattr(md.coSimulation, key, value)


def _capabilities(path: Any) -> dict[str, Any]:
    """The declared capability flags of an FMI 1.0 co-simulation FMU (absent: not declared)."""
    import xml.etree.ElementTree as ET
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except Exception:
        return {}
    caps = root.find("Implementation/*/Capabilities")
    out: dict[str, Any] = {}
    for key, kind in _CAPABILITIES.items():
        text = caps.get(key) if caps is not None else None
        if text is None:
            continue
        if kind is bool:
            out[key] = text.strip() in ("true", "1")
        else:
            try:
                out[key] = int(text)
            except ValueError:
                continue
    return out


class FMU1Slave(FMUSlave):
    """Any FMI 1.0 co-simulation FMU, through fmpy (see the module docstring).

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    """

    fmi_major = 1
    _INTERFACES = (("model exchange", "modelExchange"),)
    _STATE_FLAGS = ()
    _STATE_CALLS = ()
    _FREE_INSTANCE = "fmi1FreeSlaveInstance"
    _FN = "fmi"
    _BOOLEAN = c_ubyte

    def __init__(self, name: str, path: Any) -> None:
        super().__init__(name, path)
        add_capabilities(self.md, self.path)

    def _check_version(self, md: Any) -> None:
        if md.fmiVersion != "1.0":
            raise FMUError(f"slave {self.name!r}: {self.path} is FMI {md.fmiVersion}, not FMI 1.0 "
                           "(cosim.slaves.fmi3.open_fmu picks the class of a file)")

    @property
    def can_get_set_state(self) -> bool:
        """False: FMI 1.0 has no FMU state."""
        return False

    def _no_state(self) -> ComponentError:
        return ComponentError(f"slave {self.name!r}: an FMI 1.0 FMU cannot get or set its state "
                              "(FMI 1.0 has no FMU state)")

    @property
    def can_interpolate_inputs(self) -> bool:  # type: ignore[override]
        """Whether the FMU declares ``canInterpolateInputs`` (then ``fmiSetRealInputDerivatives`` is used)."""
        return bool(getattr(self.md.coSimulation, "canInterpolateInputs", False))

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        """False: FMI 1.0 co-simulation declares no dependencies (every output may depend on every input)."""
        return False

    def direct_inputs(self, scalar: str) -> frozenset[str] | None:
        """None (all inputs): FMI 1.0 co-simulation has no ``<ModelStructure>``."""
        return None

    # -- life cycle ---------------------------------------------------------------------------
    def _open_library(self) -> Any:
        from fmpy.fmi1 import FMU1Slave as Fmpy1

        return Fmpy1(guid=self.md.guid, unzipDirectory=self._unzip,
                     modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _logger1(self, component: Any, instance: Any, status: int, category: Any, message: Any) -> None:
        """FMI 1.0's logger: the fixed arguments only (the message as the FMU wrote it, no printf
        expansion); each instance has its own callback, so the message is this slave's."""
        self._logger(status, category, message)

    def _make_callbacks(self) -> Any:
        """FMI 1.0's callback structure, this slave's logger in it (kept alive on the slave: the
        FMU holds pointers into it); co-simulation and model exchange share it."""
        from fmpy.fmi1 import (calloc, fmi1CallbackAllocateMemoryTYPE, fmi1CallbackFreeMemoryTYPE,
                               fmi1CallbackFunctions, fmi1CallbackLoggerTYPE, free)

        cb = fmi1CallbackFunctions()
        logger = fmi1CallbackLoggerTYPE(self._logger1)
        cb.logger = logger
        cb.allocateMemory = fmi1CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi1CallbackFreeMemoryTYPE(free)
        cb.stepFinished = None
        self._callbacks = (cb, logger)
        return cb

    def _instantiate(self) -> None:
        cb = self._make_callbacks()
        self._call("fmiInstantiateSlave", lambda: self._fmu.instantiate(functions=cb, loggingOn=False))
        if not self._fmu.component:
            raise FMUError(f"slave {self.name!r}: fmiInstantiateSlave failed: the FMU returned no instance"
                           + (f" ({self._detail()})" if self._detail() else ""))
        self._raw = RawFMI1(self._fmu.dll, self._fmu.component, self.md.coSimulation.modelIdentifier)

    def enter_initialization(self) -> None:
        """fmiInitializeSlave, once: from the start time, with the stop time defined (module docstring)."""
        if not self._in_init:
            fmu = self._live()
            self._call("fmiInitializeSlave", lambda: fmu.initialize(tStart=self._t0, stopTime=self._stop))
            self._in_init = True

    def exit_initialization(self) -> None:
        """Nothing more than :meth:`enter_initialization` (FMI 1.0 has no initialisation mode)."""
        self.enter_initialization()

    def _terminated_at(self, t: float, h: float) -> None:
        """FMI 1.0 has no termination request: a discarded step is an error, with the last successful time."""
        try:
            from fmpy.fmi1 import fmi1LastSuccessfulTime

            got = self._fmu.getRealStatus(fmi1LastSuccessfulTime)
            tl = float(getattr(got, "value", got))
        except Exception:
            return
        self._log.append(f"fmiDoStep returned fmiDiscard: the step was not completed "
                         f"(last successful time t={tl:.9g} s)")
