"""Thin-walled beam heating under a solar flux shock (paper Section 3.2, eq. 17-18).

Every beam of the hoop truss is a thin-walled tube, uniformly lit along its
length after the antenna leaves the Earth's shadow, radiating to 0 K space.
With the axial term of eq. (17) gone (uniform lighting), the circumferential
heat equation per unit outer surface reads::

    C dT/dt = G d2T/dphi2 - sigma eps T^4 + alpha_s S zeta(phi) cos(phi)      (17)

with ``C = rho c h`` (J/(m2.K)), ``G = k_phi h / R^2`` (W/(m2.K)), wall ``h = R - r``,
``R`` the outer radius, ``S = S0 cos(beta)`` the flux component normal to the
beam axis, ``phi`` measured from the sun-facing direction of the cross-section
and ``zeta = 1`` on the lit half. Writing ``T = Tbar + Tm cos(phi)`` and
linearising ``T^4`` about ``Tbar`` (Thornton's reduction; the paper's
"average" and "perturbation" temperatures, eq. 18) gives, per beam::

    C dTbar/dt = alpha_s S / pi - sigma eps Tbar^4
    C dTm/dt   = alpha_s S / 2  - (G + 4 sigma eps Tbar^3) Tm

(``1/pi`` and ``1/2`` are the mean and first cosine harmonic of
``zeta(phi) cos(phi)``). The component integrates the perturbation as a 2-vector
in the beam's cross-section, ``(T_y, T_z)`` along the local ``ey`` and ``ez``
axes of :mod:`components.structure.geometry`. Its forcing is
``alpha_s S0 (s.ey, s.ez) / 2`` for a unit sun vector ``s``; the length of
``(s.ey, s.ez)`` is ``|cos(beta)|``. The field is linear in that forcing, so
rotating the sun about a beam's axis rotates ``(T_y, T_z)`` by the same angle.

Lighting modes
--------------
``paper``
    The paper's four beam classes with ``beta`` from ``beta0``: horizontal
    ``beta0``, vertical ``90 - beta0``, rising diagonal ``135 - beta0``, falling
    diagonal ``beta0 - 45`` (flux ``S0 |cos(beta)|``). These are the angles
    from a sun lying in a bay's face plane, at ``beta0`` from the ring axis
    ``z`` towards the chord direction (node k to node k+1):
    ``s = cos(beta0) z + sin(beta0) c`` (:func:`sun_for_bay_face`), for square
    bays (``height == bay_width``). The direction of each beam's perturbation
    is the projection of that bay's face sun on the beam's cross-section
    (beam ``k``, ``N+k``, ``2N+k`` and ``3N+k`` belong to bay ``k``, 0-based),
    so every bay sees its own face sun: a horizontal beam's perturbation lies
    along ``ez`` (``T_y = 0``), a vertical's along the chord of its bay.
``geometric``
    Each beam's incidence and perturbation direction from the ``sun_dir``
    input (antenna frame, normalised internally), so attitude changes what the
    truss sees. No shadowing of one beam by another.

The flux switches on at ``t_eclipse_exit``; before it the beams radiate in the
dark and cool. With ``penumbra_s > 0`` the flux ramps linearly from 0 to
``S0`` over that time.

Integration
-----------
The three equations per beam are integrated together, vectorised over the
beams, with the classical Runge-Kutta scheme on sub-steps of at most
``min(max_substep, 0.1 tau_min)`` (``tau_min = C / (G + 4 sigma eps Tmax^3)``,
the fastest time constant at the current temperatures, about 21 s with
Table 4 data); sub-steps shorter than ``1e-3 tau_min`` use Heun's 2-stage
scheme instead (global error below ``(dt/tau)^2 / 6 < 2e-7``). The macro step
is split at the eclipse exit and penumbra end, where the forcing has kinks. A
macro step of 1 ms is one Heun sub-step, 1 s one RK4 sub-step, 10 s ten. The
results do not depend on the macro step beyond 1e-6 relative (measured in
``docs/thermal.md``: 0.01 s against 10 s agree to 2e-11 in the mean and 6e-9 of
the perturbation amplitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from .base import Choice, Component, Port, Predicate, Range, input_port, output_port, parameter, substep_count
from .coatings import COATING_CHOICES, coating_optics
from .errors import ParameterError, StepError
from .orbit import EARTH_ALBEDO
from .spacecraft import STEEL, SURFACE, T_INITIAL, TRUSS, TUBE
from .structure.geometry import BEAM_CLASSES, MAX_BAYS, HoopTruss, hoop_truss

__all__ = [
    "SIGMA",
    "TubeThermal",
    "Thermal",
    "paper_class_betas",
    "paper_lighting",
    "geometric_lighting",
    "sun_for_bay_face",
    "bay_beams",
    "lighting_forcing",
    "flux_factor",
    "tube_rhs",
    "flux_factor_scalar",
]

#: Stefan-Boltzmann constant (W/(m2.K4)), CODATA 2018.
SIGMA = 5.670374419e-8

# RK4 sub-step limit as a fraction of the fastest time constant
_DT_TAU = 0.1
# below this fraction a sub-step uses Heun's 2nd-order scheme (global error < (dt/tau)^2 / 6 < 2e-7)
_DT_TAU_HEUN = 1e-3
#: the advice of the sub-step limit: the fastest thermal time constant sets the sub-step
_SUBSTEP_HINT = ("the fastest thermal time constant C / (G + 4 sigma eps T^3) is too short: check k_phi, c, rho, "
                 "r_outer, r_inner, bay_width, height and max_substep")


# --------------------------------------------------------------------------- material
@dataclass(frozen=True)
class TubeThermal:
    """Thermal data of a thin-walled tube (Table 4 defaults) and its analytic results.

    Parameters
    ----------
    alpha_s, eps : float
        Solar absorptivity and infrared emissivity of the outer surface.
    S0 : float
        Solar flux (W/m2).
    k_phi : float
        Circumferential thermal conductivity (W/(m.K)).
    c, rho : float
        Specific heat (J/(kg.K)) and density (kg/m3).
    r_outer, r_inner : float
        Tube radii (m); the wall is ``h = r_outer - r_inner`` and ``R = r_outer``
        is the radius of eq. (17), as in the paper's Table 4.
    """

    alpha_s: float = SURFACE.alpha_s
    eps: float = SURFACE.eps
    S0: float = SURFACE.S0
    k_phi: float = SURFACE.k_phi
    c: float = SURFACE.c
    rho: float = STEEL.rho
    r_outer: float = TUBE.r_outer
    r_inner: float = TUBE.r_inner

    @property
    def h(self) -> float:
        """Wall thickness (m)."""
        return self.r_outer - self.r_inner

    @property
    def C(self) -> float:
        """Heat capacity per unit outer area ``rho c h`` (J/(m2.K))."""
        return self.rho * self.c * self.h

    @property
    def G(self) -> float:
        """Circumferential conductance of the first harmonic ``k_phi h / R^2`` (W/(m2.K))."""
        return self.k_phi * self.h / self.r_outer ** 2

    def steady_mean(self, beta_deg: Any) -> np.ndarray:
        """Steady mean temperature ``(alpha_s S0 |cos beta| / (pi sigma eps))^(1/4)`` (K)."""
        cb = np.abs(np.cos(np.radians(beta_deg)))
        return (self.alpha_s * self.S0 * cb / (math.pi * SIGMA * self.eps)) ** 0.25

    def steady_pert(self, beta_deg: Any) -> np.ndarray:
        """Steady perturbation amplitude ``alpha_s S / 2 / (G + 4 sigma eps Tbar^3)`` (K), eq. (18)."""
        cb = np.abs(np.cos(np.radians(beta_deg)))
        tb = self.steady_mean(beta_deg)
        return 0.5 * self.alpha_s * self.S0 * cb / (self.G + 4.0 * SIGMA * self.eps * tb ** 3)

    def tau_mean(self, beta_deg: Any) -> np.ndarray:
        """Time constant of the mean, linearised at its steady state, ``C / (4 sigma eps Tbar^3)`` (s)."""
        tb = self.steady_mean(beta_deg)
        return self.C / (4.0 * SIGMA * self.eps * tb ** 3)

    def tau_pert(self, beta_deg: Any) -> np.ndarray:
        """Time constant of the perturbation at the steady mean, ``C / (G + 4 sigma eps Tbar^3)`` (s)."""
        tb = self.steady_mean(beta_deg)
        return self.C / (self.G + 4.0 * SIGMA * self.eps * tb ** 3)


# --------------------------------------------------------------------------- lighting
def paper_class_betas(beta0_deg: float = 60.0) -> dict[str, float]:
    """The paper's solar radiation angle of each beam class (Section 3.2).

    Parameters
    ----------
    beta0_deg : float
        Angle of the horizontal beams (deg); the paper: 60.

    Returns
    -------
    dict
        ``{class name: beta (deg)}`` in the order of
        :data:`~components.structure.geometry.BEAM_CLASSES`: horizontal
        ``beta0``, vertical ``90 - beta0``, diagonal_rising ``135 - beta0``,
        diagonal_falling ``beta0 - 45``.
    """
    b = float(beta0_deg)
    return dict(zip(BEAM_CLASSES, (b, 90.0 - b, 135.0 - b, b - 45.0)))


def bay_beams(truss: HoopTruss, bay: int) -> np.ndarray:
    """Indices of the four beams of ``bay`` (0-based): top chord, bottom chord, vertical, diagonal.

    The vertical is the one at the bay's first node ``bay`` (paper node ``bay + 1``).
    """
    n = truss.n_bays
    if not (0 <= int(bay) < n):
        raise ParameterError(f"bay = {bay!r}: expected an integer in [0, {n - 1}]")
    k = int(bay)
    return np.array([k, n + k, 2 * n + k, 3 * n + k])


def _beam_bay(truss: HoopTruss) -> np.ndarray:
    n = truss.n_bays
    return np.tile(np.arange(n), 4)


def sun_for_bay_face(truss: HoopTruss, bay: int, beta0_deg: float) -> np.ndarray:
    """Sun direction (antenna frame, unit) lying in ``bay``'s face plane at ``beta0`` from ``z``.

    ``s = cos(beta0) z + sin(beta0) c`` with ``c`` the unit chord from top
    node ``bay`` to top node ``bay + 1`` (0-based). With square bays this gives
    the paper's four class angles on that bay's beams (see
    :func:`paper_class_betas`), so geometric mode with this sun reproduces
    paper mode on that bay.
    """
    n = truss.n_bays
    if not (0 <= int(bay) < n):
        raise ParameterError(f"bay = {bay!r}: expected an integer in [0, {n - 1}]")
    k = int(bay)
    c = truss.nodes[(k + 1) % n] - truss.nodes[k]
    c = c / np.linalg.norm(c)
    b = math.radians(float(beta0_deg))
    return math.cos(b) * np.array([0.0, 0.0, 1.0]) + math.sin(b) * c


def geometric_lighting(truss: HoopTruss, sun: Any) -> np.ndarray:
    """Projection of the unit sun vector on every beam's cross-section axes.

    Parameters
    ----------
    truss : HoopTruss
    sun : array (3,)
        Sun direction in the antenna frame (any non-zero length).

    Returns
    -------
    ndarray (n_beams, 2)
        ``(s.ey, s.ez)`` per beam; its length is ``|cos(beta)|``.
    """
    s = np.asarray(sun, dtype=float)
    nrm = np.linalg.norm(s)
    if s.shape != (3,) or not np.isfinite(nrm) or nrm == 0.0:
        raise ParameterError(f"sun = {sun!r}: expected a finite non-zero 3-vector")
    s = s / nrm
    return truss.frames[:, 1:, :] @ s


def paper_lighting(truss: HoopTruss, beta0_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Paper-mode lighting of every beam: class angle and cross-section forcing direction.

    Parameters
    ----------
    truss : HoopTruss
    beta0_deg : float
        Angle of the horizontal beams (deg).

    Returns
    -------
    beta_deg : ndarray (n_beams,)
        The class angle of each beam (:func:`paper_class_betas`).
    g : ndarray (n_beams, 2)
        ``|cos(beta)|`` times the unit direction, in ``(ey, ez)``, of the
        projection of the beam's bay-face sun (:func:`sun_for_bay_face`) on
        its cross-section; zero where that projection vanishes.
    """
    betas = np.array(list(paper_class_betas(beta0_deg).values()))
    beta = betas[truss.beam_class]
    bays = _beam_bay(truss)
    suns = np.array([sun_for_bay_face(truss, k, beta0_deg) for k in range(truss.n_bays)])
    p = np.einsum("bij,bj->bi", truss.frames[:, 1:, :], suns[bays])
    nrm = np.linalg.norm(p, axis=1)
    unit = np.divide(p, nrm[:, None], out=np.zeros_like(p), where=nrm[:, None] > 1e-12)
    return beta, unit * np.abs(np.cos(np.radians(beta)))[:, None]


def flux_factor(t: Any, t_eclipse_exit: float = 0.0, penumbra_s: float = 0.0) -> np.ndarray:
    """Fraction of the solar flux at time ``t``: 0 in eclipse, a linear penumbra ramp, then 1."""
    t = np.asarray(t, dtype=float)
    if penumbra_s > 0.0:
        return np.clip((t - t_eclipse_exit) / penumbra_s, 0.0, 1.0)
    return np.where(t >= t_eclipse_exit, 1.0, 0.0)


def _pieces(a: float, b: float, t_exit: float, pen: float) -> list[tuple[float, float, float, float]]:
    """Split [a, b] at the forcing kinks; each piece as (start, end, f(start), df/dt)."""
    eps = 1e-12 * max(1.0, abs(a), abs(b))
    cuts = [a]
    for tc in (t_exit, t_exit + pen) if pen > 0.0 else (t_exit,):
        if a + eps < tc < b - eps:
            cuts.append(tc)
    cuts.append(b)
    out = []
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        mid = 0.5 * (lo + hi)
        if mid < t_exit:
            out.append((lo, hi, 0.0, 0.0))
        elif pen > 0.0 and mid < t_exit + pen:
            out.append((lo, hi, (lo - t_exit) / pen, 1.0 / pen))
        else:
            out.append((lo, hi, 1.0, 0.0))
    return out


# --------------------------------------------------------------------------- component
def _n_bays_ok(v: Any) -> bool:
    try:
        return int(v) == v and 3 <= int(v) <= MAX_BAYS
    except (TypeError, ValueError, OverflowError):
        return False


class Thermal(Component):
    """Mean and first-harmonic temperatures of every beam of a hoop truss (eq. 17-18).

    Ports
    -----
    Structural parameter ``n_bays`` (``n_beams = 4 n_bays``, beams and local
    frames from :func:`~components.structure.geometry.hoop_truss`). Parameters
    ``bay_width``, ``height`` (m), ``mode`` (``'paper'`` or ``'geometric'``),
    ``beta0_deg``, Table 4 data ``S0``, ``alpha_s``, ``eps``, ``k_phi``, ``c``,
    ``rho``, ``r_outer``, ``r_inner``, the initial temperature ``T0`` (K),
    ``t_eclipse_exit`` and ``penumbra_s`` (s), and ``max_substep`` (s, the
    largest internal Runge-Kutta step); ``coating`` (named optical properties,
    :mod:`components.coatings`); in the orbit environment ``earth_model``
    (``'diffuse'`` or ``'collimated'``) and ``albedo`` (:mod:`components.thermal_env`).
    Input ``sun_dir`` (3, antenna frame, geometric mode only) and the orbit's
    ``shadow``, ``nadir_dir``, ``q_ir``, ``q_albedo``, ``earth_radius_angle``; it takes
    their first time derivatives (input ramps over a step). Outputs per beam
    ``T_mean``, ``T_y``, ``T_z`` (K) and ``S_normal`` (W/m2, incident flux normal to
    the axis, eclipse factor included).

    Notes
    -----
    ``T0 = 330 K`` by default: the paper gives no value; Figure 8 needs the
    beta = 75 deg class (steady 308.5 K) to cool and the others (363.7 K and
    above) to warm, so T0 must lie in (308.5, 363.7) K; 330 K is in that
    interval and is the structure component's stress-free temperature
    ``T_ref``, so the thermal loads start at zero.
    """

    model_name = "Thermal"
    #: geometric lighting: S_normal from the sun direction and the eclipse factor at t0
    initial_dependencies = {"S_normal": ("sun_dir", "shadow")}
    model_description = (
        "Thin-walled hoop-truss beams under a solar flux shock: mean and first circumferential "
        "harmonic temperature per beam (Liu et al. 2022, eq. 17-18)"
    )
    default_experiment = (0.0, 600.0, 1.0)
    structural_defaults = {"n_bays": TRUSS.n_bays}
    # geometric mode in the orbit environment integrates its inputs as ramps (thermal_env)
    interpolates_inputs = True

    def declare_ports(self) -> Iterable[Port]:
        n_bays = int(self.structural["n_bays"]) if _n_bays_ok(self.structural["n_bays"]) else 16
        nb = 4 * n_bays
        pos = Range(0.0, None, lo_open=True)
        frac = Range(0.0, 1.0, lo_open=True)
        sun0 = sun_for_bay_face(hoop_truss(n_bays, TRUSS.bay_width, TRUSS.height), 0, 60.0)
        return [
            parameter("n_bays", TRUSS.n_bays, "", "number of bays of the hoop truss (n_beams = 4 n_bays)",
                      type="Integer", structural=True,
                      check=Predicate(_n_bays_ok, f"an integer >= 3 and <= {MAX_BAYS}")),
            parameter("mode", "paper", "", "lighting: 'paper' (four beam classes from beta0) or "
                      "'geometric' (every beam from the sun_dir input)", type="String",
                      check=Choice(("paper", "geometric"))),
            parameter("bay_width", TRUSS.bay_width, "m", "chord length between neighbouring ring nodes", check=pos),
            parameter("height", TRUSS.height, "m", "ring separation", check=pos),
            parameter("beta0_deg", 60.0, "deg", "paper mode: solar radiation angle of the horizontal beams",
                      check=Range(-90.0, 90.0)),
            parameter("S0", SURFACE.S0, "W/m2", "solar flux", check=Range(0.0, None)),
            parameter("coating", "table4", "", "optical properties: 'table4' (the paper's), a named coating "
                      f"({', '.join(COATING_CHOICES[1:-1])}) or 'custom' (alpha_s, eps as given)", type="String",
                      check=Choice(COATING_CHOICES)),
            parameter("alpha_s", SURFACE.alpha_s, "1", "coating = 'custom': solar absorptivity of the tube "
                      "surface", check=frac),
            parameter("eps", SURFACE.eps, "1", "coating = 'custom': infrared emissivity of the tube surface",
                      check=frac),
            parameter("earth_model", "diffuse", "", "geometric mode: Earth IR and albedo from the view factors "
                      "of each tube to a spherical Earth ('diffuse') or collimated from nadir ('collimated')",
                      type="String", check=Choice(("diffuse", "collimated"))),
            parameter("albedo", EARTH_ALBEDO, "1", "earth_model = 'diffuse': Earth Bond albedo (the orbit's)",
                      check=Range(0.0, 1.0)),
            parameter("k_phi", SURFACE.k_phi, "W/(m.K)", "circumferential thermal conductivity",
                      check=Range(0.0, None)),
            parameter("c", SURFACE.c, "J/(kg.K)", "specific heat", check=pos),
            parameter("rho", STEEL.rho, "kg/m3", "density", check=pos),
            parameter("r_outer", TUBE.r_outer, "m", "outer tube radius R", check=pos),
            parameter("r_inner", TUBE.r_inner, "m", "inner tube radius r (wall h = R - r > 0)",
                      check=Range(0.0, None)),
            parameter("T0", T_INITIAL, "K", "initial (uniform) temperature of every beam", check=pos),
            parameter("t_eclipse_exit", 0.0, "s", "time the solar flux switches on", check=Range()),
            parameter("penumbra_s", 0.0, "s", "duration of the linear flux ramp after eclipse exit",
                      check=Range(0.0, None)),
            parameter("max_substep", 1.0, "s", "largest internal Runge-Kutta step", check=pos),
            parameter("T_init", "uniform", "", "initial state: 'uniform' (T0, no perturbation) or 'given' "
                      "(T_mean0, T_y0, T_z0, e.g. the orbit-periodic state of components.thermal_env)",
                      type="String", check=Choice(("uniform", "given"))),
            parameter("T_mean0", T_INITIAL, "K", "T_init = 'given': initial mean temperature per beam",
                      size=nb, check=pos),
            parameter("T_y0", 0.0, "K", "T_init = 'given': initial T_y per beam", size=nb, check=Range()),
            parameter("T_z0", 0.0, "K", "T_init = 'given': initial T_z per beam", size=nb, check=Range()),
            input_port("sun_dir", "1", "sun direction in the antenna frame (geometric mode; "
                       "any non-zero length)", start=sun0, size=3),
            input_port("shadow", "1", "geometric mode: lit fraction of the sun (Orbit.shadow), scales the "
                       "direct solar flux", start=1.0),
            input_port("nadir_dir", "1", "geometric mode: direction to the Earth's centre, antenna frame "
                       "(Orbit.nadir)", start=[0.0, 0.0, -1.0], size=3),
            input_port("q_ir", "W/m2", "geometric mode: Earth IR flux on a nadir-facing plate (Orbit.q_ir)",
                       start=0.0),
            input_port("q_albedo", "W/m2", "geometric mode: Earth albedo flux on a nadir-facing plate "
                       "(Orbit.q_albedo)", start=0.0),
            input_port("earth_radius_angle", "rad", "earth_model = 'diffuse': the Earth's angular radius "
                       "asin(R_E / r) (Orbit.earth_radius_angle)", start=0.0),
            output_port("T_mean", "K", "mean temperature of each beam", start=T_INITIAL, size=nb),
            output_port("T_y", "K", "cos(phi) perturbation amplitude along the beam's local ey",
                        start=0.0, size=nb),
            output_port("T_z", "K", "cos(phi) perturbation amplitude along the beam's local ez",
                        start=0.0, size=nb),
            output_port("S_normal", "W/m2", "solar flux normal to each beam's axis, S0 |cos beta| "
                        "times the eclipse/penumbra factor", start=0.0, size=nb),
        ]

    # ---------------------------------------------------------------- set-up
    def tube(self) -> TubeThermal:
        """The current material and section data as a :class:`TubeThermal`."""
        alpha_s, eps = coating_optics(self["coating"], self["alpha_s"], self["eps"], self.instance_name)
        return TubeThermal(alpha_s, eps, self["S0"], self["k_phi"], self["c"],
                           self["rho"], self["r_outer"], self["r_inner"])

    def truss(self) -> HoopTruss:
        """The hoop truss this component's beams belong to."""
        return hoop_truss(int(self.structural["n_bays"]), self["bay_width"], self["height"])

    def _derive(self) -> dict[str, Any]:
        name = self.instance_name
        h = self["r_outer"] - self["r_inner"]
        if not h > 0.0:
            raise ParameterError(
                f"{name}.r_inner = {self['r_inner']!r}, r_outer = {self['r_outer']!r}: expected "
                f"r_inner < r_outer (wall thickness r_outer - r_inner > 0)"
            )
        tube = self.tube()
        truss = self.truss()
        d: dict[str, Any] = {
            "inv_C": 1.0 / tube.C,
            "b": SIGMA * tube.eps / tube.C,          # sigma eps / C
            "kc": tube.G / tube.C,                   # conduction rate of the first harmonic (1/s)
            "aS": tube.alpha_s * tube.S0 / tube.C,   # alpha_s S0 / C (K/s)
            "frames": truss.frames[:, 1:, :].copy(),  # rows ey, ez per beam
            "paper": self["mode"] == "paper",
        }
        if d["paper"]:
            _, g = paper_lighting(truss, self["beta0_deg"])
            d["g"] = g
            d["A"], d["gabs"] = lighting_forcing(g, d["aS"])
        return d

    def on_initialize(self, t0: float) -> None:
        d = self._derive()
        nb = 4 * int(self.structural["n_bays"])
        x = np.zeros((3, nb))
        x[0] = self["T0"]
        if self["T_init"] == "given":
            x = np.array([self["T_mean0"], self["T_y0"], self["T_z0"]], dtype=float)
        d["x"] = x
        self.state = d
        self._write_outputs(t0, d["gabs"] if d["paper"] else None)

    def on_parameter(self, name: str, value: Any) -> None:
        # a tunable parameter changed after initialisation: refresh derived data, keep temperatures
        if self.initialized and name not in ("T0",):
            x = self.state["x"]
            self.state = self._derive()
            self.state["x"] = x

    def _lighting(self) -> np.ndarray:
        """(n_beams, 2) projection of the unit sun on (ey, ez) for the current step."""
        st = self.state
        if st["paper"]:
            return st["g"]
        s = self["sun_dir"]
        nrm = math.sqrt(float(s @ s))
        if not (nrm > 0.0 and math.isfinite(nrm)):
            raise StepError(
                f"{self.instance_name}.sun_dir = {np.array2string(s)}: expected a finite non-zero "
                f"vector (sun direction in the antenna frame) at t = {self.t:g} s"
            )
        return st["frames"] @ (s / nrm)

    # ---------------------------------------------------------------- stepping
    def on_step(self, t: float, h: float) -> None:
        st = self.state
        st.pop("shadow_end", None)
        if st["paper"]:
            g, A, gabs = st["g"], st["A"], st["gabs"]
        else:
            g = self._lighting()
            A, gabs = lighting_forcing(g, st["aS"])
            if self._environment():
                from .thermal_env import step_environment  # the orbit environment (module docstring there)

                step_environment(self, t, h, A, _Scheme)
                self._write_outputs(t + h, gabs)
                return
        b, kc = st["b"], st["kc"]
        x = st["x"]
        tmax = float(x[0].max())
        lam = kc + 4.0 * b * tmax * tmax * tmax    # fastest rate (1/s) at the current temperatures
        dt_max = min(self["max_substep"], _DT_TAU / lam) if lam > 0.0 else self["max_substep"]
        for lo, hi, f0, df in _pieces(t, t + h, self["t_eclipse_exit"], self["penumbra_s"]):
            span = hi - lo
            n = substep_count(span, dt_max, self.instance_name, _SUBSTEP_HINT)
            dt = span / n
            if lam * dt <= _DT_TAU_HEUN:
                for i in range(n):
                    fa = f0 + df * (i * dt)
                    x = _heun(x, dt, fa, fa + df * dt, A, b, kc)
            else:
                for i in range(n):
                    fa = f0 + df * (i * dt)
                    x = _rk4(x, dt, fa, fa + 0.5 * df * dt, fa + df * dt, A, b, kc)
            if not (math.isfinite(float(x.sum())) and float(x[0].min()) > 0.0):
                raise StepError(
                    f"{self.instance_name}: non-finite or non-positive temperature at t = {hi:g} s "
                    f"(macro step {h:g} s); check the parameters"
                )
        st["x"] = x
        self._write_outputs(t + h, gabs)

    # ---------------------------------------------------------------- orbit environment
    def _environment(self) -> bool:
        """Geometric mode with an eclipse, Earth loads or input ramps (else the paper's equations, untouched)."""
        return (not self.state["paper"]) and (self["shadow"] != 1.0 or self["q_ir"] != 0.0
                                              or self["q_albedo"] != 0.0 or self.has_input_derivatives)

    def _write_outputs(self, t: float, gabs: np.ndarray | None) -> None:
        x = self.state["x"]
        self["T_mean"] = x[0]
        self["T_y"] = x[1]
        self["T_z"] = x[2]
        if gabs is None:  # geometric mode before the first step: the input may still be unset
            try:
                gabs = lighting_forcing(self._lighting(), 1.0)[1]
            except StepError:
                gabs = np.zeros(x.shape[1])
        f = flux_factor_scalar(t, self["t_eclipse_exit"], self["penumbra_s"])
        if not self.state["paper"]:
            f *= float(self.state.get("shadow_end", self["shadow"]))  # the orbit's eclipse (thermal_env)
        self.put("S_normal", (self["S0"] * f) * gabs)  # a fresh float array


def lighting_forcing(g: np.ndarray, aS: float) -> tuple[np.ndarray, np.ndarray]:
    """Forcing rows (mean, T_y, T_z) per unit flux factor (K/s), eq. (18), and ``|cos beta|``."""
    gabs = np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2)
    A = np.empty((3, g.shape[0]))
    A[0] = (aS / math.pi) * gabs     # mean of zeta cos(phi): 1/pi
    A[1] = (0.5 * aS) * g[:, 0]      # first cosine harmonic: 1/2
    A[2] = (0.5 * aS) * g[:, 1]
    return A, gabs


def flux_factor_scalar(t: float, t_exit: float, pen: float) -> float:
    """Eclipse-exit factor of the solar flux at ``t``: 0 before ``t_exit``, a linear ramp over ``pen`` s, then 1."""
    if pen > 0.0:
        return min(1.0, max(0.0, (t - t_exit) / pen))
    return 1.0 if t >= t_exit else 0.0


def tube_rhs(x: np.ndarray, f: float, A: np.ndarray, b: float, kc: float) -> np.ndarray:
    """Right-hand side of the reduced eq. (18) for all beams; ``x`` rows Tbar, T_y, T_z."""
    d = np.multiply(f, A)
    _rhs_into(d, x, b, kc, np.empty(x.shape[1]))
    return d


# The steps below are fused: the same floating-point operations as tube_rhs / Heun / RK4
# written with temporaries, in the same order, but into preallocated buffers (in-place
# ufuncs), so bit for bit what the plain expressions give, with half the allocations.
def _rhs_into(d: np.ndarray, x: np.ndarray, b: float, kc: float, t3: np.ndarray) -> None:
    # d holds f A on entry: d[0] -= b Tbar^3 Tbar; d[1:] -= (kc + 4 b Tbar^3) x[1:]
    tb = x[0]
    np.multiply(tb, tb, out=t3)
    t3 *= tb                                   # Tbar^3
    g = np.multiply(b, t3)
    g *= tb
    d[0] -= g
    np.multiply(4.0 * b, t3, out=g)
    g += kc
    d[1:] -= g * x[1:]


def _heun(x: np.ndarray, dt: float, f0: float, f1: float, A: np.ndarray, b: float,
          kc: float) -> np.ndarray:
    t3 = np.empty(x.shape[1])
    k1 = np.multiply(f0, A)
    _rhs_into(k1, x, b, kc, t3)
    y = np.multiply(dt, k1)
    y += x                                     # x + dt k1
    k2 = np.multiply(f1, A)
    _rhs_into(k2, y, b, kc, t3)
    k2 += k1                                   # k1 + k2 (addition commutes exactly)
    k2 *= 0.5 * dt
    k2 += x
    return k2


def _rk4(x: np.ndarray, dt: float, f0: float, fm: float, f1: float, A: np.ndarray, b: float,
         kc: float) -> np.ndarray:
    t3 = np.empty(x.shape[1])
    hd = 0.5 * dt
    k1 = np.multiply(f0, A)
    _rhs_into(k1, x, b, kc, t3)
    y = np.multiply(hd, k1)
    y += x
    k2 = np.multiply(fm, A)
    _rhs_into(k2, y, b, kc, t3)
    np.multiply(hd, k2, out=y)
    y += x
    k3 = np.multiply(fm, A)
    _rhs_into(k3, y, b, kc, t3)
    np.multiply(dt, k3, out=y)
    y += x
    k4 = np.multiply(f1, A)
    _rhs_into(k4, y, b, kc, t3)
    k2 += k3
    k2 *= 2.0
    k2 += k1                                   # k1 + 2 (k2 + k3)
    k2 += k4
    k2 *= dt / 6.0
    k2 += x
    return k2


class _Scheme:
    """What :func:`components.thermal_env.step_environment` takes from this module (it does not import it)."""

    dt_tau = _DT_TAU
    dt_tau_heun = _DT_TAU_HEUN
    hint = _SUBSTEP_HINT
    pieces = staticmethod(_pieces)
    rhs = staticmethod(tube_rhs)
    lighting = staticmethod(lighting_forcing)
