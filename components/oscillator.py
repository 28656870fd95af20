"""A mass on a wall spring and damper, coupled to a neighbour through a spring.

Two of these, each taking the other's position as input, make the classic
two-mass oscillator split at the coupling spring: the co-simulation example
with a closed-form answer (see :func:`two_mass_exact`).

Each mass obeys ``m x'' + c x' + (k + kc) x = kc u`` with ``u`` the
neighbour's position held over the step; the step is the exact solution of
that affine ODE (augmented matrix exponential), so all co-simulation error is
coupling error.

Input derivatives (:attr:`CoupledMass.interpolates_inputs`, up to order 2): with
``u(s) = u + u' s + u'' s^2 / 2`` over the step the augmented state
``[x, v, u, u', u'']`` with ``u' = u'``, ``(u')' = u''``, ``(u'')' = 0`` is
integrated by the exponential of its matrix (Van Loan's block form), exact for
inputs polynomial of degree 2 in time; ``F_coupling`` at the end of the step uses
``u(h)``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from .base import Component, Range, input_port, output_port, parameter, same_step

__all__ = ["CoupledMass", "two_mass_exact"]


class CoupledMass(Component):
    """One mass of the split two-mass oscillator.

    Ports
    -----
    parameters: ``m`` (kg), ``k`` (N/m), ``c`` (N.s/m), ``kc`` (N/m),
    ``x0`` (m), ``v0`` (m/s); input ``x_other`` (m); outputs ``x`` (m),
    ``v`` (m/s), ``F_coupling`` (N, force the coupling spring puts on this mass).
    """

    model_name = "CoupledMass"
    model_description = "Mass-spring-damper coupled to a neighbour by a spring (exact step, inputs held)"
    default_experiment = (0.0, 10.0, 1e-3)
    interpolates_inputs = True
    input_derivative_order = 2
    #: F_coupling = kc (x_other - x) from the start: the only initial output an input enters
    initial_dependencies = {"F_coupling": ("x_other",)}

    def declare_ports(self):
        pos = Range(0.0, None, lo_open=True)
        nonneg = Range(0.0, None)
        return [
            parameter("m", 1.0, "kg", "mass", check=pos),
            parameter("k", 1.0, "N/m", "spring to the wall", check=nonneg),
            parameter("c", 0.0, "N.s/m", "damper to the wall", check=nonneg),
            parameter("kc", 1.0, "N/m", "coupling spring stiffness", check=nonneg),
            parameter("x0", 0.0, "m", "initial position", check=Range()),
            parameter("v0", 0.0, "m/s", "initial velocity", check=Range()),
            input_port("x_other", "m", "position of the neighbouring mass"),
            output_port("x", "m", "position"),
            output_port("v", "m/s", "velocity"),
            output_port("F_coupling", "N", "coupling spring force on this mass"),
        ]

    def on_initialize(self, t0: float) -> None:
        self.state = {"y": np.array([self["x0"], self["v0"]], dtype=float), "h": -1.0, "Phi": None}
        self._outputs()

    def _transition(self, h: float) -> np.ndarray:
        # augmented state [x, v, u]: u' = 0 holds the input over the step
        m, k, c, kc = self["m"], self["k"], self["c"], self["kc"]
        a = np.array([[0.0, 1.0, 0.0], [-(k + kc) / m, -c / m, kc / m], [0.0, 0.0, 0.0]])
        return expm(a * h)

    def _transition_poly(self, h: float) -> np.ndarray:
        # augmented state [x, v, u, u', u'']: the input a polynomial of degree 2 over the step
        m, k, c, kc = self["m"], self["k"], self["c"], self["kc"]
        a = np.zeros((5, 5))
        a[0, 1] = 1.0
        a[1, :3] = [-(k + kc) / m, -c / m, kc / m]
        a[2, 3] = a[3, 4] = 1.0
        return expm(a * h)[:2]

    def on_step(self, t: float, h: float) -> None:
        if self.has_input_derivatives:
            self._step_poly(h)
            return
        if not same_step(h, self.state["h"]):  # t(n+1) - t(n) jitters in its last digits
            self.state["Phi"] = self._transition(h)
            self.state["h"] = h
        y = self.state["Phi"] @ np.array([*self.state["y"], self["x_other"]])
        self.state["y"] = y[:2]
        self._outputs()

    def _step_poly(self, h: float) -> None:
        # not cached in the state (get_state stays what it was): a step with input derivatives
        # is the exception, the held step the rule
        cache = getattr(self, "_poly", None)
        if cache is None or not same_step(h, cache[0]) or cache[1] != (self["m"], self["k"], self["c"], self["kc"]):
            cache = self._poly = (h, (self["m"], self["k"], self["c"], self["kc"]), self._transition_poly(h))
        u, du, d2u = self["x_other"], self.input_derivative("x_other", 1), self.input_derivative("x_other", 2)
        self.state["y"] = cache[2] @ np.array([*self.state["y"], u, du, d2u])
        self._outputs(u + h * du + 0.5 * h * h * d2u)

    def _outputs(self, u: float | None = None) -> None:
        # u: the input at the time reached (the held input when not given)
        x, v = self.state["y"]
        self["x"] = x
        self["v"] = v
        self["F_coupling"] = self["kc"] * ((self["x_other"] if u is None else u) - x)


def two_mass_exact(t: np.ndarray, m1: float, k1: float, c1: float, m2: float, k2: float,
                   c2: float, kc: float, y0: np.ndarray) -> np.ndarray:
    """Closed-form response of the coupled two-mass oscillator.

    Parameters
    ----------
    t : array of float
        Times (s), from 0.
    m1, k1, c1, m2, k2, c2, kc : float
        Masses, wall springs and dampers, coupling spring.
    y0 : array (4,)
        Initial ``[x1, v1, x2, v2]``.

    Returns
    -------
    ndarray (len(t), 4)
        ``[x1, v1, x2, v2]`` at each time.
    """
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(k1 + kc) / m1, -c1 / m1, kc / m1, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [kc / m2, 0.0, -(k2 + kc) / m2, -c2 / m2],
    ])
    w, v = np.linalg.eig(a)
    c = np.linalg.solve(v, np.asarray(y0, dtype=complex))
    out = (v[None, :, :] * (c[None, :] * np.exp(np.outer(t, w)))[:, None, :]).sum(axis=2)
    return out.real
