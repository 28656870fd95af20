"""Step-size control: macro steps of a varying whole number of base steps, chosen from an error estimate.

Each macro step from base step ``n`` takes ``k`` base steps of ``h`` (the
master's time stays an integer count): every slave's state is saved
(:meth:`~cosim.core.plan.StepPlan.save`), every slave is stepped once over
``k h`` in Gauss-Seidel order (each takes its inputs just before it steps), the
local coupling error is estimated, and the step is accepted when the estimate
is at most the tolerance; otherwise every slave is restored and the step is
tried again with a smaller ``k``. The next ``k`` comes from the standard
controller of adaptive integrators (Hairer, Norsett & Wanner, *Solving
Ordinary Differential Equations I*, 2nd ed., 1993, section II.4)::

    k_new = k * min(grow_max, max(shrink_min, safety * (tol / err) ** (1 / (p + 1))))

with ``p + 1`` the power of the step length the estimate scales with.

**The extrapolation estimate** (default, ``p = 0``). A value a slave holds
over its step is a zero-order hold of its source's output: taken at ``t_n``
when the source steps after it in the order (extrapolated), at ``t_n+k`` when
the source stepped before it. Either way it differs from the source's output
at the far end of the held interval by ``y(t_n+k) - y(t_n) = O(k h)``, the
defect of the input approximation, which is the classic local error estimate
of communication step-size control (Schierz, Arnold & Clauss, "Co-simulation
with communication step size control in an FMI compatible master algorithm",
9th Int. Modelica Conference, 2012; Busch, "Continuous
approximation techniques for co-simulation methods: analysis of numerical
stability and local error", ZAMM 96(9), 2016). Per coupling
(:attr:`~cosim.core.plan.StepPlan.couplings`, one per link) the estimate is the
largest element of ``|y(t_n+k) - y(t_n)|`` over the coupling's scale: the
largest ``|y|`` it has had in the run so far, so a signal crossing zero is not
held to an absolute tolerance of zero; the step's error is the largest over
the couplings. Nothing is stepped twice: the only cost is one read per
coupled source and step, and a snapshot.

**Step doubling** (``error_estimate = "doubling"``, ``p = 1``): the step of
``k`` against two steps of ``k / 2`` from the same state, compared on the
coupled outputs at ``t_n+k`` with the same per-coupling scale (Richardson's
estimate of the local error of a first-order scheme, ``O((k h)^2)``). The two
half steps are kept. It costs three steps per step and needs ``k >= 2``.

A step at ``min_step`` that still exceeds the tolerance is accepted and
counted; a step is never longer than ``max_step`` and ends at the stop time
and, with ``output_every``, at every output point, so a fixed output grid is
met exactly. The run's figures are in :attr:`cosim.core.plan.StepPlan.stats`
(:attr:`cosim.core.result.RunResult.stats`): ``accepted``, ``rejected``,
``below_tolerance_at_min_step``, ``min_step_s``, ``max_step_s``,
``unestimated`` (doubling only: one-base-step remainders at the stop time or
an output point, which cannot be halved), ``max_error``.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Callable, Sequence

import numpy as np

from cosim.algorithms.base import Algorithm, MacroStep
from cosim.core.plan import StepPlan
from cosim.errors import ConfigurationError

__all__ = ["StepControl", "ESTIMATES"]

#: The error estimates and the power ``p + 1`` of the step length each scales with.
ESTIMATES = {"extrapolation": 1, "doubling": 2}


def _nothing() -> None:
    """The transfer of a slave without connected inputs."""


def _real(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_)) and math.isfinite(float(x))


def _option_problems(tolerance: Any, min_step: Any, max_step: Any, initial_step: Any, safety: Any,
                     grow_max: Any, shrink_min: Any, output_every: Any, error_estimate: Any) -> list[str]:
    """What is wrong with the options, one clause each (the times are checked against the base step at start)."""
    out = []
    if not _real(tolerance) or tolerance <= 0:
        out.append(f"tolerance = {tolerance!r}: expected a finite number > 0")
    for key, v in (("min_step", min_step), ("max_step", max_step), ("initial_step", initial_step)):
        if v is not None and (not _real(v) or v <= 0):
            out.append(f"{key} = {v!r}: expected a finite number of seconds > 0 (or none)")
    if _real(min_step) and _real(max_step) and 0 < max_step < min_step:
        out.append(f"min_step = {min_step!r} s is more than max_step = {max_step!r} s")
    if not _real(safety) or not 0 < safety <= 1:
        out.append(f"safety = {safety!r}: expected a number in (0, 1]")
    if not _real(grow_max) or grow_max < 1:
        out.append(f"grow_max = {grow_max!r}: expected a finite number >= 1")
    if not _real(shrink_min) or not 0 < shrink_min < 1:
        out.append(f"shrink_min = {shrink_min!r}: expected a number in (0, 1)")
    if output_every is not None and (isinstance(output_every, (bool, np.bool_))
                                     or not isinstance(output_every, numbers.Integral) or output_every < 1):
        out.append(f"output_every = {output_every!r}: expected a whole number of base steps >= 1 (or none)")
    if error_estimate not in ESTIMATES:
        out.append(f"error_estimate = {error_estimate!r}: expected one of {', '.join(map(repr, ESTIMATES))}")
    return out


class StepControl(Algorithm):
    """Gauss-Seidel macro steps of a varying length chosen from a local error estimate (module docstring).

    Parameters
    ----------
    order : sequence of str, optional
        The stepping order (every slave once); default: the connection graph's.
    tolerance : float
        The largest accepted error estimate per step (relative, per coupling).
    min_step, max_step : float, optional
        Shortest and longest step (s), whole multiples of the base macro step;
        default: one base step (two for step doubling) and the whole run.
    initial_step : float, optional
        The first step tried (s), a whole multiple of the base step; default ``min_step``.
    safety : float
        Factor in (0, 1] on the step the estimate predicts.
    grow_max, shrink_min : float
        Bounds of the factor from one step to the next (``grow_max >= 1``,
        ``0 < shrink_min < 1``); no growth right after a rejected step.
    output_every : int, optional
        Base steps between output points: every step ends on or before the
        next one, so the output grid ``t0 + j * output_every * h`` is hit exactly.
    error_estimate : {'extrapolation', 'doubling'}
        The defect of the held inputs (one pass per step) or step doubling.

    Raises
    ------
    ConfigurationError
        One line naming every option with a bad value.
    """

    name = "step-control"

    def __init__(self, order: Sequence[str] | None = None, tolerance: float = 1e-6, min_step: float | None = None,
                 max_step: float | None = None, initial_step: float | None = None, safety: float = 0.9,
                 grow_max: float = 2.0, shrink_min: float = 0.2, output_every: int | None = None,
                 error_estimate: str = "extrapolation") -> None:
        super().__init__(order)
        problems = _option_problems(tolerance, min_step, max_step, initial_step, safety, grow_max, shrink_min,
                                    output_every, error_estimate)
        if problems:
            raise ConfigurationError(problems, what=self.name)
        self.tolerance = float(tolerance)
        self.min_step = None if min_step is None else float(min_step)
        self.max_step = None if max_step is None else float(max_step)
        self.initial_step = None if initial_step is None else float(initial_step)
        self.safety = float(safety)
        self.grow_max = float(grow_max)
        self.shrink_min = float(shrink_min)
        self.output_every = None if output_every is None else int(output_every)
        self.error_estimate = str(error_estimate)

    @property
    def estimate_order(self) -> int:
        """``p``: the estimate scales with the step length to the power ``p + 1``."""
        return ESTIMATES[self.error_estimate] - 1

    def counts(self, h: float, n_steps: int) -> tuple[int, int, int]:
        """``(k_min, k_max, k_initial)``: the step bounds and the first step in base steps of ``h``.

        Raises
        ------
        ConfigurationError
            One line naming every time that is not a whole number of base
            steps, or bounds that do not fit each other.
        """
        problems: list[str] = []

        def count(key: str, x: float | None, default: int) -> int:
            if x is None:
                return default
            c = x / h
            if abs(c - round(c)) > 1e-9 * max(1.0, c) or round(c) < 1:
                problems.append(f"{key} = {x!r} s is not a whole number of base steps of {h!r} s")
                return default
            return int(round(c))

        doubling = self.error_estimate == "doubling"
        k_min = count("min_step", self.min_step, 2 if doubling else 1)
        k_max = count("max_step", self.max_step, max(n_steps, k_min))
        k_init = count("initial_step", self.initial_step, k_min)
        if doubling and k_min < 2:
            problems.append(f"min_step = {self.min_step!r} s is one base step; error_estimate = 'doubling' "
                            "needs at least two (it compares one step with two halves)")
        if k_min > k_max and not problems:
            problems.append(f"min_step = {k_min * h!r} s is more than max_step = {k_max * h!r} s")
        if not problems and not k_min <= k_init <= k_max:
            problems.append(f"initial_step = {k_init * h!r} s is outside [min_step, max_step] = "
                            f"[{k_min * h!r}, {k_max * h!r}] s")
        if problems:
            raise ConfigurationError(problems, what=self.name)
        return k_min, k_max, k_init

    def start(self, plan: StepPlan) -> MacroStep:
        """Check the members and the times, move every input and return the controlled macro step.

        Raises
        ------
        ConfigurationError
            Members with a step multiple above 1, members that cannot save and
            restore their state, or step bounds that do not fit the base step.
        """
        multi = [f"{s.name} (step_multiple = {s.multiple})" for s in plan.slaves if s.multiple != 1]
        if multi:
            raise ConfigurationError([f"{', '.join(multi)}: step control steps every member over the step it "
                                      "chooses; set step_multiple = 1"], what=self.name)
        cannot = [s.name for s in plan.slaves if not s.slave.can_get_set_state]
        if cannot or not plan.can_save:
            raise ConfigurationError([f"{', '.join(cannot) or 'a member'} cannot save and restore its state "
                                      "(FMU state get/set), which step control needs to reject a step"],
                                     what=self.name)
        grid = plan.grid
        k_min, k_max, k_init = self.counts(grid.h, grid.n_steps)
        plan.transfer_all()
        return _Controller(self, plan, k_min, k_max, k_init).macro


class _Controller:
    """The per-run state of one step-controlled run (rule 1: the algorithm object holds none)."""

    def __init__(self, alg: StepControl, plan: StepPlan, k_min: int, k_max: int, k_init: int) -> None:
        self.plan = plan
        self.tol, self.safety = alg.tolerance, alg.safety
        self.grow_max, self.shrink_min = alg.grow_max, alg.shrink_min
        self.expo = 1.0 / ESTIMATES[alg.error_estimate]
        self.doubling = alg.error_estimate == "doubling"
        self.every = alg.output_every
        self.k_min, self.k_max, self.k_prop = k_min, k_max, k_init
        self.h, self.last = plan.grid.h, plan.grid.n_steps
        self.steps: list[tuple[Callable[[], None], Callable[[int, int], None]]] = []
        for s in plan.slaves:
            if s.advance is None:
                raise ConfigurationError([f"{s.name}: the step plan gives no advance(n, k), which step control "
                                          "steps with"], what=alg.name)
            self.steps.append((s.transfer or _nothing, s.advance))
        self.after_reject = False
        # one read per coupled source output (links from the same scalars share it)
        reads: dict[tuple[str, tuple[str, ...]], Callable[[], np.ndarray]] = {}
        sizes: dict[tuple[str, tuple[str, ...]], int] = {}
        for c in plan.couplings:
            key = (c.link.source, c.link.source_scalars)
            reads.setdefault(key, c.read)
            sizes[key] = c.size
        self.reads = list(reads.values())
        size = [sizes[key] for key in reads]
        self.offsets = np.concatenate([[0], np.cumsum(size)[:-1]]).astype(np.intp) if size else np.zeros(0, np.intp)
        self.values = self.read()
        self.peak = self.magnitude(self.values)
        stats = plan.stats
        stats.update({"error_estimate": alg.error_estimate, "tolerance": self.tol, "accepted": 0, "rejected": 0,
                      "below_tolerance_at_min_step": 0, "unestimated": 0, "min_step_s": None, "max_step_s": None,
                      "max_error": 0.0})
        self.stats = stats

    # ------------------------------------------------------------ the coupled values
    def read(self) -> np.ndarray:
        """Every coupled source output, concatenated."""
        if not self.reads:
            return np.zeros(0)
        return np.concatenate([r() for r in self.reads])

    def magnitude(self, v: np.ndarray) -> np.ndarray:
        """The largest ``|v|`` of each coupling."""
        return np.maximum.reduceat(np.abs(v), self.offsets) if v.size else np.zeros(0)

    def error(self, a: np.ndarray, b: np.ndarray) -> float:
        """The largest over the couplings of ``max |a - b|`` over the coupling's scale (module docstring)."""
        if not a.size:
            return 0.0
        d = np.maximum.reduceat(np.abs(a - b), self.offsets)
        scale = np.maximum(self.peak, np.maximum(self.magnitude(a), self.magnitude(b)))
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = np.where(d > 0, d / scale, 0.0)
        e = float(rel.max())
        return e if math.isfinite(e) else math.inf

    # ------------------------------------------------------------ stepping
    def sweep(self, n: int, k: int) -> None:
        """One Gauss-Seidel pass: every slave takes its inputs, then steps from base step ``n`` over ``k``."""
        for transfer, advance in self.steps:
            transfer()
            advance(n, k)

    def attempt(self, n: int, k: int, snap: Any) -> tuple[float, np.ndarray]:
        """Step from ``n`` over ``k`` (doubling: as two halves); ``(error estimate, coupled values at n + k)``."""
        if not self.doubling:
            self.sweep(n, k)
            end = self.read()
            return self.error(end, self.values), end
        if k < 2:
            self.sweep(n, k)
            self.stats["unestimated"] += 1
            return 0.0, self.read()
        self.sweep(n, k)
        whole = self.read()
        self.plan.restore(snap)
        k1 = k // 2
        self.sweep(n, k1)
        self.sweep(n + k1, k - k1)
        end = self.read()
        return self.error(end, whole), end

    def factor(self, err: float) -> float:
        """``safety * (tol / err) ** (1 / (p + 1))`` (infinite for a zero estimate)."""
        if err <= 0.0:
            return math.inf
        if not math.isfinite(err):
            return 0.0
        return self.safety * (self.tol / err) ** self.expo

    def macro(self, n: int) -> int:
        """One accepted macro step from base step ``n``; returns the base step reached."""
        plan, stats = self.plan, self.stats
        while True:
            k = min(self.k_prop, self.k_max, self.last - n)
            if self.every is not None:
                k = min(k, (n // self.every + 1) * self.every - n)
            clipped = k < self.k_prop
            final = k <= self.k_min  # accepted whatever the estimate: nothing to roll back to
            snap = plan.save() if (not final or self.doubling) else None
            err, end = self.attempt(n, k, snap)
            f = self.factor(err)
            if err <= self.tol or final:
                break
            plan.restore(snap)
            stats["rejected"] += 1
            self.after_reject = True
            self.k_prop = max(self.k_min, min(_rounded(k * max(self.shrink_min, min(f, 1.0))), k - 1))
        if err > self.tol:
            stats["below_tolerance_at_min_step"] += 1
        stats["accepted"] += 1
        if math.isfinite(err):
            stats["max_error"] = max(stats["max_error"], err)
        length = k * self.h
        stats["min_step_s"] = length if stats["min_step_s"] is None else min(stats["min_step_s"], length)
        stats["max_step_s"] = length if stats["max_step_s"] is None else max(stats["max_step_s"], length)
        # the next step: the controller, no growth right after a rejection; a step cut short by
        # the stop time or an output point may return to the step proposed before it
        grow = 1.0 if self.after_reject else self.grow_max
        new = k * min(grow, max(self.shrink_min, f))
        if clipped:
            new = max(new, min(float(self.k_prop), k * f))
        self.k_prop = min(self.k_max, max(self.k_min, _rounded(new)))
        self.after_reject = False
        self.values = end
        if end.size:
            self.peak = np.maximum(self.peak, self.magnitude(end))
        n += k
        plan.publish(n)
        return n


def _rounded(x: float) -> int:
    """``x`` rounded half up to a whole number of base steps (at least 1)."""
    return max(1, int(math.floor(x + 0.5))) if math.isfinite(x) else 1 << 62
