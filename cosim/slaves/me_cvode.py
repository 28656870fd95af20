"""CVODE (SUNDIALS) for model-exchange members, through scikit-sundae: :func:`integrate_cvode`.

The optional ``cvode`` extra (``pip install 'hooptruss-cosim[cvode]'``). CVODE's
variable-order BDF (``max_order`` 5, dense linear solver, finite-difference
Jacobian) is stepped one internal step at a time (``step(t1, method="onestep",
tstop=t1)``), so that :class:`cosim.slaves.me_solver.EventIntegrator` evaluates
the event indicators and calls ``completedIntegratorStep`` after every accepted
step, and locates a sign change on CVODE's own interpolant (a ``step`` to a time
inside the last internal step interpolates, CVODE's ``CVodeGetDky``); CVODE's own
root finding is not used, so both solver families locate events the same way.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.slaves.me_failures import SolverFailure

__all__ = ["integrate_cvode"]


class _Rhs:
    """The model's derivatives in CVODE's form ``f(t, y, yp)``; an exception is kept (CVODE sees NaN) and re-raised."""

    def __init__(self, integ: Any) -> None:
        self.f = integ._rhs()
        self.error: BaseException | None = None

    def __call__(self, t: float, y: np.ndarray, yp: np.ndarray) -> None:
        if self.error is not None:
            yp[:] = np.nan
            return
        try:
            yp[:] = self.f(t, y)
        except BaseException as exc:  # raised through C code it would be lost: kept for the caller
            self.error = exc
            yp[:] = np.nan


def _solver(integ: Any, t0: float) -> tuple[Any, _Rhs]:
    from sksundae.cvode import CVODE

    o = integ.options
    rhs = _Rhs(integ)
    atol = integ._atol
    solver = CVODE(rhs, method="BDF", rtol=o.rtol, atol=np.asarray(atol, dtype=float) if np.ndim(atol) else float(atol),
                   max_step=0.0 if not np.isfinite(o.max_step) else o.max_step, max_num_steps=100000)
    first = solver.init_step(t0, integ._x.copy())
    if not first.success:
        raise SolverFailure(f"solver CVODE could not start at t={t0:.9g} s: {first.message}", t0)
    return solver, rhs


def integrate_cvode(integ: Any, t0: float, t1: float) -> tuple[float, bool]:
    """From ``t0`` up to ``t1`` or the first event with CVODE (see the module docstring); ``(time reached, event)``.

    Parameters
    ----------
    integ : cosim.slaves.me_solver.EventIntegrator
        The member's integrator (states, indicators, tolerances; its solver is kept there
        between calls when nothing changed).
    t0, t1 : float
        The interval.

    Returns
    -------
    tuple of (float, bool)
        The time reached and whether an event is to be handled there.
    """
    kept = integ._solver
    integ._solver = None
    solver = rhs = None
    if isinstance(kept, tuple) and abs(kept[2] - t0) <= 1e-12 * max(1.0, abs(t0)) and np.array_equal(kept[3], integ._x) \
            and np.array_equal(integ._rhs()(t0, integ._x), integ._f_end):
        solver, rhs = kept[0], kept[1]
    if solver is None or rhs is None:
        solver, rhs = _solver(integ, t0)
    t_old = t0
    while True:
        out = solver.step(t1, method="onestep", tstop=t1)
        if rhs.error is not None:
            raise rhs.error
        if not out.success:
            t_fail = float(np.ravel(out.t)[-1]) if np.size(out.t) else t_old
            raise SolverFailure(f"solver CVODE failed at t={t_fail:.9g} s: {out.message}", t_fail)
        t = float(np.ravel(out.t)[-1])
        y = np.asarray(out.y, dtype=float).reshape(-1)[-integ.model.nx:]

        def dense(s: float, _solver: Any = solver) -> np.ndarray:
            r = _solver.step(s)
            return np.asarray(r.y, dtype=float).reshape(-1)[-integ.model.nx:]

        reached, event = integ._finish(t_old, t, y, dense)
        if event:
            return reached, event
        if t >= t1:
            integ._solver = (solver, rhs, reached, integ._x.copy())
            integ._f_end = integ._rhs()(reached, integ._x)
            return reached, event
        t_old = t
