"""Input extrapolation for the explicit algorithms: coupled values as polynomials of time over a step.

Zero-order hold (``extrapolation = "constant"``, the default of
:class:`~cosim.algorithms.jacobi.Jacobi` and
:class:`~cosim.algorithms.gauss_seidel.GaussSeidel`) gives a slave, for the
whole step from ``t_n``, the newest published value of each coupled input: the
coupling error of one step is ``O(h)`` and the schemes are first order.
``"linear"`` and ``"quadratic"`` pass instead the polynomial of degree 1 or 2
through the newest 2 or 3 published values of the source (Busch 2016;
Arnold, Clauss & Schierz 2013), evaluated over the target's step:

* a target that takes input derivatives (:attr:`~cosim.slaves.base.Slave.can_interpolate_inputs`,
  FMI 2.0 ``canInterpolateInputs``) gets the polynomial's value at ``t_n``
  and its derivatives there (``fmi2SetRealInputDerivatives``): linear
  ``u' = (x_n - x_{n-1}) / h`` for equally spaced samples, quadratic also
  ``u'' = (x_n - 2 x_{n-1} + x_{n-2}) / h^2``; it integrates the polynomial
  itself, and the scheme is of order ``degree + 1`` (2, 3);
* a target that does not gets the one held value that integrates the
  polynomial exactly over its step, the polynomial's *mean* over the step:
  linear ``x_n + (x_n - x_{n-1}) / 2`` (its value at the step's midpoint),
  quadratic ``x_n + (x_n - x_{n-1}) / 2 + 5 (x_n - 2 x_{n-1} + x_{n-2}) / 12``
  (the weights ``23/12, -16/12, 5/12`` of Adams-Bashforth). The input's
  integral over the step is then right to ``O(h^(degree+2))`` but its first
  moment only to ``O(h^3)``: such a target is second order at best, whatever the degree.

The samples are the source's published values at its own publishing times,
as the target sees them when it steps (the base steps ``k`` at which the
source's published outputs changed; :mod:`cosim.core.exchange`). Under
Jacobi these are all at or before ``t_n`` (extrapolation); under Gauss-Seidel
a source stepped earlier in the same macro step has published at
``t_{n+1}`` and the polynomial *interpolates* between ``t_n`` and
``t_{n+1}`` (linear: the trapezoid mean ``(x_n + x_{n+1}) / 2``). A
multi-rate source (published every ``m`` base steps) is extrapolated from its
samples ``m`` apart over every step of a faster target, and a multi-rate
target steps over ``m`` base steps with the polynomial through the samples seen
at its own steps. Unequal spacing is handled exactly (Newton's divided
differences). The first steps of a run use the samples there are (one: held,
two: linear).

What is never extrapolated, always held at its newest value: links of
Integer, Boolean or String values or with a type conversion; outputs of FMI
variability ``discrete`` (piecewise constant by declaration: a sampled-data
controller's command, a mean over the step; a component's
:attr:`~components.base.Component.held_outputs`); and the inputs or outputs
named in the algorithm's ``hold`` option.

:func:`newton_coefficients`, :func:`taylor_at_start` and :func:`step_mean`
are the pure arithmetic; :class:`InputExtrapolation` is the per-run state an
algorithm's closure owns (rule 1 of :mod:`cosim.algorithms.base`).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from cosim.core.exchange import Coupling
from cosim.core.plan import StepPlan
from cosim.errors import ConfigurationError

__all__ = ["EXTRAPOLATIONS", "extrapolation_problems", "hold_problems", "report_extrapolation",
           "newton_coefficients", "taylor_at_start", "step_mean", "InputExtrapolation"]

#: The extrapolation options and the polynomial degree of each.
EXTRAPOLATIONS: dict[str, int] = {"constant": 0, "linear": 1, "quadratic": 2}

#: One sample: ``(s, x)``, ``s`` in base steps from the start of the target's step, ``x`` the values.
Sample = tuple[float, np.ndarray]


def extrapolation_problems(extrapolation: Any, input_derivatives: Any, hold: Any) -> list[str]:
    """What is wrong with the extrapolation settings of an explicit algorithm (empty: nothing)."""
    p = []
    if not isinstance(extrapolation, str) or extrapolation not in EXTRAPOLATIONS:
        p.append(f"extrapolation = {extrapolation!r}: expected one of "
                 f"{', '.join(repr(k) for k in EXTRAPOLATIONS)}")
    if not isinstance(input_derivatives, (bool, np.bool_)):
        p.append(f"input_derivatives = {input_derivatives!r}: expected true or false")
    if hold is not None and (isinstance(hold, str) or not all(isinstance(h, str) and "." in h for h in hold)):
        p.append(f"hold = {hold!r}: expected a list of 'component.port' names")
    return p


def hold_problems(hold: Sequence[str], names: Sequence[str]) -> list[str]:
    """The ``hold`` entries whose member is not one of ``names`` (the system's members)."""
    return [f"hold: {h!r} names no member; members are: {', '.join(names)}" for h in hold
            if h.partition(".")[0] not in names]


def report_extrapolation(plan: StepPlan, extrapolation: str, ext: "InputExtrapolation") -> None:
    """What a run's extrapolation does, in ``plan.stats`` (returned in the run's result): the option,
    the members given input derivatives (``input_derivatives_to``) and the links held (``held_links``)."""
    plan.stats["extrapolation"] = extrapolation
    plan.stats["input_derivatives_to"] = list(ext.interpolating)
    plan.stats["held_links"] = list(ext.held_links)


def newton_coefficients(samples: Sequence[Sample]) -> tuple[list[np.ndarray], list[float]]:
    """Newton's divided differences of the polynomial through ``samples`` (newest first, distinct ``s``).

    Returns ``(c, nodes)`` with ``p(s) = c0 + c1 (s - s0) + c2 (s - s0)(s - s1)`` (as many
    terms as samples, at most 3) and ``nodes = [s0, s1]``.
    """
    s = [float(k) for k, _ in samples]
    x = [np.asarray(v, dtype=float) for _, v in samples]
    c = [x[0]]
    if len(x) > 1:
        d01 = (x[0] - x[1]) / (s[0] - s[1])
        c.append(d01)
        if len(x) > 2:
            d12 = (x[1] - x[2]) / (s[1] - s[2])
            c.append((d01 - d12) / (s[0] - s[2]))
    return c, s[:2]


def taylor_at_start(samples: Sequence[Sample], h: float, orders: int) -> list[np.ndarray]:
    """``[p(0), p'(0), p''(0)][:orders + 1]`` of the polynomial through ``samples``, derivatives per second.

    ``h`` is the base step (s); orders above the polynomial's degree are zeros.
    """
    c, nodes = newton_coefficients(samples)
    zero = np.zeros_like(c[0])
    s0 = nodes[0]
    value = c[0]
    d1 = zero
    d2 = zero
    if len(c) > 1:
        value = value - c[1] * s0
        d1 = c[1]
        if len(c) > 2:
            s1 = nodes[1]
            value = value + c[2] * (s0 * s1)
            d1 = d1 - c[2] * (s0 + s1)
            d2 = 2.0 * c[2]
    out = [value, d1 / h, d2 / (h * h)]
    return out[:orders + 1]


def step_mean(samples: Sequence[Sample], steps: float) -> np.ndarray:
    """The mean over ``s`` in ``[0, steps]`` (base steps) of the polynomial through ``samples``.

    The one held value that integrates the polynomial exactly over the step: for
    samples at ``0, -1`` it is ``x_0 + (x_0 - x_1) / 2``.
    """
    c, nodes = newton_coefficients(samples)
    H = float(steps)
    s0 = nodes[0]
    out = c[0]
    if len(c) > 1:
        out = out + c[1] * (0.5 * H - s0)
        if len(c) > 2:
            s1 = nodes[1]
            out = out + c[2] * (H * H / 3.0 - 0.5 * H * (s0 + s1) + s0 * s1)
    return out


def _ports(slaves: dict[str, Any], name: str, scalars: Sequence[str]) -> str:
    """``member.port`` (ports joined by ``+``) of scalars of a slave, for reports."""
    want = set(scalars)
    ports = [p.name for p in slaves[name].ports.values() if want & set(p.scalars)]
    return f"{name}.{'+'.join(ports) or '+'.join(scalars)}"


class _Target:
    """What one slave's inputs need before each of its steps (see :class:`InputExtrapolation`)."""

    def __init__(self, name: str, multiple: int) -> None:
        self.name = name
        self.multiple = multiple
        self.held: list[Coupling] = []               # written with their newest value
        self.extrapolated: list[int] = []            # indices into InputExtrapolation._couplings
        self.slices: list[slice] = []                # their places in the target's write
        self.write: Callable[[np.ndarray], None] | None = None
        self.derivatives: list[Callable[[np.ndarray], None]] = []  # order 1, 2, ...
        self.buffer: np.ndarray = np.zeros(0)
        self.transfer: Callable[[], None] | None = None  # the plan's, for String links


class InputExtrapolation:
    """The per-run state of input extrapolation: the samples of every coupled value, and the writes.

    Made by an algorithm's :meth:`~cosim.algorithms.base.Algorithm.start` and owned
    by its macro step. :meth:`prepare` sets the inputs of a slave just before it
    steps; :meth:`stepped` and :meth:`published` tell it the base step of each
    slave's published outputs.

    Parameters
    ----------
    plan : StepPlan
        The run's plan (its couplings, exchange versions, slaves, grid).
    degree : int
        1 (linear) or 2 (quadratic).
    input_derivatives : bool
        Give targets that can interpolate their inputs the value and derivatives
        (else the held mean to every target).
    hold : sequence of str
        ``component.port`` names (inputs or outputs) whose links are held.

    Raises
    ------
    ConfigurationError
        A ``hold`` name that is no member's port.
    """

    def __init__(self, plan: StepPlan, degree: int, input_derivatives: bool, hold: Sequence[str] = ()) -> None:
        self.h = plan.grid.h
        self.last = plan.grid.n_steps
        self.degree = int(degree)
        slaves = {s.name: s.slave for s in plan.slaves}
        self.version = plan.exchange.version
        self.multirate = [s.name for s in plan.slaves if s.multiple > 1]
        self._seen = {n: self.version[n] for n in self.multirate}
        #: the base step of each slave's published outputs
        self.stamp: dict[str, int] = {n: 0 for n in slaves}
        held_ports = self._hold_ports(hold, slaves)
        self._couplings: list[Coupling] = []
        self._history: list[list[tuple[int, np.ndarray]]] = []
        self.targets: dict[str, _Target] = {s.name: _Target(s.name, s.multiple) for s in plan.slaves}
        text_targets = {link.target for link in plan.exchange.links if link.text}
        for s in plan.slaves:
            if s.name in text_targets:
                self.targets[s.name].transfer = s.transfer
        ext_scalars: dict[str, list[str]] = {}
        for c in plan.couplings:
            tg = self.targets[c.link.target]
            if self._held(c, slaves, held_ports):
                tg.held.append(c)
                continue
            sc = ext_scalars.setdefault(tg.name, [])
            tg.slices.append(slice(len(sc), len(sc) + c.size))
            sc.extend(c.link.target_scalars)
            tg.extrapolated.append(len(self._couplings))
            self._couplings.append(c)
            self._history.append([(0, c.read())])  # the initial published values
        self.interpolating: list[str] = []
        for name, scalars in ext_scalars.items():
            tg = self.targets[name]
            slave = slaves[name]
            tg.write = slave.writer(scalars)
            tg.buffer = np.empty(len(scalars))
            if input_derivatives and slave.can_interpolate_inputs:
                top = getattr(slave, "max_input_derivative_order", None)
                orders = self.degree if top is None else min(self.degree, int(top))
                tg.derivatives = [slave.derivative_writer(scalars, k) for k in range(1, orders + 1)]
                if tg.derivatives:
                    self.interpolating.append(name)
        self.held_links = [f"{_ports(slaves, c.link.source, c.link.source_scalars)} -> "
                           f"{_ports(slaves, c.link.target, c.link.target_scalars)}"
                           for t in self.targets.values() for c in t.held]

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _hold_ports(hold: Sequence[str], slaves: dict[str, Any]) -> set[tuple[str, str]]:
        out, problems = set(), []
        for item in hold or ():
            member, _, port = item.partition(".")
            slave = slaves.get(member)
            if slave is None:
                problems.append(f"hold: {item!r} names no member; members are: {', '.join(slaves)}")
            elif port not in slave.ports:
                problems.append(f"hold: {item!r}: {member} has no port {port!r}; its ports are: "
                                f"{', '.join(slave.ports)}")
            else:
                out.add((member, port))
        if problems:
            raise ConfigurationError(problems, what="extrapolation")
        return out

    @staticmethod
    def _held(c: Coupling, slaves: dict[str, Any], hold: set[tuple[str, str]]) -> bool:
        """Whether coupling ``c`` is held at its newest value instead of extrapolated."""
        link = c.link
        if link.convert is not None or link.text:
            return True
        src, dst = slaves[link.source], slaves[link.target]
        for name, scalars in ((link.source, link.source_scalars), (link.target, link.target_scalars)):
            slave = slaves[name]
            for sc in scalars:
                v = slave.variables.get(sc)
                if v is None or v.type != "Real":
                    return True
            ports = {p.name for p in slave.ports.values() if set(p.scalars) & set(scalars)}
            if any((name, p) in hold for p in ports):
                return True
        return any(getattr(src.variables.get(sc), "variability", None) == "discrete" for sc in link.source_scalars) \
            or any(getattr(dst.variables.get(sc), "variability", None) == "discrete" for sc in link.target_scalars)

    # ------------------------------------------------------------------ during the run
    def stepped(self, name: str, n: int) -> None:
        """Slave ``name`` (stepping every base step) stepped from base step ``n``: its outputs are those of ``n + 1``."""
        self.stamp[name] = n + 1

    def published(self, n: int) -> None:
        """``plan.publish(n)`` was called: multi-rate slaves whose outputs changed publish those of ``n``."""
        version, seen = self.version, self._seen
        for name in self.multirate:
            v = version[name]
            if v != seen[name]:
                seen[name] = v
                self.stamp[name] = n

    def prepare(self, name: str, n: int) -> None:
        """Set every coupled input of slave ``name`` for its step from base step ``n``."""
        tg = self.targets[name]
        if tg.transfer is not None:
            tg.transfer()
        for c in tg.held:
            c.write(c.read())
        if tg.write is None:
            return
        steps = min(tg.multiple, self.last - n)
        keep = self.degree + 1
        buf = tg.buffer
        dbufs = [np.empty_like(buf) for _ in tg.derivatives]
        stamp = self.stamp
        for i, sl in zip(tg.extrapolated, tg.slices):
            c = self._couplings[i]
            hist = self._history[i]
            k = stamp[c.link.source]
            if hist[0][0] != k:
                hist.insert(0, (k, c.read()))
                del hist[keep:]
            samples = [(kk - n, x) for kk, x in hist]
            if tg.derivatives:
                terms = taylor_at_start(samples, self.h, len(tg.derivatives))
                buf[sl] = terms[0]
                for d, t in zip(dbufs, terms[1:]):
                    d[sl] = t
            else:
                buf[sl] = step_mean(samples, steps)
        tg.write(buf)
        for w, d in zip(tg.derivatives, dbufs):
            w(d)
