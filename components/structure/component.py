"""The structural-modal component: the antenna in modal coordinates, with recoil and static correction.

State: mass-normalised modal coordinates ``eta`` and rates ``eta_dot`` of the
first ``n_modes`` modes of the antenna (clamped at paper nodes 1 and 17 to the
hub). With ``recoil`` (default) these are the *recoil modes* of the antenna on
a hub free to translate (:mod:`components.structure.reduction`, section 2): the
paper's hybrid-coordinate model pins the system mass centre to the hub frame,
which puts the free spacecraft's elastic frequencies up to 31 % off; with
``recoil = false`` they are the paper's clamped modes. Over a macro step of
length ``h`` with the inputs held, the modal equations of paper Sections 2 and
4.1 (eq. 22-23; with recoil eq. 23' of the reduction module, same form),

    eta'' + 2 zeta Lambda^(1/2) eta' + Lambda eta = Phi^T P - delta w'

(``P``: the thermal loads of eq. 19-21 plus, by default, the centrifugal load
``-w x (w x r)`` of the hub rate, the quadratic term of eq. 23)

are solved exactly: for every mode the affine ODE is written as an augmented
linear system ``[eta, eta', f]' = [[0, 1, 0], [-w^2, -2 zeta w, 1], [0, 0, 0]]``
whose matrix exponential (``scipy.linalg.expm``, cached per step size) is the
zero-order-hold discrete state space. Any macro step is therefore stable and
exact for held inputs; all co-simulation error is coupling error.

Inputs linear in time (input derivatives, :attr:`StructureModal.interpolates_inputs`).
When the master gives the inputs' first time derivatives at the start of the step
(``T_mean' ``, ``T_y'``, ``T_z'``, ``w'``, ``w_dot'``; FMI ``fmi2SetRealInputDerivatives``),
the inputs over the step are ``u(s) = u + u' s``, ``0 <= s <= h``, and the modal force
of eq. (23) is a polynomial in ``s``:

    f(s) = f0 + f1 s + f2 s^2,
    f0 = Q_T (T - T_ref) + C (w w^T) - delta w_dot          (eq. 19-21, 23)
    f1 = Q_T T'           + C (w w'^T + w' w^T) - delta w_dot'
    f2 =                    C (w' w'^T)                     (the centrifugal term only)

(``Q_T``: the modal thermal map of eq. 19-21, linear in the temperatures; ``C``: the
centrifugal map of the quadratic term of eq. 23). With ``x = [eta_i, eta_i']`` of one
mode, ``x' = A x + b f``, the exact solution is

    x(h) = e^(A h) x(0) + Gamma_0 f0 + Gamma_1 f1 + 2 Gamma_2 f2,
    Gamma_k = int_0^h e^(A (h - s)) b s^k / k! ds,

the zero-order-hold terms plus the first-order-hold ones (``Gamma_1``: the integral
of ``e^(A s) s``). All three come from one exponential (Van Loan's block form) of
the chain ``[x, f, f', f''/2]`` with ``f``'s derivatives constant:
``expm([[A, b, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]] h)``, rows of ``x``
(:func:`discrete_modal_step_polynomial`). The step is then exact for inputs linear
in time, the centrifugal load included (it is quadratic in ``s``). The outputs at
the end of the step (``D`` of eq. 24, the static correction, ``theta_res``,
``x_hub``) use the inputs there, ``u + u' h``.

Nodal displacements: ``Phi eta`` plus, with ``static_correction`` (default),
the quasi-static response of the truncated modes ``(K^-1 - Phi Lambda^-1 Phi^T) P``
(mode acceleration); three modes alone miss 92 % of the static thermal
deformation. The momentum of that residual deformation moves the hub: output
``theta_res = -J^-1 G_r^T M R P`` is the small rotation the attitude adds to
its own (input of the same name), ``x_hub`` the hub's translation (recoil).

The flexible torque on the hub (paper eq. 24),

    D = -delta^T (Phi^T P - Lambda eta - 2 zeta Lambda^(1/2) eta'),

is about the system mass centre in the body (= antenna) axes, so that the
attitude component integrates ``(J - delta^T delta) w' = -w x (J w + delta^T eta') + Tc + D``
(the full gyroscopic term of the total momentum, see :mod:`components.attitude`).

What ``D`` is after a step (parameter ``exchange``). ``'end'`` (default): eq. (24) at the
end of the step, a point value. An attitude holding it over its next step receives the
impulse ``h D(t + h)`` where the modes exerted ``integral D dt``: a first-order error in
the exchanged momentum that no coupling iteration removes. ``'mean'``: the exact mean of
``D`` over the step just taken. Eq. (23) gives ``Phi^T P - Lambda eta - 2 zeta Lambda^1/2
eta' = eta'' + delta w'``, so

    integral D dt = -delta^T (Delta eta' + delta integral w' dt)

with the exact step's ``Delta eta'``: no quadrature, whatever the frequencies. Paired
with an attitude publishing its mean ``w_dot = Delta w / h`` (``Attitude.exchange =
'mean'``), the converged exchange trades exactly the momentum both halves compute, so an
implicit coupling conserves the total momentum to its tolerance (docs/cosim.md,
"Exchanging step means"). The mean is a step quantity: hold it (a constant waveform);
interpolating between successive means makes the torque first order again.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np
from scipy.linalg import expm

from ..base import Choice, Component, Port, Predicate, Range, input_port, output_port, parameter, same_step
from ..errors import ParameterError
from ..spacecraft import HUB, STEEL, T_INITIAL, T_STRESS_FREE, TRUSS, TUBE
from .coupling import ModalModel, modal_model
from .geometry import check_truss_size
from .reduction import CoupledModes, coupled_modes

__all__ = ["StructureModal", "discrete_modal_step", "discrete_modal_step_polynomial"]


def discrete_modal_step(omega: np.ndarray, zeta: float, h: float) -> np.ndarray:
    """Zero-order-hold transition of decoupled modal oscillators.

    Parameters
    ----------
    omega : array (n,)
        Circular frequencies (rad/s).
    zeta : float
        Modal damping ratio.
    h : float
        Step (s).

    Returns
    -------
    ndarray (n, 2, 3)
        For mode ``i``: ``[eta, eta'](t + h) = F[i] @ [eta, eta', f](t)`` with the
        modal force ``f`` held over the step (rows 0-1 of the 3x3 exponential).
    """
    out = np.empty((len(omega), 2, 3))
    for i, w in enumerate(np.asarray(omega, dtype=float)):
        a = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * zeta * w, 1.0], [0.0, 0.0, 0.0]])
        out[i] = expm(a * h)[:2]
    return out


def discrete_modal_step_polynomial(omega: np.ndarray, zeta: float, h: float) -> np.ndarray:
    """The terms of decoupled modal oscillators forced by ``f(s) = f0 + f1 s + f2 s^2`` over a step.

    Parameters
    ----------
    omega : array (n,)
        Circular frequencies (rad/s).
    zeta : float
        Modal damping ratio.
    h : float
        Step (s).

    Returns
    -------
    ndarray (n, 2, 5)
        For mode ``i``: ``[eta, eta'](t + h) = P[i] @ [eta, eta', f0, f1, 2 f2]``. Columns 0-2
        are the zero-order hold of :func:`discrete_modal_step` (equal to it but for rounding),
        columns 3 and 4 ``Gamma_1 = int_0^h e^(A (h - s)) b s ds`` and
        ``Gamma_2 = int_0^h e^(A (h - s)) b s^2 / 2 ds`` (the module docstring).
    """
    out = np.empty((len(omega), 2, 5))
    for i, w in enumerate(np.asarray(omega, dtype=float)):
        a = np.zeros((5, 5))
        a[0, 1] = 1.0
        a[1, :3] = [-w * w, -2.0 * zeta * w, 1.0]
        a[2, 3] = a[3, 4] = 1.0
        out[i] = expm(a * h)[:2]
    return out


class StructureModal(Component):
    """Hoop-truss antenna in modal coordinates (paper Section 3.1 and eq. 22-24).

    Ports
    -----
    structural parameters: ``n_bays`` (16), ``n_modes`` (3), ``elements_per_beam`` (1).
    parameters: ``bay_width``, ``height`` (m), ``r_outer``, ``r_inner`` (m), ``E`` (Pa),
    ``nu``, ``rho`` (kg/m3), ``alpha_T`` (1/K), ``T_ref`` (K, stress-free T0),
    ``zeta`` (modal damping ratio), ``hub_mass`` (kg), ``hub_inertia`` (9, kg.m2,
    row-major about the hub centre), ``boom_length`` (m), ``centrifugal`` (Boolean,
    default true: the centrifugal load of the rate ``w``), ``recoil`` and
    ``static_correction`` (Boolean, default true), ``torque_model``
    ('physical' or 'external_torque'), ``exchange`` ('end' or 'mean': ``D`` at the end of
    the step or its mean over it), ``eta0``, ``eta_dot0`` (initial modal state),
    ``eta_init`` ('given': ``eta0``, ``eta_dot0``; 'static': at rest under the initial inputs,
    :meth:`StructureModal.static_modal_state`).
    inputs: ``T_mean``, ``T_y``, ``T_z`` (per beam, K), ``w`` (rad/s), ``w_dot`` (rad/s2).
    outputs: ``eta``, ``eta_dot`` (mass-normalised modal coordinates, kg^0.5 m and
    kg^0.5 m/s, declared dimensionless), ``D`` (N.m), ``u_nodes``, ``rot_nodes``
    (node-major x, y, z of the 2N truss nodes, antenna frame; m, rad), ``theta_res``
    (rad), ``x_hub`` (m).
    """

    model_name = "Structure"
    #: the thermal loads enter every initial output but the modal state; the hub rate enters D
    #: through the centrifugal load
    initial_dependencies = {
        "D": ("T_mean", "T_y", "T_z", "w", "w_dot"),
        "theta_res": ("T_mean", "T_y", "T_z"),
        # eta_init = 'static': the modes at rest under the initial loads (thermal, w, w_dot)
        **{o: ("T_mean", "T_y", "T_z", "w", "w_dot") for o in ("eta", "u_nodes", "rot_nodes", "x_hub")},
    }
    model_description = ("Hoop-truss antenna (3D frame FEM) in mass-normalised modal coordinates with hub "
                         "recoil and static correction: thermal loads eq. 19-21, flexible torque on the "
                         "hub eq. 24; exact ZOH step")
    default_experiment = (0.0, 100.0, 0.1)
    structural_defaults = {"n_bays": TRUSS.n_bays, "n_modes": 3, "elements_per_beam": TRUSS.elements_per_beam}
    #: exact for inputs linear in time (first-order hold, the module docstring)
    interpolates_inputs = True
    input_derivative_order = 1

    def check_structural(self) -> None:
        """Sizes within :func:`~components.structure.geometry.check_truss_size`, ``1 <= n_modes <= n_free``."""
        n = self.structural["n_bays"]
        e = self.structural["elements_per_beam"]
        check_truss_size(n, e, self.instance_name)
        n_free = 6 * (2 * n + 4 * n * (e - 1)) - 12
        nm = self.structural["n_modes"]
        if not 1 <= nm <= n_free:
            raise ParameterError(
                f"{self.instance_name}.n_modes = {nm}: expected at most {n_free} (the number of free DOFs of "
                f"the clamped truss) and at least 1"
            )

    def declare_ports(self) -> Iterable[Port]:
        n = int(self.structural["n_bays"])
        nm = max(1, int(self.structural["n_modes"]))
        nb = max(1, 4 * n)
        nn = max(1, 2 * n)
        pos = Range(0.0, None, lo_open=True)
        nonneg = Range(0.0, None)
        return [
            parameter("n_bays", TRUSS.n_bays, "", "number of bays N (>= 3)", type="Integer",
                      check=Range(3, None), structural=True),
            parameter("n_modes", 3, "", "number of kept constrained modes", type="Integer",
                      check=Range(1, None), structural=True),
            parameter("elements_per_beam", TRUSS.elements_per_beam, "", "frame elements per beam", type="Integer",
                      check=Range(1, None), structural=True),
            parameter("bay_width", TRUSS.bay_width, "m", "chord length L between ring nodes", check=pos),
            parameter("height", TRUSS.height, "m", "ring separation", check=pos),
            parameter("r_outer", TUBE.r_outer, "m", "tube outer radius R", check=pos),
            parameter("r_inner", TUBE.r_inner, "m", "tube inner radius r (< r_outer)", check=pos),
            parameter("E", STEEL.E, "Pa", "Young's modulus", check=pos),
            parameter("nu", STEEL.nu, "", "Poisson's ratio", check=Range(-1.0, 0.5, True, True)),
            parameter("rho", STEEL.rho, "kg/m3", "density", check=pos),
            parameter("alpha_T", STEEL.alpha_T, "1/K", "thermal expansion coefficient (Table 4)", check=nonneg),
            parameter("T_ref", T_STRESS_FREE, "K", "stress-free (assembly) temperature of the thermal loads, "
                      "eq. 19 (paper: equal to the initial temperature T0)", check=pos),
            parameter("zeta", 0.0, "", "modal damping ratio (all modes)", check=Range(0.0, 1.0, False, True)),
            parameter("hub_mass", HUB.hub_mass, "kg", "hub mass Mb", check=pos),
            parameter("hub_inertia", HUB.hub_inertia.ravel().tolist(), "kg.m2",
                      "hub inertia about its mass centre, 3x3 row-major, body axes", size=9,
                      check=Predicate(_spd9, "a symmetric positive definite 3x3 matrix (9 values, row-major)")),
            parameter("boom_length", HUB.boom_length, "m", "clamped post to hub mass centre along x", check=nonneg),
            parameter("centrifugal", True, "", "include the centrifugal load of the hub rate w "
                      "(quadratic term of eq. 23)", type="Boolean"),
            parameter("recoil", True, "", "hub free to translate (recoil modes); false: the paper's "
                      "hub-pinned hybrid coordinates", type="Boolean"),
            parameter("static_correction", True, "", "add the truncated modes' quasi-static response "
                      "(mode acceleration) to displacements and theta_res", type="Boolean"),
            parameter("torque_model", "physical", "", "'physical' (the paper's printed eq. 24, D = "
                      "-delta^T (Phi^T P - Lambda eta - 2 zeta Lambda^1/2 eta'), whose -H_ab P_a (M_a P_a)^-1 K_a "
                      "eta_a is the modal restoring term) or 'external_torque' (D = -delta^T Phi^T P: that term "
                      "and the damping term dropped, the modal force applied to the hub as an external torque; "
                      "not the printed equation, not physical: the momentum is not conserved)", type="String",
                      check=Choice(("physical", "external_torque"))),
            parameter("exchange", "end", "", "what the output D is after a step: 'end' (eq. 24 at the end of "
                      "the step) or 'mean' (its exact mean over the step, the torque impulse over h: the "
                      "momentum-conserving exchange with an attitude publishing its mean w_dot)", type="String",
                      check=Choice(("end", "mean"))),
            parameter("eta0", 0.0, "", "initial modal coordinates (kg^0.5 m)", size=nm, check=Range()),
            parameter("eta_dot0", 0.0, "", "initial modal rates (kg^0.5 m/s)", size=nm, check=Range()),
            parameter("eta_init", "given", "", "initial modal state: 'given' (eta0, eta_dot0) or 'static' (at rest "
                      "under the initial inputs' loads, eta = Lambda^-1 (Phi^T P - delta w_dot), eta_dot = 0; "
                      "eta0, eta_dot0 unused; the attitude's eta_init to match)", type="String", check=Choice(("given", "static"))),
            input_port("T_mean", "K", "per-beam mean temperature", size=nb, start=T_INITIAL),
            input_port("T_y", "K", "per-beam cos(phi) perturbation amplitude along local ey", size=nb),
            input_port("T_z", "K", "per-beam cos(phi) perturbation amplitude along local ez", size=nb),
            input_port("w", "rad/s", "hub angular rate, body axes", size=3),
            input_port("w_dot", "rad/s2", "hub angular acceleration, body axes", size=3),
            output_port("eta", "", "mass-normalised modal coordinates (kg^0.5 m)", size=nm),
            output_port("eta_dot", "", "mass-normalised modal rates (kg^0.5 m/s)", size=nm),
            output_port("D", "N.m", "flexible torque on the hub about the system mass centre (eq. 24)", size=3),
            output_port("u_nodes", "m", "truss-node displacements, node-major x,y,z, antenna frame", size=3 * nn),
            output_port("rot_nodes", "rad", "truss-node rotations, node-major x,y,z, antenna frame", size=3 * nn),
            output_port("theta_res", "rad", "hub rotation balancing the momentum of the quasi-static residual "
                        "deformation (static correction), body axes", size=3),
            output_port("x_hub", "m", "hub translation relative to the system mass centre (recoil)", size=3),
        ]

    # ------------------------------------------------------------------ model
    @property
    def model(self) -> ModalModel:
        """The :class:`ModalModel` behind this component (clamped modes; after :meth:`initialize`)."""
        return self._mm

    @property
    def modes(self) -> CoupledModes:
        """The coordinates this component integrates (recoil / static correction as set)."""
        return self._cm

    _MODEL_PARAMETERS = frozenset({"bay_width", "height", "r_outer", "r_inner", "E", "nu", "rho",
                                   "hub_mass", "hub_inertia", "boom_length", "zeta", "recoil",
                                   "static_correction", "torque_model"})

    def on_parameter(self, name: str, value) -> None:
        # a model parameter changed after initialisation: rebuild the modes, keep eta, eta'
        if self.initialized and name in self._MODEL_PARAMETERS:
            self._build_model()
            self._outputs()

    def on_initialize(self, t0: float) -> None:
        self._build_model()
        if self["eta_init"] == "static":
            eta, eta_dot = self.static_modal_state(), np.zeros(self._cm.n_modes)
        else:
            eta, eta_dot = np.array(self["eta0"], dtype=float), np.array(self["eta_dot0"], dtype=float)
        self.state = {"eta": eta, "eta_dot": eta_dot}
        self._outputs()

    def static_modal_state(self) -> np.ndarray:
        """The modal coordinates at rest under the current inputs: ``Lambda^-1 (Phi^T P - delta w_dot)``.

        Eq. (23) with ``eta'' = eta' = 0`` and the loads of the inputs: the thermal load of
        ``T_mean``, ``T_y``, ``T_z`` (eq. 19-21), the centrifugal load of ``w`` (with
        ``centrifugal``) and the inertial load ``-delta w_dot`` of the hub's angular
        acceleration; with recoil the recoil modes' ``Lambda``, ``delta`` (the same form).
        There eq. (24) gives ``D = -delta^T delta w_dot``: the thermal load is
        self-equilibrated, and at rest the elastic forces balance it inside the antenna, so
        the only torque on the hub is the reaction of the modes carried rigidly with it (zero
        when ``w_dot = 0``). The attitude must then start with the rigid spacecraft's
        ``w_dot`` (``Attitude.eta_init = 'static'``: the loop ``w_dot -> D -> w_dot`` is not
        iterated, its gain is above 1). With the static correction the nodal displacements
        are the full static solution ``K_c^-1 P`` of the thermal load.

        Returns
        -------
        ndarray (n_modes,)
            kg^0.5 m.
        """
        cm = self._cm
        f = self.modal_load() - np.asarray(cm.delta) @ np.asarray(self["w_dot"], dtype=float)
        return f / (np.asarray(cm.omega) ** 2)

    def _build_model(self) -> None:
        if self["r_inner"] >= self["r_outer"]:
            raise ParameterError(
                f"{self.instance_name}.r_inner = {self['r_inner']!r}: expected less than "
                f"r_outer = {self['r_outer']!r} (m)"
            )
        try:
            self._mm = modal_model(
                n_bays=int(self["n_bays"]), bay_width=self["bay_width"], height=self["height"],
                r_outer=self["r_outer"], r_inner=self["r_inner"], E=self["E"], nu=self["nu"],
                rho=self["rho"], n_modes=int(self["n_modes"]),
                elements_per_beam=int(self["elements_per_beam"]), hub_mass=self["hub_mass"],
                hub_inertia=tuple(self["hub_inertia"]), boom_length=self["boom_length"],
            )
            self._cm = coupled_modes(self._mm, bool(self["recoil"]), bool(self["static_correction"]))
        except ParameterError:
            raise
        except (RuntimeError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            # a singular stiffness ("Factor is exactly singular"), NaN modes...: degenerate data
            raise ParameterError(
                f"{self.instance_name}: modal analysis failed for bay_width = {self['bay_width']:g} m, "
                f"height = {self['height']:g} m, r_outer = {self['r_outer']:g} m, r_inner = {self['r_inner']:g} m, "
                f"E = {self['E']:g} Pa, rho = {self['rho']:g} kg/m3 ({type(exc).__name__}: "
                f"{' '.join(str(exc).split())[:120]}): degenerate geometry or section") from None
        self._disc: dict[float, np.ndarray] = {}
        self._poly: dict[float, np.ndarray] = {}    # step size -> discrete_modal_step_polynomial
        self._zeta = float(self["zeta"])
        self._fused: dict[tuple, np.ndarray] = {}   # (step size, flags) -> the fused step matrix
        self._tkey: bytes | None = None             # the temperature inputs of _tterms
        self._tterms: dict[str, np.ndarray] = {}
        self._tmap: np.ndarray | None = None        # _temperature_map()

    def _transition(self, h: float) -> np.ndarray:
        f = self._disc.get(h)
        if f is None:  # a step equal to a cached one but for its last digits (t(n+1) - t(n))
            f = next((v for k, v in self._disc.items() if same_step(k, h)), None)
        if f is None:
            if len(self._disc) > 16:  # variable macro steps: keep the cache bounded
                self._disc.clear()
            f = discrete_modal_step(self._cm.omega, self._zeta, h)
            self._disc[h] = f
        return f

    def modal_thermal_force(self) -> np.ndarray:
        """``Phi^T P`` for the current temperature inputs (eq. 19-21)."""
        return self._temperature_terms()["q"].copy()

    def _temperature_terms(self) -> dict[str, np.ndarray]:
        # everything linear in the temperatures alone: the modal thermal force, the static
        # correction's nodal displacements and hub offsets, as one matrix-vector product
        # (_temperature_map). The temperatures change at the thermal component's rate (every
        # 10 macro steps in the paper's run): computed when they change.
        tm, ty, tz = self["T_mean"], self["T_y"], self["T_z"]
        key = b"".join((tm.tobytes(), ty.tobytes(), tz.tobytes(),
                        np.array([self["T_ref"], self["alpha_T"]]).tobytes()))
        if key != self._tkey:
            self._tterms = self._temperature_terms_of(tm, ty, tz)
            self._tkey = key
        return self._tterms

    def _temperature_terms_of(self, tm: np.ndarray, ty: np.ndarray, tz: np.ndarray,
                              offset: bool = True) -> dict[str, np.ndarray]:
        """The terms of :meth:`_temperature_terms` for temperatures ``tm, ty, tz`` (not cached);
        ``offset=False``: of temperature *rates* (no ``T_ref``: the map is linear)."""
        if self._tmap is None:
            self._tmap = self._temperature_map()
        y = self["alpha_T"] * (self._tmap @ np.concatenate((tm - self["T_ref"] if offset else tm, ty, tz)))
        n, nn3 = self._cm.n_modes, 3 * self._cm.node_dofs.shape[0]
        i = n + 2 * nn3
        return {"q": y[:n], "u": y[n:n + nn3], "r": y[n + nn3:i], "theta": y[i:i + 3], "x_res": y[i + 3:]}

    def _temperature_map(self) -> np.ndarray:
        """Rows ``[Phi^T P, R P at the nodes (u, rot), theta_res, x_res]`` per unit ``alpha_T``.

        Columns ``[T_mean - T_ref, T_y, T_z]`` (3 n_beams): the maps of
        :class:`~components.structure.reduction.CoupledModes` (``Q_*``, eq. 19-21) and of its
        static correction (:class:`~components.structure.reduction.ResidualMaps`, nodal
        displacements node-major x, y, z; ``theta_res = -J^-1 S_r``, ``x_res = -S_t / m``
        with recoil) stacked into one matrix.
        """
        cm = self._cm
        nn = cm.node_dofs.shape[0]
        nbt = 3 * cm.Q_mean.shape[1]
        rows = [np.hstack([cm.Q_mean, cm.Q_y, cm.Q_z])]
        res = cm.residual
        if res is None:
            rows.append(np.zeros((6 * nn + 6, nbt)))
        else:
            nodes = np.hstack([res.node_mean, res.node_y, res.node_z])   # node-major ux uy uz rx ry rz
            iu = (6 * np.arange(nn)[:, None] + np.arange(3)).ravel()
            rows += [nodes[iu], nodes[iu + 3],
                     -np.asarray(cm.J_inv) @ np.hstack([res.rot_mean, res.rot_y, res.rot_z])]
            lin = np.hstack([res.lin_mean, res.lin_y, res.lin_z])
            rows.append(-lin / cm.mass if cm.recoil else np.zeros_like(lin))
        return np.ascontiguousarray(np.vstack(rows))

    def modal_load(self) -> np.ndarray:
        """All external modal loads ``Phi^T P``: thermal and (optionally) centrifugal."""
        q = self.modal_thermal_force()
        if self["centrifugal"]:
            q = q + self._cm.modal_centrifugal_force(self["w"])
        return q

    def _step_matrix(self, h: float) -> np.ndarray:
        """The fused step: one matrix from ``[eta, eta', w w^T, w', Phi^T P_thermal]`` to the outputs.

        Rows: the new ``eta``, ``eta'`` (the ZOH transition of :func:`discrete_modal_step`
        applied to the modal force of eq. 23, ``f = Phi^T P - delta w'``), then ``D``
        (eq. 24 at the new state), ``u_nodes``, ``rot_nodes`` (``Phi eta``) and ``x_hub``
        (``-P_t^T eta / m``), all linear in that vector; the terms that depend on the
        temperatures alone are added from :meth:`_temperature_terms`.
        """
        # keyed on what it depends on besides the modes (a snapshot may restore other values)
        flags = (bool(self["centrifugal"]), self["torque_model"])
        M = self._fused.get((h, flags))
        if M is None:  # a step equal to a cached one but for its last digits (t(n+1) - t(n))
            M = next((v for (k, f), v in self._fused.items() if f == flags and same_step(k, h)), None)
        if M is not None:
            return M
        F = self._transition(h)
        cm = self._cm
        n = cm.n_modes
        delta = np.asarray(cm.delta)
        Cc = np.asarray(cm.Q_centrifugal).reshape(n, 9) if self["centrifugal"] else np.zeros((n, 9))
        nx = 3 * n + 12
        eye = np.eye(n)
        L = np.hstack([np.zeros((n, 2 * n)), Cc, np.zeros((n, 3)), eye])   # Phi^T P = Cc (w w^T) + q_T
        f = L - np.hstack([np.zeros((n, 2 * n + 9)), delta, np.zeros((n, n))])  # eq. (23): - delta w'
        Z = []
        for r in (0, 1):
            Z.append(np.hstack([np.diag(F[:, r, 0]), np.diag(F[:, r, 1]), np.zeros((n, nx - 2 * n))])
                     + F[:, r, 2][:, None] * f)
        Ze, Zd = Z
        w = np.asarray(cm.omega)
        if self["torque_model"] == "physical":
            D = -delta.T @ (L - (w * w)[:, None] * Ze - (2.0 * self._zeta * w)[:, None] * Zd)
        else:  # -delta^T Phi^T P_thermal: the temperature terms only
            D = -delta.T @ np.hstack([np.zeros((n, 3 * n + 12 - n)), eye])
        Phi = np.asarray(cm.Phi)
        dofs = np.asarray(cm.node_dofs)
        U = Phi[dofs[:, :3].ravel()] @ Ze
        R = Phi[dofs[:, 3:].ravel()] @ Ze
        X = -(np.asarray(cm.P_t).T / cm.mass) @ Ze
        M = np.ascontiguousarray(np.vstack([Ze, Zd, D, U, R, X]))
        if len(self._fused) > 16:  # variable macro steps: keep the cache bounded
            self._fused.clear()
        self._fused[(h, flags)] = M
        return M

    def _polynomial(self, h: float) -> np.ndarray:
        f = self._poly.get(h)
        if f is None:
            f = next((v for k, v in self._poly.items() if same_step(k, h)), None)
        if f is None:
            if len(self._poly) > 16:
                self._poly.clear()
            f = discrete_modal_step_polynomial(self._cm.omega, self._zeta, h)
            self._poly[h] = f
        return f

    def _step_linear_inputs(self, h: float) -> None:
        # eq. (23) with inputs linear over the step (the module docstring): the ZOH terms of
        # _transition for f0, the first-order-hold terms Gamma_1, Gamma_2 for f1, f2
        cm = self._cm
        F, P = self._transition(h), self._polynomial(h)
        delta = np.asarray(cm.delta)
        w, dw = np.asarray(self["w"], dtype=float), self.input_derivative("w")
        wd, dwd = np.asarray(self["w_dot"], dtype=float), self.input_derivative("w_dot")
        dT = (self.input_derivative("T_mean"), self.input_derivative("T_y"), self.input_derivative("T_z"))
        f0 = self._temperature_terms()["q"] - delta @ wd
        f1 = self._temperature_terms_of(*dT, offset=False)["q"] - delta @ dwd
        f2 = np.zeros_like(f0)
        if self["centrifugal"]:
            C = np.asarray(cm.Q_centrifugal).reshape(cm.n_modes, 9)
            f0 = f0 + C @ np.outer(w, w).ravel()
            f1 = f1 + C @ (np.outer(w, dw) + np.outer(dw, w)).ravel()
            f2 = C @ np.outer(dw, dw).ravel()
        eta, eta_dot = self.state["eta"], self.state["eta_dot"]
        new = [F[:, r, 0] * eta + F[:, r, 1] * eta_dot + F[:, r, 2] * f0 + P[:, r, 3] * f1 + P[:, r, 4] * (2.0 * f2)
               for r in (0, 1)]
        self.state = {"eta": new[0], "eta_dot": new[1]}
        # the outputs at the end of the step, with the inputs there (u + u' h)
        ends = [self[k] + h * d for k, d in zip(("T_mean", "T_y", "T_z"), dT)]
        self._outputs(w + h * dw, self._temperature_terms_of(*ends))

    def on_step(self, t: float, h: float) -> None:
        if self["exchange"] == "mean":
            eta_dot = self.state["eta_dot"]
            linear = self.has_input_derivatives
            self._step(t, h)
            self.put("D", self._mean_torque(eta_dot, h, linear))
        else:
            self._step(t, h)

    def _mean_torque(self, eta_dot: np.ndarray, h: float, linear: bool) -> np.ndarray:
        """The exact mean of ``D`` over the step just taken, from ``eta'`` at its start.

        Eq. (23) reads ``Phi^T P - Lambda eta - 2 zeta Lambda^1/2 eta' = eta'' + delta w'``, so
        the integral of eq. (24)'s ``D`` over the step is ``-delta^T (Delta eta' + delta
        integral(w'))``: exact for the exact step, whatever the modal frequencies (no
        quadrature). ``integral(w')`` is ``w' h`` with the input held, ``(w' + w'' h / 2) h``
        with its derivative given. Under ``torque_model = 'external_torque'`` ``D`` depends
        on the temperatures alone: their mean over the step (the held value, or the
        mid-step value of a linear input).
        """
        cm = self._cm
        delta = np.asarray(cm.delta)
        if self["torque_model"] == "physical":
            wd = np.asarray(self["w_dot"], dtype=float)
            if linear:
                wd = wd + 0.5 * h * self.input_derivative("w_dot")
            return -delta.T @ ((self.state["eta_dot"] - eta_dot) / h + delta @ wd)
        if linear:
            mid = [self[k] + 0.5 * h * self.input_derivative(k) for k in ("T_mean", "T_y", "T_z")]
            return -delta.T @ self._temperature_terms_of(*mid)["q"]
        return -delta.T @ self._temperature_terms()["q"]

    def _step(self, t: float, h: float) -> None:
        if self.has_input_derivatives:
            self._step_linear_inputs(h)
            return
        # eq. (23) with the inputs held, solved exactly (ZOH), and every output, as one
        # matrix-vector product (_step_matrix); same model as discrete_modal_step applied to
        # Phi^T P - delta w' then eq. (24) and Phi eta, the sums regrouped (1e-14 relative)
        M = self._step_matrix(h)
        tt = self._temperature_terms()
        w0, w1, w2 = self["w"].tolist()
        x = np.array([*self.state["eta"].tolist(), *self.state["eta_dot"].tolist(),
                      w0 * w0, w0 * w1, w0 * w2, w1 * w0, w1 * w1, w1 * w2, w2 * w0, w2 * w1, w2 * w2,
                      *self["w_dot"].tolist(), *tt["q"].tolist()])
        y = M @ x
        n = self._cm.n_modes
        nn3 = tt["u"].shape[0]
        i = 2 * n + 3
        new_eta, new_dot = y[:n], y[n:2 * n]
        self.state = {"eta": new_eta, "eta_dot": new_dot}
        self.put("eta", new_eta.copy())
        self.put("eta_dot", new_dot.copy())
        self.put("D", y[2 * n:i])
        self.put("u_nodes", y[i:i + nn3] + tt["u"])
        self.put("rot_nodes", y[i + nn3:i + 2 * nn3] + tt["r"])
        self.put("theta_res", tt["theta"].copy())
        self.put("x_hub", y[i + 2 * nn3:] + tt["x_res"])

    def modal_energy(self) -> float:
        """Elastic plus kinetic energy of the kept modes ``(eta'^2 + w^2 eta^2) / 2`` (J)."""
        eta, eta_dot = self.state["eta"], self.state["eta_dot"]
        return float(0.5 * np.sum(eta_dot**2 + (self._cm.omega * eta) ** 2))

    def _outputs(self, w_rate: np.ndarray | None = None, tt: dict[str, np.ndarray] | None = None) -> None:
        # outputs of the current state without a step (initialisation, a parameter change);
        # on_step computes the same quantities fused. ``w_rate``, ``tt``: the hub rate and the
        # temperature terms to use instead of the inputs' (a step with linear inputs: at its end)
        cm = self._cm
        eta, eta_dot = self.state["eta"], self.state["eta_dot"]
        w = cm.omega
        if tt is None:
            tt = self._temperature_terms()
            q = self.modal_load()
        else:
            q = tt["q"] + cm.modal_centrifugal_force(w_rate) if self["centrifugal"] else tt["q"]
        if self["torque_model"] == "physical":
            # eq. (24): D = -delta^T (Phi^T P - Lambda eta - 2 zeta Lambda^1/2 eta')
            self["D"] = -cm.delta.T @ (q - w * w * eta - 2.0 * self._zeta * w * eta_dot)
        else:
            # the paper's equations read literally: the modal force on the hub as an external
            # torque, without the restoring term (unphysical: dH/dt = D, docs/attitude.md)
            self["D"] = -cm.delta.T @ tt["q"]
        self["eta"] = eta
        self["eta_dot"] = eta_dot
        d = cm.Phi @ eta
        self["u_nodes"] = d[cm.node_dofs[:, :3]].ravel() + tt["u"]
        self["rot_nodes"] = d[cm.node_dofs[:, 3:]].ravel() + tt["r"]
        self["theta_res"] = tt["theta"]
        self["x_hub"] = cm.hub_translation(eta, tt["x_res"])


def _spd9(v) -> bool:
    a = np.asarray(v, dtype=float).reshape(3, 3)
    return bool(np.all(np.isfinite(a)) and np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * np.abs(a).max())
                and np.all(np.linalg.eigvalsh(a) > 0))
