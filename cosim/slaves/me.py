"""Model-exchange FMUs as members of a system: :class:`FMU2MESlave` (FMI 2.0) and :class:`FMU3MESlave` (FMI 3.0).

A model-exchange FMU computes derivatives and event indicators; the member
integrates it over each macro step with a solver (:mod:`cosim.slaves.me_solver`:
scipy's ``BDF``, ``Radau``, ``LSODA``, ``RK45``, ..., or CVODE), locating its
time, state and step events and running its event iterations. To the master it
is a slave like any co-simulation FMU:

* its ports, model-description checks, start values, readers and writers (the raw
  fast get/set) are those of :class:`cosim.slaves.fmi2.FMUSlave` and
  :class:`cosim.slaves.fmi3.FMU3Slave`, whose every FMI call follows the same
  error rule (:mod:`cosim.slaves.fmu`);
* inputs set by the master are held over the macro step; an event indicator that
  changes sign because an input was set is handled as an event at the step's start;
  outputs read after the step are computed by the FMU from its time, states and
  inputs (so a direct-feedthrough output sees an input set after the step);
* ``terminateSimulation`` ends the run at that time
  (:class:`~cosim.errors.TerminationRequested`, as for co-simulation FMUs);
* a failure (the solver's, non-finite derivatives, an event iteration that does not
  settle, chattering events) is one line naming the member and the time
  (:class:`~cosim.errors.SlaveStepError`);
* get/set state (the implicit algorithm's rollback) is the FMU's own state
  (``fmi2GetFMUstate`` and serialisation, declared under ``<ModelExchange>``) plus the
  integrator's time, next time event and event counters; refused in one line when
  the FMU cannot.

:func:`model_exchange_slave` picks the class for a file and a member's
``interface`` (``"model-exchange"``, ``"co-simulation"`` or None: co-simulation
when the FMU has it, else model exchange).
"""

from __future__ import annotations

import re
import zipfile
from ctypes import c_double
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ConfigurationError, FMUError, SlaveStepError, TerminationRequested
from cosim.slaves.fmi1 import FMU1Slave
from cosim.slaves.fmi2 import FMUSlave
from cosim.slaves.base import Slave
from cosim.slaves.fmi3 import FMU3Slave, fmi_version, open_fmu
from cosim.slaves.me_solver import EventInfo, EventIntegrator, SolverFailure, SolverOptions, Terminated

__all__ = ["FMU1MESlave", "FMU2MESlave", "FMU3MESlave", "model_exchange_slave", "open_member", "interfaces",
           "default_interface", "INTERFACES"]

#: the values of a member's ``interface`` key
INTERFACES = ("co-simulation", "model-exchange")


def interfaces(path: str | Path) -> set[str]:
    """The interfaces an FMU's modelDescription.xml declares: a subset of :data:`INTERFACES`.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file (an unreadable one declares nothing).

    Returns
    -------
    set of str
    """
    try:
        with zipfile.ZipFile(path) as z:
            text = z.read("modelDescription.xml").decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return set()
    found = set()
    if re.search(r"<\s*CoSimulation\b", text) or re.search(r"<\s*Implementation\b", text):
        found.add("co-simulation")
    if re.search(r"<\s*ModelExchange\b", text) or (
            re.search(r"fmiVersion\s*=\s*[\"']1\.0[\"']", text) and "co-simulation" not in found):
        found.add("model-exchange")   # FMI 1.0: model exchange is the FMU without <Implementation>
    return found


def default_interface(have: set[str]) -> str:
    """The interface a member without ``interface`` runs, given its FMU's :func:`interfaces`:
    co-simulation when the FMU has it (or says nothing), else model exchange."""
    return "model-exchange" if have == {"model-exchange"} else "co-simulation"


def open_member(name: str, path: str | Path, interface: str | None = None,
                solver: dict[str, Any] | None = None) -> Slave:
    """The slave of an FMU file as a member asks for it: model exchange or co-simulation.

    :func:`model_exchange_slave` when the member runs as model exchange, else
    :func:`cosim.slaves.fmi3.open_fmu` (co-simulation of FMI 1.0, 2.0 or 3.0).

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    interface : str, optional
        ``"model-exchange"``, ``"co-simulation"`` or None (see :func:`model_exchange_slave`).
    solver : dict, optional
        Solver options of a model-exchange member.

    Returns
    -------
    Slave
        Not yet set up (nothing loaded).
    """
    version = fmi_version(path) if Path(path).is_file() else ""
    me = model_exchange_slave(name, path, version, interface, solver)
    return me if me is not None else open_fmu(name, path)


def model_exchange_slave(name: str, path: str | Path, version: str, interface: str | None = None,
                         solver: dict[str, Any] | None = None) -> Any:
    """The model-exchange slave of an FMU file, or None when the member runs as co-simulation.

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    version : str
        Its ``fmiVersion`` (``"2.0"``, ``"3.0"``, ...).
    interface : str, optional
        ``"model-exchange"``, ``"co-simulation"``, or None: co-simulation when the FMU
        declares it, else model exchange.
    solver : dict, optional
        The member's solver options (:class:`~cosim.slaves.me_solver.SolverOptions`); only
        for a model-exchange member.

    Raises
    ------
    ConfigurationError
        An unknown ``interface``, solver options for a co-simulation member, or an FMU
        without the interface asked for (one line naming the member).
    """
    if interface is not None and interface not in INTERFACES:
        raise ConfigurationError([f"{name}: interface = {interface!r}; expected one of "
                                  f"{', '.join(map(repr, INTERFACES))}"])
    have = interfaces(path) if Path(path).is_file() else set()
    if interface is None:
        interface = default_interface(have)
    elif have and interface not in have:
        raise ConfigurationError([f"{name}: interface = {interface!r} but {Path(path).name} has "
                                  f"{' and '.join(sorted(have))} only"])
    if interface == "co-simulation":
        if solver is not None:
            raise ConfigurationError([f"{name}: solver options are for model-exchange members; "
                                      f"{Path(path).name} runs as co-simulation (interface = 'model-exchange' "
                                      "runs it with a solver)"])
        return None
    if version.startswith("3."):
        return FMU3MESlave(name, path, solver)
    if version == "1.0":
        return FMU1MESlave(name, path, solver)
    return FMU2MESlave(name, path, solver)


class _Driver:
    """What both versions' model-exchange slaves add to their co-simulation sibling (module docstring).

    The class implements :class:`cosim.slaves.me_solver.MEModel` over the FMU, each
    call under the error rule; :data:`_CALLS` names the FMI function and fmpy method of each.
    """

    _INTERFACE = ("model exchange", "modelExchange")
    _INTERFACES: tuple[tuple[str, str], ...] = (("co-simulation", "coSimulation"),)
    can_interpolate_inputs = False
    #: role -> (FMI function named in messages, fmpy method)
    _CALLS: dict[str, tuple[str, str]] = {}

    # attributes of the co-simulation class this is mixed into
    name: str
    path: Path
    md: Any
    _fmu: Any
    _t0: float
    _call: Any
    _live: Any
    _step_not_instantiated: Any

    def _me_init(self, solver: dict[str, Any] | None) -> None:
        de = self.md.defaultExperiment
        tol = getattr(de, "tolerance", None) if de is not None else None
        try:
            self.solver = SolverOptions.from_table(solver, self.name, float(tol) if tol else None)
        except ValueError as exc:
            raise ConfigurationError([str(exc)]) from None
        self._solver_table = None if solver is None else dict(solver)
        self.nx = int(self.md.numberOfContinuousStates)
        self.nz = int(self.md.numberOfEventIndicators)
        self._integrator: EventIntegrator | None = None
        self._xbuf = (c_double * max(self.nx, 1))()
        self._zbuf = (c_double * max(self.nz, 1))()
        self._xv = np.ctypeslib.as_array(self._xbuf)[: self.nx]
        self._zv = np.ctypeslib.as_array(self._zbuf)[: self.nz]
        self._end_request: Terminated | None = None

    @property
    def event_times(self) -> list[float]:
        """The times of the events handled so far (time, state and step events), in order."""
        return list(self._integrator.event_times) if self._integrator is not None else []

    def reopen_spec(self) -> tuple[str, tuple]:
        """``(this class's dotted path, (name, path, solver options))``."""
        cls = type(self)
        return f"{cls.__module__}.{cls.__qualname__}", (self.name, str(self.path), self._solver_table)

    # -- MEModel over the FMU --------------------------------------------------------------------
    def _fn(self, role: str) -> tuple[str, Any]:
        function, method = self._CALLS[role]
        return function, getattr(self._live(), method)

    def set_time(self, t: float) -> None:
        """``SetTime``."""
        f, m = self._fn("set_time")
        self._call(f, m, t)

    def set_states(self, x: np.ndarray) -> None:
        """``SetContinuousStates``."""
        self._xv[:] = x
        f, m = self._fn("set_states")
        self._call(f, m, self._xbuf, self.nx)

    def _into(self, role: str, buf: Any, view: np.ndarray, n: int) -> np.ndarray:
        f, m = self._fn(role)
        self._call(f, m, buf, n)
        return view.copy()

    def get_states(self) -> np.ndarray:
        """``GetContinuousStates``."""
        return self._into("get_states", self._xbuf, self._xv, self.nx)

    def nominals(self) -> np.ndarray:
        """``GetNominalsOfContinuousStates``."""
        return self._into("nominals", self._xbuf, self._xv, self.nx)

    def derivatives(self) -> np.ndarray:
        """``GetDerivatives`` / ``GetContinuousStateDerivatives``."""
        return self._into("derivatives", self._xbuf, self._xv, self.nx)

    def indicators(self) -> np.ndarray:
        """``GetEventIndicators``."""
        return self._into("indicators", self._zbuf, self._zv, self.nz)

    def completed_step(self) -> tuple[bool, bool]:
        """``CompletedIntegratorStep``: ``(enterEventMode, terminateSimulation)``."""
        f, m = self._fn("completed")
        enter, term = self._call(f, m, True)
        return bool(enter), bool(term)

    def enter_event_mode(self) -> None:
        """``EnterEventMode``."""
        f, m = self._fn("enter_event")
        self._call(f, m)

    def update_discrete(self) -> EventInfo:
        """``NewDiscreteStates`` / ``UpdateDiscreteStates``."""
        f, m = self._fn("update")
        need, term, nominals, values, defined, t_next = self._call(f, m)
        return EventInfo(bool(need), bool(term), bool(nominals), bool(values),
                         float(t_next) if defined else None)

    def enter_continuous_mode(self) -> None:
        """``EnterContinuousTimeMode``."""
        f, m = self._fn("continuous")
        self._call(f, m)

    # -- life cycle --------------------------------------------------------------------------------
    def exit_initialization(self) -> None:
        """Leave initialisation mode, run the first event iteration, enter continuous-time mode."""
        super().exit_initialization()  # type: ignore[misc]
        self._integrator = EventIntegrator(self, self.solver, self._t0)
        try:
            self._integrator.event_iteration(self._t0, enter=False)
        except Terminated as end:  # reported by the first step (the master is not stepping yet)
            self._end_request = end
        except SolverFailure as exc:
            raise FMUError(f"slave {self.name!r}: initialisation at t={self._t0:.9g} s failed: {exc}") from None

    def do_step(self, t: float, h: float) -> None:
        """Integrate from ``t`` to ``t + h`` with the member's solver, handling every event on the way."""
        integ = self._integrator
        if integ is None or self._fmu is None:
            raise self._step_not_instantiated(t)
        try:
            if self._end_request is not None:
                raise self._end_request
            if abs(integ.t - t) > 1e-9 * max(1.0, abs(t)):
                raise SolverFailure(f"the member is at t={integ.t:.9g} s, not at the step's start", t)
            integ.t = t
            integ.inputs_changed()
            integ.advance(t + h)
        except SolverFailure as exc:
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {exc}",
                                 slave=self.name, time=t) from None
        except Terminated as end:
            raise TerminationRequested(f"slave {self.name!r} requested termination at t={end.time:.9g} s "
                                       f"(terminateSimulation from {end.where}, in the step from t={t:.9g} s)",
                                       slave=self.name, time=end.time) from None
        except FMUError as exc:
            detail = re.sub(rf"^slave {re.escape(repr(self.name))}: ", "", str(exc))
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed at t={integ.t:.9g} s: {detail}",
                                 slave=self.name, time=t) from None

    def terminate(self) -> None:
        """Free the instance (as the co-simulation class does); the integrator is dropped."""
        self._integrator = None
        super().terminate()  # type: ignore[misc]

    # -- state --------------------------------------------------------------------------------------
    def get_state(self) -> Any:
        """``(the FMU's serialised state, the integrator's time, next time event and event counters)``."""
        data = super().get_state()  # type: ignore[misc]
        integ = self._integrator
        return data, (integ.snapshot() if integ is not None else None)

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`: the FMU's, then the integrator's."""
        if not (isinstance(state, tuple) and len(state) == 2 and isinstance(state[0], bytes)):
            raise FMUError(f"slave {self.name!r}: not a state of a model-exchange member")
        super().set_state(state[0])  # type: ignore[misc]
        if self._integrator is not None and state[1] is not None:
            try:
                self._integrator.restore(state[1])
            except SolverFailure as exc:
                raise FMUError(f"slave {self.name!r}: {exc}") from None


class FMU2MESlave(_Driver, FMUSlave):
    """An FMI 2.0 model-exchange FMU integrated by the member (see the module docstring).

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    solver : dict, optional
        Solver options (:class:`~cosim.slaves.me_solver.SolverOptions`: ``method``, ``rtol``,
        ``atol``, ``max_step``, ...).
    """

    _CALLS = {"set_time": ("fmi2SetTime", "setTime"), "set_states": ("fmi2SetContinuousStates", "setContinuousStates"),
              "get_states": ("fmi2GetContinuousStates", "getContinuousStates"),
              "nominals": ("fmi2GetNominalsOfContinuousStates", "getNominalsOfContinuousStates"),
              "derivatives": ("fmi2GetDerivatives", "getDerivatives"),
              "indicators": ("fmi2GetEventIndicators", "getEventIndicators"),
              "completed": ("fmi2CompletedIntegratorStep", "completedIntegratorStep"),
              "enter_event": ("fmi2EnterEventMode", "enterEventMode"),
              "update": ("fmi2NewDiscreteStates", "newDiscreteStates"),
              "continuous": ("fmi2EnterContinuousTimeMode", "enterContinuousTimeMode")}

    def __init__(self, name: str, path: str | Path, solver: dict[str, Any] | None = None) -> None:
        super().__init__(name, path)
        self._me_init(solver)

    def _open_library(self) -> Any:
        from fmpy.fmi2 import FMU2Model

        return FMU2Model(guid=self.md.guid, unzipDirectory=self._unzip,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)


class FMU3MESlave(_Driver, FMU3Slave):
    """An FMI 3.0 model-exchange FMU integrated by the member (see the module docstring).

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    solver : dict, optional
        Solver options (:class:`~cosim.slaves.me_solver.SolverOptions`).
    """

    _INTERFACES = (("co-simulation", "coSimulation"), ("scheduled execution", "scheduledExecution"))
    _CALLS = {"set_time": ("fmi3SetTime", "setTime"), "set_states": ("fmi3SetContinuousStates", "setContinuousStates"),
              "get_states": ("fmi3GetContinuousStates", "getContinuousStates"),
              "nominals": ("fmi3GetNominalsOfContinuousStates", "getNominalsOfContinuousStates"),
              "derivatives": ("fmi3GetContinuousStateDerivatives", "getContinuousStateDerivatives"),
              "indicators": ("fmi3GetEventIndicators", "getEventIndicators"),
              "completed": ("fmi3CompletedIntegratorStep", "completedIntegratorStep"),
              "enter_event": ("fmi3EnterEventMode", "enterEventMode"),
              "update": ("fmi3UpdateDiscreteStates", "updateDiscreteStates"),
              "continuous": ("fmi3EnterContinuousTimeMode", "enterContinuousTimeMode")}

    def __init__(self, name: str, path: str | Path, solver: dict[str, Any] | None = None) -> None:
        super().__init__(name, path)
        self._me_init(solver)

    def _open_library(self) -> Any:
        from fmpy.fmi3 import FMU3Model

        return FMU3Model(guid=self.md.instantiationToken, unzipDirectory=self._unzip,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)

    def _instantiate(self) -> None:
        self._call("fmi3InstantiateModelExchange", lambda: self._fmu.instantiate(
            visible=False, loggingOn=True, logMessage=self._logger))


class FMU1MESlave(_Driver, FMU1Slave):
    """An FMI 1.0 model-exchange FMU integrated by the member (see the module docstring).

    FMI 1.0's model exchange has no event or continuous-time mode: ``fmiInitialize``
    returns the first event information (its time event), ``fmiEventUpdate`` runs the
    FMU's own event iteration (``iterationConverged`` false asks for another call),
    ``fmiCompletedIntegratorStep`` answers ``callEventUpdate`` and there is no
    termination request from it; ``terminateSimulation`` comes from the event
    information. Functions carry the model identifier as a prefix, ``fmiBoolean`` is a
    ``char`` (:class:`cosim.slaves.fmi1.FMU1Slave`). No FMU state: no rollback (the
    implicit algorithm refuses the member in one line).

    Parameters
    ----------
    name : str
        Instance name in the system.
    path : str or Path
        The ``.fmu`` file.
    solver : dict, optional
        Solver options (:class:`~cosim.slaves.me_solver.SolverOptions`).
    """

    _FREE_INSTANCE = "fmi1FreeModelInstance"
    _CALLS = {"set_time": ("fmiSetTime", "setTime"), "set_states": ("fmiSetContinuousStates", "setContinuousStates"),
              "get_states": ("fmiGetContinuousStates", "getContinuousStates"),
              "nominals": ("fmiGetNominalContinuousStates", "getNominalContinuousStates"),
              "derivatives": ("fmiGetDerivatives", "getDerivatives"),
              "indicators": ("fmiGetEventIndicators", "getEventIndicators")}

    def __init__(self, name: str, path: str | Path, solver: dict[str, Any] | None = None) -> None:
        super().__init__(name, path)
        self._me_init(solver)
        self._first_event: EventInfo | None = None

    def _open_library(self) -> Any:
        from fmpy.fmi1 import FMU1Model

        return FMU1Model(guid=self.md.guid, unzipDirectory=self._unzip,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)

    def _instantiate(self) -> None:
        from cosim.slaves.fastfmi import RawFMI1

        cb = self._make_callbacks()
        self._call("fmiInstantiateModel", lambda: self._fmu.instantiate(functions=cb, loggingOn=False))
        self._raw = RawFMI1(self._fmu.dll, self._fmu.component, self.md.modelExchange.modelIdentifier)

    @staticmethod
    def _info(raw: tuple) -> EventInfo:
        converged, _refs_changed, values_changed, terminate, upcoming, t_next = raw
        return EventInfo(not converged, bool(terminate), False, bool(values_changed),
                         float(t_next) if upcoming else None)

    def enter_initialization(self) -> None:
        """``fmiSetTime(t0)`` and ``fmiInitialize`` once (start values and inputs are set before it)."""
        if not self._in_init:
            fmu = self._live()
            self._call("fmiSetTime", fmu.setTime, self._t0)
            rtol = self.solver.rtol
            info = self._call("fmiInitialize", lambda: fmu.initialize(toleranceControlled=1, relativeTolerance=rtol))
            self._first_event = self._info(info)
            self._in_init = True

    def completed_step(self) -> tuple[bool, bool]:
        """``fmiCompletedIntegratorStep``: ``(callEventUpdate, False)``."""
        return bool(self._call("fmiCompletedIntegratorStep", self._live().completedIntegratorStep)), False

    def enter_event_mode(self) -> None:
        """Nothing: FMI 1.0 has no event mode."""

    def enter_continuous_mode(self) -> None:
        """Nothing: FMI 1.0 has no continuous-time mode."""

    def update_discrete(self) -> EventInfo:
        """``fmiEventUpdate`` (the first call after initialisation: ``fmiInitialize``'s event information)."""
        if self._first_event is not None:
            info, self._first_event = self._first_event, None
            return info
        return self._info(self._call("fmiEventUpdate", lambda: self._live().eventUpdate(0)))
