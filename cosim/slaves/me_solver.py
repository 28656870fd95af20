"""The integrator of model-exchange members: :class:`SolverOptions` and :class:`EventIntegrator`.

A model-exchange FMU gives derivatives, not steps: the master integrates it. The
:class:`EventIntegrator` advances any model that offers the FMI model-exchange
primitives (:class:`MEModel`: set time and states, get derivatives and event
indicators, ``completedIntegratorStep``, the event iteration) from one time to
another, and handles its events the way FMI 2.0 section 3.1 and FMI 3.0 section
3.1 describe:

* **time events**: the integration stops at ``nextEventTime`` exactly;
* **state events**: after each accepted solver step the event indicators are
  evaluated; a sign change (``z_prev * z < 0``, or ``z`` reaching 0 from a non-zero
  value) is located on the solver's dense output by bisection to
  :attr:`SolverOptions.root_tolerance` (the event is taken at the right end of the
  final bracket, where the sign has changed);
* **step events**: ``completedIntegratorStep`` asking for event mode;
* **event iteration**: event mode, the discrete-state update repeated while the
  FMU asks for it (at most :attr:`SolverOptions.max_event_iterations` times),
  continuous-time mode again; the states are read again when
  ``valuesOfContinuousStatesChanged``, the nominals (and the absolute tolerance
  scaled by them) when ``nominalsOfContinuousStatesChanged``;
* **termination**: ``terminateSimulation`` from the update or from
  ``completedIntegratorStep`` ends the run at that time.

The solver is restarted after every event; a macro step continues the previous
step's solver (its order and step size kept) unless the derivatives at the step's
start differ from those where it stopped (the master's inputs, held over a macro
step, changed them) or the solver is ``LSODA`` (restarted every macro step). Solvers: scipy's
``BDF``, ``Radau``, ``LSODA`` (stiff) and ``RK45``, ``RK23``, ``DOP853``
(non-stiff), stepped one accepted step at a time; ``CVODE`` (SUNDIALS, through
scikit-sundae, the ``cvode`` extra) when it is installed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import numpy as np

from cosim.slaves.me_failures import SolverFailure, Terminated

__all__ = ["SolverOptions", "EventIntegrator", "MEModel", "EventInfo", "SolverFailure", "Terminated",
           "SCIPY_METHODS", "solver_methods", "cvode_available", "default_method", "crossed"]

#: scipy's solver classes a member may use
SCIPY_METHODS = ("BDF", "Radau", "LSODA", "RK45", "RK23", "DOP853")


def cvode_available() -> bool:
    """Whether CVODE can be used (scikit-sundae is installed: the ``cvode`` extra)."""
    try:
        import sksundae.cvode  # noqa: F401
    except Exception:
        return False
    return True


def default_method() -> str:
    """``CVODE`` where scikit-sundae is installed, else scipy's ``BDF``."""
    return "CVODE" if cvode_available() else "BDF"


def solver_methods() -> tuple[str, ...]:
    """The solver names a member may give here (``CVODE`` only where scikit-sundae is installed)."""
    return (("CVODE",) if cvode_available() else ()) + SCIPY_METHODS


@dataclass(frozen=True)
class EventInfo:
    """What the event iteration returned (FMI 2 ``fmi2EventInfo``, FMI 3 ``fmi3UpdateDiscreteStates``)."""

    needs_update: bool
    terminate: bool
    nominals_changed: bool
    values_changed: bool
    next_time: float | None


class MEModel(Protocol):
    """The FMI model-exchange primitives the integrator calls (the slave implements them)."""

    nx: int
    nz: int

    def set_time(self, t: float) -> None:
        """``fmi2SetTime`` / ``fmi3SetTime``."""

    def set_states(self, x: np.ndarray) -> None:
        """``fmi2SetContinuousStates``."""

    def get_states(self) -> np.ndarray:
        """``fmi2GetContinuousStates`` (a new array)."""

    def nominals(self) -> np.ndarray:
        """``fmi2GetNominalsOfContinuousStates`` (a new array)."""

    def derivatives(self) -> np.ndarray:
        """``fmi2GetDerivatives`` (a new array)."""

    def indicators(self) -> np.ndarray:
        """``fmi2GetEventIndicators`` (a new array)."""

    def completed_step(self) -> tuple[bool, bool]:
        """``fmi2CompletedIntegratorStep``: ``(enterEventMode, terminateSimulation)``."""

    def enter_event_mode(self) -> None:
        """``fmi2EnterEventMode``."""

    def update_discrete(self) -> EventInfo:
        """``fmi2NewDiscreteStates`` / ``fmi3UpdateDiscreteStates``, once."""

    def enter_continuous_mode(self) -> None:
        """``fmi2EnterContinuousTimeMode``."""


def _positive(value: Any, what: str, allow_inf: bool = False) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return f"{what} = {value!r}: expected a positive number"
    v = float(value)
    if math.isnan(v) or v <= 0 or (math.isinf(v) and not allow_inf):
        return f"{what} = {value!r}: expected a positive{'' if allow_inf else ' finite'} number"
    return ""


@dataclass(frozen=True)
class SolverOptions:
    """How a model-exchange member is integrated (the ``[components.x.solver]`` table of a system file).

    Attributes
    ----------
    method : str
        ``CVODE`` (where installed: the default), ``BDF`` (the default without CVODE), ``Radau``,
        ``LSODA``, ``RK45``, ``RK23`` or ``DOP853``.
    rtol : float
        Relative tolerance (default: the FMU's DefaultExperiment tolerance, else 1e-6).
    atol : float or None
        Absolute tolerance; None: ``rtol`` times each state's nominal value (as fmpy does).
    max_step : float
        Largest internal step (s); inf: the solver's choice (bounded by the macro step).
    max_event_iterations : int
        Discrete-state updates allowed at one event before the member fails.
    max_events : int
        Events allowed in a row, each closer than ``1000 * root_tolerance`` to the previous,
        before the member fails as chattering.
    root_tolerance : float
        Width (s) to which a state event is located (relative to ``max(1, |t|)``).
    """

    method: str = "BDF"
    rtol: float = 1e-6
    atol: float | None = None
    max_step: float = math.inf
    max_event_iterations: int = 100
    max_events: int = 100
    root_tolerance: float = 1e-12

    KEYS = ("method", "rtol", "atol", "max_step", "max_event_iterations", "max_events", "root_tolerance")

    @classmethod
    def from_table(cls, table: Any, who: str, default_rtol: float | None = None) -> "SolverOptions":
        """The options of a member from its ``solver`` table (None: the defaults).

        Parameters
        ----------
        table : dict or None
            Keys of :attr:`KEYS`.
        who : str
            Start of the error messages (``slave 'x'``).
        default_rtol : float, optional
            The FMU's DefaultExperiment tolerance (used when ``rtol`` is not given).

        Raises
        ------
        ValueError
            One line naming the member and every bad key or value.
        """
        if table is None:
            table = {}
        if not isinstance(table, dict):
            raise ValueError(f"{who}: solver options must be a table (method, rtol, atol, max_step), "
                             f"got {table!r}")
        problems = [f"unknown solver option {k!r}; options are {', '.join(cls.KEYS)}" for k in table
                    if k not in cls.KEYS]
        method = table.get("method", default_method())
        methods = solver_methods()
        if not isinstance(method, str) or method not in methods:
            extra = " (CVODE needs scikit-sundae: pip install 'hooptruss-cosim[cvode]')" \
                if method == "CVODE" else ""
            problems.append(f"solver method {method!r} is unknown; methods are {', '.join(methods)}{extra}")
        rtol = table.get("rtol", default_rtol if default_rtol and default_rtol > 0 else 1e-6)
        problems.append(_positive(rtol, "rtol"))
        atol = table.get("atol")
        if atol is not None:
            problems.append(_positive(atol, "atol"))
        max_step = table.get("max_step", math.inf)
        problems.append(_positive(max_step, "max_step", allow_inf=True))
        for key in ("max_event_iterations", "max_events"):
            v = table.get(key, 100)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                problems.append(f"{key} = {v!r}: expected an integer >= 1")
        root_tol = table.get("root_tolerance", 1e-12)
        problems.append(_positive(root_tol, "root_tolerance"))
        problems = [p for p in problems if p]
        if problems:
            raise ValueError(f"{who}: " + "; ".join(problems))
        if not 1e-15 <= float(rtol) < 1:
            raise ValueError(f"{who}: rtol = {rtol!r}: expected 1e-15 <= rtol < 1")
        return cls(str(method), float(rtol), None if atol is None else float(atol), float(max_step),
                   int(table.get("max_event_iterations", 100)), int(table.get("max_events", 100)), float(root_tol))


def crossed(z_prev: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Which event indicators changed sign from ``z_prev`` to ``z`` (or reached 0 from a non-zero value).

    Parameters
    ----------
    z_prev, z : ndarray
        The indicators at the start and at the end of an interval.

    Returns
    -------
    ndarray of bool
    """
    return (z_prev * z < 0) | ((z == 0) & (z_prev != 0))


class EventIntegrator:
    """Advances an :class:`MEModel` in time with a solver and handles its events (module docstring).

    Parameters
    ----------
    model : MEModel
        The FMU's primitives; in continuous-time mode at ``t``.
    options : SolverOptions
        Solver and tolerances.
    t : float
        The current time.

    Attributes
    ----------
    t : float
        The time reached.
    next_time : float or None
        The next time event the model announced.
    events : int
        Events handled so far (time, state and step events).
    """

    def __init__(self, model: MEModel, options: SolverOptions, t: float) -> None:
        self.model = model
        self.options = options
        self.t = float(t)
        self.next_time: float | None = None
        self.events = 0
        #: the times of the events handled (time, state and step events; the first iteration not counted)
        self.event_times: list[float] = []
        self._burst = 0
        self._last_event = -math.inf
        self._x = model.get_states() if model.nx else np.zeros(0)
        self._z = model.indicators() if model.nz else np.zeros(0)
        self._atol = self._scaled_atol()
        #: the scipy solver that reached :attr:`t` without an event, continued by the next call when
        #: the derivatives there are still ``_f_end`` (see :meth:`_continued`)
        self._solver: Any = None
        self._f_end: np.ndarray | None = None

    # -- state (rollback) --------------------------------------------------------------------
    def snapshot(self) -> tuple:
        """What the integrator adds to the FMU's state: the time, the next time event, the event counters.

        The solver's continuation ends here: the step after a saved state starts the solver afresh,
        whether or not the state is restored before it, so a re-stepped macro step repeats the
        first attempt bit for bit (the implicit algorithm's rollback).
        """
        self._solver = None
        return (self.t, self.next_time, self.events, self._burst, self._last_event)

    def restore(self, snap: tuple) -> None:
        """Take back :meth:`snapshot` after the FMU's state was set (states and indicators read again)."""
        self.t, self.next_time, self.events, self._burst, self._last_event = snap
        self._solver = None
        self.model.set_time(self.t)
        self._x = self.model.get_states() if self.model.nx else np.zeros(0)
        self._z = self.model.indicators() if self.model.nz else np.zeros(0)
        self._atol = self._scaled_atol()

    # -- events --------------------------------------------------------------------------------
    def _scaled_atol(self) -> Any:
        o = self.options
        if o.atol is not None or not self.model.nx:
            return o.atol if o.atol is not None else o.rtol
        nominal = np.abs(self.model.nominals())
        nominal[~np.isfinite(nominal) | (nominal == 0)] = 1.0
        return o.rtol * nominal

    def event_iteration(self, t: float, enter: bool = True) -> None:
        """Handle an event at ``t``: event mode (if ``enter``), the discrete-state updates, continuous-time mode.

        Raises
        ------
        SolverFailure
            The updates did not settle within ``max_event_iterations``, or events chatter.
        Terminated
            The model asked to end the simulation.
        """
        m, o = self.model, self.options
        self._solver = None
        if enter:
            self._count_event(t)
            m.enter_event_mode()
        for _ in range(o.max_event_iterations):
            info = m.update_discrete()
            if info.terminate:
                raise Terminated(t, "the event iteration")
            if not info.needs_update:
                break
        else:
            raise SolverFailure(f"the event iteration at t={t:.9g} s did not settle after "
                                f"{o.max_event_iterations} discrete-state updates (max_event_iterations)", t)
        m.enter_continuous_mode()
        self.t = t
        self.next_time = info.next_time
        if m.nx and (info.values_changed or not enter):
            self._x = m.get_states()
        if m.nx and (info.nominals_changed or not enter):
            self._atol = self._scaled_atol()
        self._z = m.indicators() if m.nz else np.zeros(0)

    def _count_event(self, t: float) -> None:
        self.events += 1
        self.event_times.append(t)
        o = self.options
        if t - self._last_event <= 1000 * o.root_tolerance * max(1.0, abs(t)):
            self._burst += 1
            if self._burst >= o.max_events:
                raise SolverFailure(f"chattering: {self._burst + 1} events within "
                                    f"{t - self._last_event:.3g} s of each other up to t={t:.9g} s "
                                    "(max_events)", t)
        else:
            self._burst = 0
        self._last_event = t

    def inputs_changed(self) -> None:
        """Called after the master set inputs: an indicator that changed sign by it is an event now."""
        m = self.model
        if not m.nz:
            return
        m.set_time(self.t)
        if m.nx:
            m.set_states(self._x)
        z = m.indicators()
        if crossed(self._z, z).any():
            self.event_iteration(self.t)
        else:
            self._z = z

    # -- integration --------------------------------------------------------------------------------
    def advance(self, t_end: float) -> None:
        """Integrate from :attr:`t` to ``t_end``, handling every event on the way.

        Raises
        ------
        SolverFailure
            The solver failed, the derivatives are not finite, or events could not be handled.
        Terminated
            The model asked to end the simulation (``time`` is when).
        """
        eps = 1e-13 * max(1.0, abs(t_end))
        while t_end - self.t > eps:
            stop, timed = t_end, False
            if self.next_time is not None and self.next_time <= t_end + eps:
                stop, timed = max(self.next_time, self.t), True
            reached, event = self._integrate(self.t, stop) if stop > self.t else (self.t, False)
            self.t = reached
            if event or (timed and reached >= stop):
                if timed and reached >= stop:
                    self.next_time = None
                self.event_iteration(reached)
        if abs(t_end - self.t) <= eps and self.t != t_end:  # land on the master's time exactly
            self.t = t_end
            self.model.set_time(t_end)
            if self.model.nx:
                self.model.set_states(self._x)

    def _rhs(self) -> Callable[[float, np.ndarray], np.ndarray]:
        m = self.model

        def f(t: float, x: np.ndarray) -> np.ndarray:
            m.set_time(t)
            m.set_states(x)
            dx = m.derivatives()
            if not np.all(np.isfinite(dx)):
                bad = int(np.flatnonzero(~np.isfinite(dx))[0])
                raise SolverFailure(f"derivative {bad + 1} of {m.nx} is {dx[bad]} at t={t:.9g} s "
                                    "(not finite)", t)
            return dx
        return f

    def _at(self, t: float, x: np.ndarray) -> np.ndarray:
        """The indicators at ``(t, x)`` (the model left there)."""
        m = self.model
        m.set_time(t)
        if m.nx:
            m.set_states(x)
        z = m.indicators()
        if not np.all(np.isfinite(z)):
            raise SolverFailure(f"an event indicator is not finite at t={t:.9g} s", t)
        return z

    def _locate(self, t0: float, t1: float, dense: Callable[[float], np.ndarray]) -> tuple[float, np.ndarray]:
        """The first time in ``(t0, t1]`` where an indicator changed sign from ``self._z``, to the root tolerance."""
        lo, hi = t0, t1
        tol = self.options.root_tolerance * max(1.0, abs(t1))
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if mid <= lo or mid >= hi:
                break
            if crossed(self._z, self._at(mid, dense(mid))).any():
                hi = mid
            else:
                lo = mid
        return hi, dense(hi)

    def _integrate(self, t0: float, t1: float) -> tuple[float, bool]:
        """From ``t0`` up to ``t1`` or the first event; ``(time reached, event)``; the model left there."""
        m = self.model
        if not m.nx:  # no continuous states: time passes, indicators may still change with it
            return self._finish(t0, t1, np.zeros(0), lambda s: np.zeros(0))
        if self.options.method == "CVODE":
            from cosim.slaves.me_cvode import integrate_cvode

            return integrate_cvode(self, t0, t1)
        from scipy import integrate

        o = self.options
        try:
            solver = self._continued(t0, t1)
            if solver is None:
                solver = getattr(integrate, o.method)(self._rhs(), t0, self._x.copy(), t1, rtol=o.rtol,
                                                      atol=self._atol, max_step=o.max_step)
            self._solver = None
            while True:
                message = solver.step()
                if solver.status == "failed":
                    raise SolverFailure(f"solver {o.method} failed at t={solver.t:.9g} s: {message}", solver.t)
                t_old = solver.t_old if solver.t_old is not None else t0
                reached, event = self._finish(t_old, solver.t, solver.y, solver.dense_output())
                if event:
                    return reached, event
                if solver.status == "finished":
                    if o.method != "LSODA":  # LSODA's bound is fixed inside its Fortran work array
                        self._solver = solver
                        self._f_end = self._rhs()(reached, self._x)
                    return reached, event
        except SolverFailure:
            raise
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise SolverFailure(f"solver {o.method} failed near t={self.t:.9g} s: {exc}", self.t) from None

    def _continued(self, t0: float, t1: float) -> Any:
        """The solver of the previous call, extended to ``t1``, when nothing changed since it stopped at ``t0``:
        no event, and the same derivatives there (so the inputs the master set did not change them)."""
        solver, self._solver = self._solver, None
        if solver is None or abs(solver.t - t0) > 1e-12 * max(1.0, abs(t0)) or not np.array_equal(solver.y, self._x):
            return None
        if not np.array_equal(self._rhs()(t0, self._x), self._f_end):
            return None
        solver.t_bound = t1
        solver.status = "running"
        return solver

    def _finish(self, t_old: float, t: float, x: np.ndarray,
                dense: Callable[[float], np.ndarray]) -> tuple[float, bool]:
        """An accepted step from ``t_old`` to ``(t, x)``: state events located, ``completedIntegratorStep``."""
        m = self.model
        state_event = False
        if m.nz:
            z = self._at(t, x)
            if crossed(self._z, z).any():
                t, x = self._locate(t_old, t, dense)
                z = self._at(t, x)
                state_event = True
            self._z = z
        else:
            m.set_time(t)
            if m.nx:
                m.set_states(x)
        self._x = np.array(x, dtype=float)
        step_event, terminate = m.completed_step()
        if terminate:
            raise Terminated(t, "completedIntegratorStep")
        return t, state_event or step_event
