"""The time grid of a run: master time as an integer count of base macro steps.

The time of base step ``n`` is ``t0 + n * h``, never accumulated (``t += h``
drifts: after 10^6 steps of 1 ms it is off by about 1e-10 s). A slave with step
multiple ``m`` steps at every ``n`` divisible by ``m``, over ``m * h`` clipped at
the stop time (:meth:`TimeGrid.step_length`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["TimeGrid", "DEFAULT_MAX_STEPS", "seconds", "step_count"]

#: The most base macro steps a run may have unless told otherwise (``max_steps`` in ``[system]``,
#: ``--max-steps``, ``System(max_steps=...)``): 1e8 steps is about a day of the paper system.
DEFAULT_MAX_STEPS = 100_000_000


def seconds(x: Any) -> float | None:
    """``x`` as a float number of seconds, or None when it is not a real number.

    Python and numpy numbers are accepted (not booleans); a numpy float of less
    than double precision is taken at its shortest decimal, so ``np.float32(0.1)``
    is 0.1 s and not 0.10000000149 s.
    """
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        return None
    if isinstance(x, np.floating) and np.finfo(type(x)).bits < 64:
        return float(str(x))
    try:
        return float(x)
    except OverflowError:  # an integer beyond double range (10**400): as far as an infinity
        return math.inf if x > 0 else -math.inf  # type: ignore[operator]  # an integer here


def step_count(start_time: float, stop_time: float, macro_step: float,
               max_steps: int = DEFAULT_MAX_STEPS) -> tuple[int, str | None]:
    """``(number of base steps, None)`` for valid times, else ``(0, the problem)``.

    The times must be finite, ``stop > start``, ``macro_step > 0``, the run a
    whole number (at least one) of macro steps, no more than ``max_steps`` of
    them, and the macro step large enough to move the time at ``start`` and
    ``stop`` (double precision).
    """
    h, t0, t1 = (seconds(x) for x in (macro_step, start_time, stop_time))
    if h is None or not math.isfinite(h) or h <= 0:
        return 0, f"macro step must be a number > 0 s, got {macro_step!r}"
    if t0 is None or t1 is None or not (math.isfinite(t0) and math.isfinite(t1)):
        return 0, f"start and stop time must be finite numbers, got {start_time!r} and {stop_time!r}"
    if t1 <= t0:
        return 0, f"stop time {t1!r} s must be after start time {t0!r} s"
    if isinstance(max_steps, (bool, np.bool_)) or not isinstance(max_steps, numbers.Integral) or max_steps < 1:
        return 0, f"max_steps must be an integer >= 1, got {max_steps!r}"
    n = (t1 - t0) / h
    if not math.isfinite(n) or n > max_steps + 0.5:
        return 0, (f"(stop time - start time) / macro step = {t1 - t0!r} s / {h!r} s = {n:.3g} steps, more than "
                   f"max_steps = {int(max_steps)} (raise max_steps in [system], --max-steps, or take a longer step)")
    if t0 + h == t0 or t1 + h == t1:
        return 0, (f"macro step {h!r} s is too small to advance the time near {max(abs(t0), abs(t1))!r} s "
                   "(double precision)")
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        return 0, f"stop time - start time = {t1 - t0!r} s is not a whole number of macro steps of {h!r} s"
    if round(n) < 1:
        return 0, f"macro step {h!r} s is longer than the run ({t1 - t0!r} s)"
    return int(round(n)), None


@dataclass(frozen=True)
class TimeGrid:
    """The base steps of one run.

    Attributes
    ----------
    t0 : float
        Start time (s).
    h : float
        Base macro step (s).
    n_steps : int
        Number of base steps from ``t0`` to the stop time.
    stop_time : float
        Stop time (s) as given (``t0 + n_steps * h`` up to rounding).
    """

    t0: float
    h: float
    n_steps: int
    stop_time: float

    def time_of(self, n: int) -> float:
        """Master time of base step ``n`` (``t0 + n * h``)."""
        return self.t0 + n * self.h

    def step_length(self, n: int, k: int) -> float:
        """Length (s) of a step of ``k`` base steps from base step ``n``, clipped at the stop time."""
        return min(k, self.n_steps - n) * self.h
