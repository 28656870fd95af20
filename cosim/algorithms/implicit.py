"""Implicit coupling with rollback: each macro step repeated until the coupled values converge.

A macro step (a *time window* in preCICE's words) from ``t_n`` to ``t_{n+1}``:

1. ``snap = plan.save()`` (every slave's state and the held values);
2. write the current guess ``x`` of every coupled input (through
   :attr:`~cosim.core.exchange.Coupling.write`) and step every due slave from
   those inputs;
3. read every coupling's source outputs at ``t_{n+1}``: ``x~ = H(x)``;
4. if every coupling's relative residual (below) is at most
   ``coupling_tolerance``, publish and return ``n + 1``; otherwise
   ``plan.restore(snap)``, ``x <- acceleration(x, x~)`` and go to 2.

The first guess is extrapolated linearly from the values at ``t_{n-1}`` and
``t_n`` (``initial_guess = "linear"``) or is the values at ``t_n`` (``"hold"``).

At convergence every input a slave stepped with equals the value its source
produced at the end of the step: the scheme is the implicit one of the coupled
system, stable where the explicit schemes diverge (added mass, stiff
feedback), with the first-order accuracy in ``h`` of inputs held over the
step; ``waveform = "linear"`` can make it second order (below).

Schemes. ``"parallel"`` (default): every due slave steps from the guesses
(Jacobi-style, worker processes overlapped); every coupling is an unknown.
``"serial"``: the due slaves step one after another in the algorithm's order
(default: the connection graph's), each given the new outputs of the slaves
before it (Gauss-Seidel-style, preCICE's serial-implicit); only the couplings
from a slave to one at or before it in the order are unknowns. Both have the
same fixed point; the serial one has fewer unknowns and, for a loop of several
slaves, a better conditioned iteration: a single Aitken factor cannot converge
a parallel loop whose Jacobi iteration has eigenvalues of both signs or complex
ones (two slaves exchanging an added-mass coupling give ``+-i sqrt(ratio)``).

Residual. For coupling ``c`` with guess ``x_c`` and returned ``x~_c``
(vectors of the link's scalars),

    r_c = |x~_c - x_c|_2 / max(|x~_c|_2, floor * M_c),

with ``M_c`` the largest norm the coupling's values (guesses and returns)
have had in the run so far and ``floor`` the option ``scale_floor`` (default
1e-3). The floor keeps a signal passing through zero from demanding an
absolute accuracy of ``tolerance * |x~|`` at its zero crossing: there the
residual is measured against a thousandth of the signal's size. A signal that
has been exactly zero in every iterate has ``r_c = 0``.

Accelerations (:mod:`cosim.algorithms.acceleration`, with their sources):
``"none"`` (plain fixed point), ``"constant"`` (under-relaxation by
``initial_omega``), ``"aitken"`` (Küttler & Wall 2008), ``"iqn-ils"``
(Degroote, Bathe & Vierendeels 2009, with the columns of ``reuse`` past
windows and the QR2 filter). They act on the concatenation of the unknown
Real couplings, each scaled by ``1 / M_c`` (so that a torque in N m and an
acceleration in rad/s^2 count alike, preCICE's *value preconditioner*).
Couplings into Integer or Boolean inputs, or with a type conversion, are not
accelerated: their next guess is what the source returned.

Waveforms. ``"constant"``: a target steps with the guess ``x`` held over the
step (the value at ``t_{n+1}``). ``"linear"``: the coupled input is the linear
function ``u(t) = x_n + (x - x_n)(t - t_n) / h`` over the step, ``x_n`` the
source's output at ``t_n``. A target that takes input derivatives
(:attr:`~cosim.core.exchange.Coupling.write_derivative`, FMI
``canInterpolateInputs``) is given the value ``x_n`` and the first derivative
``(x - x_n) / h``; one that does not is given the mean of the two ends,
``(x_n + x) / 2``: the exact mean of a linear input over the step and the
trapezoidal rule's for a smooth one (error ``h^3 u''/12`` per step), so
that what the target accumulates from it (a momentum from a torque) is second
order. That holds for outputs that are values *at* ``t_{n+1}`` (a state, a
function of the state). An output that is itself a mean over the step or is
computed from held inputs (a sampled controller's command, a wheel torque
averaged over the step, an acceleration evaluated with the held torque) must
stay held: the ends' mean of two step means lags by half a step, and in a
strong coupling that lag is unstable. Such outputs are held (constant
waveform) when their FMI variability is ``discrete`` or when the option
``hold`` lists them (``["attitude.w_dot", ...]``).

Multi-rate members are supported: a member due only every ``m`` base steps
steps only when due, from the guesses of its inputs at the end of the base
step (held: a linear waveform over one base step says nothing about the rest of
its step); its outputs are published by the exchange at the end of its step,
so within a window the couplings it drives hold the published values and need
no iteration. Couplings into a member that is not due are not written.

String connections are moved by the exchange's transfers before each
iteration (from the values at ``t_n``): they are not iterated.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from components.base import split_element
from components.errors import CosimError

from cosim.algorithms.acceleration import ACCELERATIONS, make_acceleration
from cosim.algorithms.base import Algorithm, MacroStep
from cosim.core.exchange import Coupling
from cosim.core.plan import StepPlan, step_overlapped
from cosim.errors import ConfigurationError

__all__ = ["Implicit", "NotConvergedError", "coupling_label"]

_WAVEFORMS = ("constant", "linear")
_ON_NONCONVERGENCE = ("error", "accept")
_GUESSES = ("hold", "linear")
_SCHEMES = ("parallel", "serial")


class NotConvergedError(CosimError):
    """A macro step of implicit coupling did not converge (``on_nonconvergence = "error"``).

    Attributes
    ----------
    coupling : str
        The worst coupling, ``source.port -> target.port``.
    residual : float
        Its relative residual after the last iteration.
    time : float
        The start time (s) of the macro step.
    """

    def __init__(self, message: str, coupling: str = "", residual: float = float("nan"),
                 time: float = float("nan")) -> None:
        super().__init__(message)
        self.coupling = coupling
        self.residual = residual
        self.time = time


def coupling_label(c: Coupling) -> str:
    """``source.port -> target.port`` of a coupling (ports from its scalars' names, ``D[1]`` -> ``D``)."""
    def ports(scalars: Sequence[str]) -> str:
        return ",".join(dict.fromkeys(split_element(s)[0] for s in scalars))
    link = c.link
    return f"{link.source}.{ports(link.source_scalars)} -> {link.target}.{ports(link.target_scalars)}"


def _number(value: Any, name: str, lo: float, hi: float = math.inf, lo_open: bool = True) -> str | None:
    """A problem with a numeric option, or None."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(value)) or (float(value) <= lo if lo_open else float(value) < lo) \
            or float(value) > hi:
        left = "(" if lo_open else "["
        right = "]" if math.isfinite(hi) else ")"
        return f"{name} must be a number in {left}{lo:g}, {hi:g}{right}, got {value!r}"
    return None


def _whole(value: Any, name: str, lo: int) -> str | None:
    """A problem with a whole-number option, or None."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        return f"{name} must be a whole number >= {lo}, got {value!r}"
    return None


def _hold_problem(hold: Any) -> str | None:
    if isinstance(hold, str) or not isinstance(hold, (list, tuple)) or \
            not all(isinstance(h, str) and h.count(".") >= 1 and all(h.split(".", 1)) for h in hold):
        return f"hold must be a list of 'component.port' outputs, got {hold!r}"
    return None


def _choice(value: Any, name: str, options: Sequence[str]) -> str | None:
    if value not in options:
        return f"{name} must be one of {', '.join(repr(o) for o in options)}, got {value!r}"
    return None


class Implicit(Algorithm):
    """Implicit coupling with rollback and an accelerated fixed-point iteration (module docstring).

    Parameters
    ----------
    order : sequence of str, optional
        The order in which due slaves are stepped within an iteration. Parallel
        scheme: the values do not depend on it (default: declaration order);
        serial: each slave takes the new values of those before it (default:
        the connection graph's order).
    coupling_tolerance : float
        Converged when every coupling's relative residual is at most this.
    max_iterations : int
        The most iterations (steps of the window) per macro step.
    acceleration : {'iqn-ils', 'aitken', 'constant', 'none'}
        How the next guess is made (:mod:`cosim.algorithms.acceleration`).
    reuse : int
        IQN-ILS: past windows whose columns are reused (0: none).
    on_nonconvergence : {'error', 'accept'}
        After ``max_iterations`` without convergence: raise a one-line
        :class:`NotConvergedError` naming the worst coupling, or keep the last
        iterate and count the step in the run's stats (``not_converged``).
    input_derivatives : bool
        Under ``waveform = "linear"``, give the slope as an input derivative to the
        targets that take them (default); ``False``: every target gets the held
        step-midpoint value, as a target without derivatives does.
    waveform : {'constant', 'linear'}
        The coupled inputs over the step: held at the guess, or linear from the
        value at ``t_n`` to the guess (second order).
    initial_omega : float
        Relaxation of the first iteration (``aitken``, ``iqn-ils`` without
        columns) or of every iteration (``constant``); in (0, 1].
    filter_eps : float
        IQN-ILS: the QR2 filter's threshold, in [0, 1).
    scale_floor : float
        The residual's floor relative to the coupling's largest size so far, in (0, 1].
    initial_guess : {'linear', 'hold'}
        The first guess of a window: extrapolated linearly from the values at
        ``t_{n-1}`` and ``t_n`` (couplings from slaves stepping every base
        step), or the values at ``t_n``.
    scheme : {'parallel', 'serial'}
        Slaves step from the guesses (Jacobi-style) or one after another, each
        from the new values of those before it (Gauss-Seidel-style).
    hold : sequence of str
        ``component.port`` outputs exchanged held under ``waveform = "linear"``
        (step means, values computed from held inputs), besides those of FMI
        variability ``discrete``.

    Raises
    ------
    ConfigurationError
        Every option that is not valid, in one message.

    Notes
    -----
    The run's :attr:`~cosim.core.result.RunResult.stats`: ``iterations``
    (total over the run), ``macro_steps``, ``max_iterations_in_a_step``,
    ``not_converged`` (steps accepted without convergence),
    ``worst_residual`` (the largest final residual of any step) and, when some
    step did not converge, ``not_converged_first`` (one line: when, which
    coupling, what residual).
    """

    name = "implicit"

    def __init__(self, order: Sequence[str] | None = None, coupling_tolerance: float = 1e-10,
                 max_iterations: int = 50, acceleration: str = "iqn-ils", reuse: int = 8,
                 on_nonconvergence: str = "error", waveform: str = "constant", initial_omega: float = 0.5,
                 filter_eps: float = 1e-2, scale_floor: float = 1e-3, initial_guess: str = "linear",
                 scheme: str = "parallel", hold: Sequence[str] = (), input_derivatives: bool = True) -> None:
        super().__init__(order)
        problems = [p for p in (
            _number(coupling_tolerance, "coupling_tolerance", 0.0, 1.0),
            _whole(max_iterations, "max_iterations", 1),
            _choice(acceleration, "acceleration", ACCELERATIONS),
            _whole(reuse, "reuse", 0),
            _choice(on_nonconvergence, "on_nonconvergence", _ON_NONCONVERGENCE),
            _choice(waveform, "waveform", _WAVEFORMS),
            _number(initial_omega, "initial_omega", 0.0, 1.0),
            _number(filter_eps, "filter_eps", 0.0, 1.0, lo_open=False) or
            (None if float(filter_eps) < 1.0 else f"filter_eps must be below 1, got {filter_eps!r}"),
            _number(scale_floor, "scale_floor", 0.0, 1.0),
            _choice(initial_guess, "initial_guess", _GUESSES),
            _choice(scheme, "scheme", _SCHEMES),
            _hold_problem(hold),
            None if isinstance(input_derivatives, bool) else
            f"input_derivatives must be true or false, got {input_derivatives!r}",
        ) if p]
        if problems:
            raise ConfigurationError(problems, what="algorithm 'implicit'")
        self.coupling_tolerance = float(coupling_tolerance)
        self.max_iterations = int(max_iterations)
        self.acceleration = str(acceleration)
        self.reuse = int(reuse)
        self.on_nonconvergence = str(on_nonconvergence)
        self.waveform = str(waveform)
        self.input_derivatives = input_derivatives
        self.initial_omega = float(initial_omega)
        self.filter_eps = float(filter_eps)
        self.scale_floor = float(scale_floor)
        self.initial_guess = str(initial_guess)
        self.scheme = str(scheme)
        self.hold = [str(h) for h in hold]

    def default_order(self, names, links) -> list[str]:
        """Parallel: declaration order (the values do not depend on it); serial: the connection graph's."""
        return list(names) if self.scheme == "parallel" else super().default_order(names, links)

    def problems(self, names: Sequence[str]) -> list[str]:
        """The order's problems and ``hold`` entries naming unknown components."""
        p = super().problems(names)
        unknown = [h for h in self.hold if h.split(".", 1)[0] not in names]
        if unknown:
            p.append(f"hold names unknown component(s) in {unknown}; components are: {', '.join(names)}")
        return p

    def start(self, plan: StepPlan) -> MacroStep:
        """Refuse members without state save/restore, move every input, return the implicit macro step."""
        bad = []
        for h in self.hold:
            comp, port = h.split(".", 1)
            slave = plan.exchange.slaves.get(comp)
            info = slave.ports.get(port) if slave is not None else None
            if info is None or info.causality != "output":
                outs = [p for p, i in slave.ports.items() if i.causality == "output"] if slave is not None else []
                bad.append(f"hold: {h} is not an output; outputs of {comp} are: {', '.join(outs)}")
        if bad:
            raise ConfigurationError(bad, what="algorithm 'implicit'")
        if not plan.can_save:
            cannot = [s.name for s in plan.slaves if not s.slave.can_get_set_state]
            raise ConfigurationError([f"{', '.join(cannot)} cannot save and restore its state (FMU state "
                                      "get/set), which implicit coupling needs to repeat a macro step; "
                                      "run it with jacobi or gauss-seidel"], what="algorithm 'implicit'")
        plan.transfer_all()
        return _ImplicitRun(self, plan).macro

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in vars(self).items())
        return f"Implicit({opts})"


class _ImplicitRun:
    """The per-run state of one implicit run (the algorithm object holds configuration only)."""

    def __init__(self, alg: Implicit, plan: StepPlan) -> None:
        self.derivatives = alg.input_derivatives
        self.alg = alg
        self.plan = plan
        self.h = plan.grid.h
        slaves = plan.exchange.slaves
        by_name = {s.name: s for s in plan.slaves}
        self.by_name = by_name
        rank = {s.name: k for k, s in enumerate(plan.slaves)}
        serial = alg.scheme == "serial"

        def direct(c: Coupling) -> bool:
            # serial: a value from a slave stepped before its target in this window is taken as
            # it comes; one from a multi-rate slave is its published value either way
            src = c.link.source
            return serial and (by_name[src].multiple != 1 or rank[src] < rank[c.link.target])

        #: the couplings iterated on (the unknowns ``x``) and the others
        self.couplings = [c for c in plan.couplings if not direct(c)]
        self.slices: list[slice] = []
        start = 0
        for c in self.couplings:
            self.slices.append(slice(start, start + c.size))
            start += c.size
        self.size = start
        #: where each coupling starts in ``x`` (its slices are consecutive): for :meth:`norms`
        self.starts = np.array([sl.start for sl in self.slices if sl.stop > sl.start], dtype=np.intp)
        self.labels = [coupling_label(c) for c in self.couplings]
        # Real couplings without conversion are accelerated; the others take what was returned
        self.real = np.zeros(self.size, dtype=bool)
        self.every_step = np.zeros(self.size, dtype=bool)  # the source steps every base step
        for c, sl in zip(self.couplings, self.slices):
            target = slaves[c.link.target]
            types = {target.variables[s].type for s in c.link.target_scalars if s in target.variables}
            self.real[sl] = c.link.convert is None and types <= {"Real"}
            self.every_step[sl] = by_name[c.link.source].multiple == 1
        # what each slave is given before it steps: (coupling, its slice in x or None: read it fresh,
        # its slice in the values at t_n, linear waveform or held)
        at_n = {id(c): k for k, c in enumerate(plan.couplings)}
        n_slices: list[slice] = []
        start = 0
        for c in plan.couplings:
            n_slices.append(slice(start, start + c.size))
            start += c.size
        self.all_couplings = list(plan.couplings)
        self.n_size = start
        self.n_slices = n_slices
        mine = {id(c): sl for c, sl in zip(self.couplings, self.slices)}
        self.inputs: dict[str, list[tuple[Coupling, slice | None, slice, bool]]] = {s.name: [] for s in plan.slaves}
        hold = set(alg.hold)
        for c in plan.couplings:
            src = slaves[c.link.source]
            held = by_name[c.link.target].multiple != 1 or all(
                getattr(src.variables.get(s), "variability", None) == "discrete"
                or f"{c.link.source}.{split_element(s)[0]}" in hold for s in c.link.source_scalars)
            self.inputs[c.link.target].append((c, mine.get(id(c)), n_slices[at_n[id(c)]],
                                               alg.waveform == "linear" and not held))
        # slaves with String inputs get them by their transfers (explicitly, from the values at t_n)
        text_targets = {link.target for link in plan.exchange.links if link.text}
        self.text_moves = {s.name: s.transfer for s in plan.slaves if s.name in text_targets and s.transfer is not None}
        self.scale = np.zeros(len(self.couplings))  # M_c: the largest norm seen per coupling
        self.previous: np.ndarray | None = None  # the values at t_{n-1}
        self.acc = make_acceleration(alg.acceleration, initial_omega=alg.initial_omega, reuse=alg.reuse,
                                     filter_eps=alg.filter_eps)
        self.serial = serial
        stats = plan.stats
        stats.update(iterations=0, macro_steps=0, max_iterations_in_a_step=0, not_converged=0, worst_residual=0.0)
        self.stats = stats

    # ------------------------------------------------------------ the pieces of a window
    def read(self) -> np.ndarray:
        """The published source values of the iterated couplings, concatenated."""
        out = np.empty(self.size)
        for c, sl in zip(self.couplings, self.slices):
            out[sl] = c.read()
        return out

    def read_all(self) -> np.ndarray:
        """The published source values of every coupling (the values at t_n), concatenated."""
        out = np.empty(self.n_size)
        for c, sl in zip(self.all_couplings, self.n_slices):
            out[sl] = c.read()
        return out

    def norms(self, v: np.ndarray) -> np.ndarray:
        """The 2-norm of each iterated coupling's part of ``v``."""
        if len(self.starts) == len(self.slices) and len(self.starts):
            return np.sqrt(np.add.reduceat(v * v, self.starts))
        return np.array([math.sqrt(float(v[sl] @ v[sl])) for sl in self.slices])

    def give(self, name: str, x: np.ndarray, x_n: np.ndarray) -> None:
        """Write slave ``name``'s coupled inputs: the guesses in ``x`` or fresh reads, per the waveform."""
        move = self.text_moves.get(name)
        if move is not None:
            move()
        for c, sl, sl_n, linear in self.inputs[name]:
            value = x[sl] if sl is not None else c.read()
            if not linear:
                c.write(value)
            elif c.write_derivative is not None and self.derivatives:
                # u(t) = x_n + (x - x_n)(t - t_n)/h: the value at t_n, then its slope
                start = x_n[sl_n]
                c.write(start)
                c.write_derivative(1, (value - start) / self.h)
            else:
                # the step-midpoint value: a linear input's exact mean over the step
                c.write(0.5 * (x_n[sl_n] + value))

    def residuals(self, x: np.ndarray, xt: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Each coupling's relative residual (module docstring); 0 for couplings into slaves not due."""
        nx, nt = self.norms(x), self.norms(xt)
        self.scale = np.maximum(self.scale, np.maximum(nx, nt))
        nr = self.norms(xt - x)
        den = np.maximum(nt, self.alg.scale_floor * self.scale)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(den > 0.0, nr / np.where(den > 0.0, den, 1.0), np.where(nr > 0.0, np.inf, 0.0))
        return np.where(active, r, 0.0)

    def weights(self, active_rows: np.ndarray) -> np.ndarray:
        """Per-element weights of the accelerated values: 1 / M_c, 0 where not accelerated."""
        w = np.zeros(self.size)
        for k, sl in enumerate(self.slices):
            w[sl] = 1.0 / self.scale[k] if self.scale[k] > 0.0 else 1.0
        return np.where(active_rows, w, 0.0)

    # ------------------------------------------------------------ the macro step
    def macro(self, n: int) -> int:
        alg, plan = self.alg, self.plan
        due_slaves = [s for s in plan.slaves if s.multiple == 1 or n % s.multiple == 0]
        due = {s.name for s in due_slaves}
        x_n = self.read_all()
        x_now = self.read()
        self.scale = np.maximum(self.scale, self.norms(x_now))
        x = x_now.copy()
        if alg.initial_guess == "linear" and self.previous is not None:
            x = np.where(self.every_step, 2.0 * x_now - self.previous, x_now)
        self.previous = x_now
        active = np.array([c.link.target in due for c in self.couplings], dtype=bool)
        active_rows = np.zeros(self.size, dtype=bool)
        for k, sl in enumerate(self.slices):
            active_rows[sl] = active[k]
        accelerated = active_rows & self.real
        self.acc.start_window(self.weights(accelerated))
        snap = plan.save()
        k = 0
        while True:
            k += 1
            if self.serial:
                for s in due_slaves:  # each takes the newest values of the slaves before it
                    self.give(s.name, x, x_n)
                    s.step(n)
            else:
                for s in due_slaves:
                    self.give(s.name, x, x_n)
                step_overlapped(due_slaves, n)
            xt = self.read()
            r = self.residuals(x, xt, active)
            worst = int(np.argmax(r)) if len(r) else 0
            r_max = float(r[worst]) if len(r) else 0.0
            if r_max <= alg.coupling_tolerance:
                break
            if k >= alg.max_iterations:
                self._not_converged(n, worst, r_max)
                break
            plan.restore(snap)
            nxt = self.acc.next(x, xt)
            x = np.where(accelerated, nxt, xt)
        st = self.stats
        st["iterations"] += k
        st["macro_steps"] += 1
        st["max_iterations_in_a_step"] = max(st["max_iterations_in_a_step"], k)
        st["worst_residual"] = max(st["worst_residual"], r_max)
        plan.publish(n + 1)
        return n + 1

    def _not_converged(self, n: int, worst: int, r: float) -> None:
        alg = self.alg
        t = self.plan.grid.time_of(n)
        label = self.labels[worst] if self.labels else "(no coupling)"
        what = (f"implicit coupling did not converge at t = {t:.9g} s in {alg.max_iterations} iterations: "
                f"worst coupling {label}, relative residual {r:.3g} > coupling_tolerance {alg.coupling_tolerance:g}")
        if alg.on_nonconvergence == "error":
            raise NotConvergedError(f"{what}; raise max_iterations, loosen coupling_tolerance, shorten the "
                                    "macro step or set on_nonconvergence = \"accept\"", label, r, t)
        self.stats["not_converged"] += 1
        self.stats.setdefault("not_converged_first", what)


