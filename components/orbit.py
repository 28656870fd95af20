"""Circular Earth orbit and its environment: sun, eclipse, Earth IR and albedo, gravity gradient.

Model (docs/orbit.md has the derivations and what each test checks)
-------------------------------------------------------------------
*Orbit.* A circular Keplerian orbit of radius ``a = R_E + altitude`` and mean
motion ``n = sqrt(mu / a^3)``, propagated in closed form: the argument of
latitude is ``u(t) = u0 + n (t - t0)`` and the position follows from it, so
there is no integration and no drift over any number of orbits.

Two ways to place the orbit and the sun in the inertial frame
(``orbit_spec``):

``'beta'`` (default)
    The inertial frame *is* the orbit frame: ``x`` towards the projection of
    the sun on the orbit plane (orbit noon), ``z`` along the orbit normal
    ``h = r x v``. ``r = a (cos u, sin u, 0)``, the sun
    ``s = (cos beta, 0, sin beta)``; ``u0`` is measured from orbit noon, so
    orbit midnight is ``u = pi``.
``'elements'``
    Inclination ``i``, right ascension of the ascending node ``RAAN`` and the
    argument of latitude ``u`` in an Earth-centred inertial frame:
    ``r = a (cos RAAN cos u - sin RAAN sin u cos i,
    sin RAAN cos u + cos RAAN sin u cos i, sin u sin i)``; the sun is the
    fixed inertial direction ``sun_inertial``.

*Sun* (``sun_model``). ``'fixed'`` (default): the sun direction is **fixed in
inertial space** (over one 98-minute orbit the sun moves 0.07 deg along the
ecliptic) at one astronomical unit from the Earth. ``'ephemeris'`` (needs
``orbit_spec = 'elements'``, whose inertial frame is then the mean equator and
equinox of J2000): the low-precision solar position of
:mod:`components.ephemeris` (Meeus ch. 25, 0.01 deg) at the Julian date (TT)
``epoch_jd + t / 86400``; the sun moves about 1 deg/day and its distance
``d`` (0.983-1.017 AU) enters the shadow cone and scales the albedo and SRP
fluxes by ``(AU / d)^2`` (``S0`` is the flux at 1 AU; the thermal component's
own solar flux is not scaled). The ``'beta'`` frame is defined by a fixed sun,
so ``'ephemeris'`` with it is refused.

*Solar radiation pressure* (switch ``srp``, default off): the torque
:func:`components.srp.srp_force_torque` of the pressure
``shadow (S0 / c) (AU / d)^2`` on the truss tubes and the hub's faces about the
system mass centre, body axes, with the optical coefficients
``srp_tube_optics`` and ``srp_hub_optics`` (specular, diffuse; absorbed the
rest); ``T_env = T_gg + T_srp`` is the total environmental torque.

*Shadow* (``shadow_model``). ``'conical'``: the lit fraction of the solar disc
seen from the spacecraft, one minus the overlap area of two discs of angular
radii ``theta_sun = asin(R_sun / |d_sun|)`` and ``theta_E = asin(R_E / r)``
at angular separation ``theta`` (between the sun's and the Earth's centres),
divided by the sun disc's area; this gives the umbra (0), the penumbra
(between 0 and 1) and an annular phase (when ``theta_sun > theta_E``, never in
low Earth orbit). Planar discs for small spherical caps: the sun's cap is
0.27 deg. ``'cylindrical'``: 0 inside the cylinder of radius ``R_E`` behind
the Earth, else 1. ``'none'``: always lit.

*Earth radiation* (scalar fluxes on a flat plate facing nadir, a Lambertian
spherical Earth, view factor ``(R_E / r)^2``): infrared
``q_ir = earth_ir (R_E / r)^2`` with ``earth_ir`` the outgoing long-wave flux
at the top of the atmosphere (default 237 W/m2, the global mean); albedo
``q_albedo = albedo S0 (R_E / r)^2 max(0, cos psi)`` with ``psi`` the angle
between the local vertical and the sun (a cosine model of the sunlit
hemisphere below; it ignores the partly lit Earth seen near the terminator).

*Gravity gradient* (switch ``gravity_gradient``): ``T_gg = 3 mu / r^3 (rb x J rb)``
in the body frame, ``rb = R(q)^T r / r`` the unit position (zenith) in body
axes, ``J`` the spacecraft inertia about its mass centre (default: hub plus
antenna from :func:`components.attitude.coupling_data`, the same ``J`` the
attitude integrates).

Frames and conventions: the input ``q`` is the attitude quaternion of
:mod:`components.kinematics` (scalar first, body -> inertial), so a vector
``v`` in inertial axes has body components ``R(q)^T v``; connect it from the
attitude component's ``q``. Outputs are computed at initialisation and at the
end of each step from the time reached and the ``q`` held over the step (no
direct feedthrough, like every component here).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any, Iterable

import numpy as np

from .base import Choice, Component, Port, Predicate, Range, input_port, output_port, parameter
from .ephemeris import DAY_S, J2000_JD, sun_direction
from .errors import ParameterError
from .kinematics import quat_to_dcm
from .spacecraft import SURFACE
from .srp import SPEED_OF_LIGHT, check_optics, spacecraft_geometry, srp_force_torque

__all__ = [
    "MU_EARTH",
    "R_EARTH",
    "R_SUN",
    "AU",
    "EARTH_IR",
    "EARTH_ALBEDO",
    "MIN_ALTITUDE",
    "SHADOW_MODELS",
    "Orbit",
    "disc_overlap",
    "lit_fraction",
    "shadow_factor",
    "orbit_position",
    "beta_frame_sun",
    "gravity_gradient_torque",
    "earth_fluxes",
    "default_inertia",
    "SRP_OPTICS",
]

#: Earth's gravitational parameter (m3/s2), EGM96/WGS84.
MU_EARTH = 3.986004418e14
#: Earth's equatorial radius (m), WGS84 (a spherical Earth of this radius).
R_EARTH = 6378137.0
#: Nominal solar radius (m), IAU 2015 Resolution B3.
R_SUN = 6.957e8
#: Astronomical unit (m), IAU 2012: the fixed Earth-sun distance of this model.
AU = 1.495978707e11
#: Global-mean outgoing long-wave radiation at the top of the atmosphere (W/m2).
EARTH_IR = 237.0
#: Global-mean Bond albedo of the Earth.
EARTH_ALBEDO = 0.3
#: Lowest supported altitude (m): below it atmospheric drag, which is not modelled,
#: decays a circular orbit within days.
MIN_ALTITUDE = 200e3
#: The shadow models of :func:`shadow_factor`.
SHADOW_MODELS = ("conical", "cylindrical", "none")


# --------------------------------------------------------------------------- geometry
def disc_overlap(a: float, b: float, c: float) -> float:
    """Area of the intersection of two discs of radii ``a``, ``b`` with centres ``c`` apart.

    Parameters
    ----------
    a, b : float
        Radii (>= 0, any unit of length or angle).
    c : float
        Distance between the centres (>= 0).

    Returns
    -------
    float
        ``0`` when ``c >= a + b``, ``pi min(a, b)^2`` when one disc contains the
        other (``c <= |a - b|``), else the lens: the two circular segments
        ``r^2/2 (phi - sin phi)`` cut off by the common chord (``phi`` their
        central angles), summed in a form that keeps its relative accuracy for
        a small segment of a large disc.
    """
    if c >= a + b:
        return 0.0
    if c <= abs(a - b):
        r = min(a, b)
        return math.pi * r * r
    # the common chord: distance of its line from a's centre, and half its length
    xa = 0.5 * c + 0.5 * (a - b) * (a + b) / c
    y = math.sqrt(max(0.0, (a - xa) * (a + xa)))
    # lens = the two circular segments cut off by the chord, each r^2/2 (phi - sin phi) with
    # phi the central angle; written so that a tiny segment of a large disc keeps its digits
    area = _segment(a, 2.0 * math.atan2(y, xa)) + _segment(b, 2.0 * math.atan2(y, c - xa))
    return min(max(area, 0.0), math.pi * min(a, b) ** 2)


def _segment(r: float, phi: float) -> float:
    """Area ``r^2/2 (phi - sin phi)`` of a circular segment of central angle ``phi`` (series when small)."""
    if phi < 1e-2:
        p2 = phi * phi
        return 0.5 * r * r * phi * p2 / 6.0 * (1.0 - p2 / 20.0 * (1.0 - p2 / 42.0))
    return 0.5 * r * r * (phi - math.sin(phi))


def lit_fraction(theta_sun: float, theta_earth: float, separation: float) -> float:
    """Visible fraction of the solar disc behind the Earth's disc, in [0, 1].

    Parameters
    ----------
    theta_sun, theta_earth : float
        Apparent (angular) radii of the sun and the Earth (rad, > 0).
    separation : float
        Angle between the directions to their centres (rad, in [0, pi]).
    """
    f = 1.0 - disc_overlap(theta_sun, theta_earth, separation) / (math.pi * theta_sun * theta_sun)
    return min(1.0, max(0.0, f))


def shadow_factor(r: np.ndarray, sun: np.ndarray, model: str = "conical", distance: float = AU) -> float:
    """Fraction of the solar flux reaching a spacecraft at ``r`` (inertial, m), in [0, 1].

    Parameters
    ----------
    r : array (3,)
        Spacecraft position from the Earth's centre (m).
    sun : array (3,)
        Unit direction from the Earth to the sun (the sun is at ``distance sun``).
    model : {'conical', 'cylindrical', 'none'}
        See the module docstring.
    distance : float
        Earth-sun distance (m).
    """
    if model == "none":
        return 1.0
    r = np.asarray(r, dtype=float)
    sun = np.asarray(sun, dtype=float)
    rn = math.sqrt(float(r @ r))
    if model == "cylindrical":
        along = float(r @ sun)
        if along >= 0.0:
            return 1.0
        perp = r - along * sun
        return 0.0 if float(perp @ perp) < R_EARTH * R_EARTH else 1.0
    if model != "conical":
        raise ParameterError(f"shadow model {model!r}: expected one of {', '.join(SHADOW_MODELS)}")
    d = distance * sun - r                 # spacecraft -> sun
    dn = math.sqrt(float(d @ d))
    theta_s = math.asin(R_SUN / dn)
    theta_e = math.asin(min(1.0, R_EARTH / rn))
    cos_sep = float(-(r @ d)) / (rn * dn)  # angle between spacecraft->Earth (-r) and spacecraft->sun (d)
    sep = math.acos(min(1.0, max(-1.0, cos_sep)))
    return lit_fraction(theta_s, theta_e, sep)


def orbit_position(u: float, a: float, inclination: float = 0.0, raan: float = 0.0) -> np.ndarray:
    """Position (m) on a circular orbit of radius ``a`` at argument of latitude ``u`` (rad).

    ``r = a (cos O cos u - sin O sin u cos i, sin O cos u + cos O sin u cos i, sin u sin i)``
    with ``O`` the RAAN and ``i`` the inclination (rad); ``i = O = 0`` is the
    ``'beta'`` frame, ``r = a (cos u, sin u, 0)``.
    """
    cu, su = math.cos(u), math.sin(u)
    ci, si = math.cos(inclination), math.sin(inclination)
    co, so = math.cos(raan), math.sin(raan)
    return a * np.array([co * cu - so * su * ci, so * cu + co * su * ci, su * si])


def beta_frame_sun(beta: float) -> np.ndarray:
    """Unit sun direction ``(cos beta, 0, sin beta)`` in the ``'beta'`` orbit frame (beta in rad)."""
    return np.array([math.cos(beta), 0.0, math.sin(beta)])


def gravity_gradient_torque(r_body: np.ndarray, J: np.ndarray, mu: float = MU_EARTH) -> np.ndarray:
    """Gravity-gradient torque ``3 mu / r^3 (rb x J rb)`` (N m) in body axes.

    Parameters
    ----------
    r_body : array (3,)
        Position of the spacecraft from the Earth's centre, body axes (m).
    J : array (3, 3)
        Inertia about the spacecraft's mass centre, body axes (kg m^2).
    mu : float
        Gravitational parameter (m3/s2).
    """
    r_body = np.asarray(r_body, dtype=float)
    rn = math.sqrt(float(r_body @ r_body))
    rb = r_body / rn
    return (3.0 * mu / rn ** 3) * np.cross(rb, np.asarray(J, dtype=float) @ rb)


def earth_fluxes(r: np.ndarray, sun: np.ndarray, earth_ir: float = EARTH_IR, albedo: float = EARTH_ALBEDO,
                 S0: float = SURFACE.S0) -> tuple[float, float]:
    """Earth infrared and albedo fluxes (W/m2) on a plate facing nadir at ``r`` (inertial, m).

    ``q_ir = earth_ir (R_E/r)^2``, ``q_albedo = albedo S0 (R_E/r)^2 max(0, r.sun / r)``
    (Lambertian spherical Earth, view factor ``(R_E/r)^2`` of a nadir-facing
    plate; cosine model of the albedo).
    """
    r = np.asarray(r, dtype=float)
    rn = math.sqrt(float(r @ r))
    vf = (R_EARTH / rn) ** 2
    cos_psi = float(r @ np.asarray(sun, dtype=float)) / rn
    return earth_ir * vf, albedo * S0 * vf * max(0.0, cos_psi)


@lru_cache(maxsize=1)
def _default_inertia_tuple() -> tuple[float, ...]:
    from .attitude import coupling_data  # late: the FEM is built only when the default is needed

    return tuple(float(v) for v in np.asarray(coupling_data().J, dtype=float).ravel())


def default_inertia() -> np.ndarray:
    """The spacecraft's default inertia (hub + antenna about the system mass centre), kg m^2, (3, 3).

    The ``J`` of :func:`components.attitude.coupling_data` with the defaults of
    :mod:`components.spacecraft` (computed once from the FEM).
    """
    return np.array(_default_inertia_tuple()).reshape(3, 3)


def _inertia_ok(v: Any) -> bool:
    a = np.asarray(v, dtype=float).reshape(3, 3)
    return bool(np.all(np.isfinite(a)) and np.allclose(a, a.T, rtol=1e-9, atol=1e-9 * np.abs(a).max())
                and np.linalg.eigvalsh(0.5 * (a + a.T))[0] > 0.0)


def _optics_ok(v: Any) -> bool:
    a = np.asarray(v, dtype=float)
    check_optics(float(a[0]), float(a[1]))
    return True


#: Default optical coefficients (specular, diffuse) of the tubes and the hub for SRP: the absorbed
#: fraction is the paper's solar absorptivity alpha_s = 0.6 (Table 4, the thermal model's), the
#: rest reflected diffusely (Lambertian, as a rough painted or oxidised surface; an assumption).
SRP_OPTICS = (0.0, 1.0 - SURFACE.alpha_s)


def _nonzero_finite(v: Any) -> bool:
    a = np.asarray(v, dtype=float)
    return bool(np.all(np.isfinite(a)) and np.linalg.norm(a) > 0)


# --------------------------------------------------------------------------- component
class Orbit(Component):
    """Circular orbit and environment: sun and nadir in body axes, shadow, Earth fluxes, gravity gradient.

    Ports
    -----
    parameters
        ``altitude`` (m, >= 200 km), ``orbit_spec`` ('beta' or 'elements'),
        ``beta_deg``, ``inclination_deg`` (in [0, 180]), ``raan_deg``,
        ``u0_deg`` (argument of latitude at the start time), ``sun_inertial``
        (3, 'elements' only), ``shadow_model`` ('conical', 'cylindrical',
        'none'), ``S0``, ``earth_ir``, ``albedo``, ``gravity_gradient``
        (Boolean), ``J`` (9, kg.m2, row-major), ``sun_model`` ('fixed',
        'ephemeris'), ``epoch_jd`` (TT Julian date at t = 0), ``srp``
        (Boolean), ``srp_tube_optics``, ``srp_hub_optics`` (2 each: specular,
        diffuse).
    inputs
        ``q`` (4, attitude quaternion, scalar first, body -> inertial).
    outputs
        ``sun_dir`` (3, body), ``shadow`` (lit fraction), ``nadir`` (3, unit,
        body), ``r_body`` (3, m, position in body axes), ``r_inertial`` (3, m),
        ``u`` (rad, argument of latitude in [0, 2 pi)), ``q_ir``,
        ``q_albedo`` (W/m2, on a nadir-facing plate), ``T_gg``, ``T_srp`` and
        ``T_env = T_gg + T_srp`` (3 each, N.m, body), ``earth_radius_angle`` (rad,
        ``asin(R_E / r)``, for the tubes' view factors).
    """

    model_name = "Orbit"
    #: body-frame directions turn with the attitude input q
    initial_dependencies = {o: ("q",) for o in ("sun_dir", "nadir", "r_body", "T_gg", "T_srp", "T_env")}
    model_description = ("Circular Keplerian orbit in closed form with its environment: sun direction and "
                         "nadir in body axes, conical Earth shadow (umbra and penumbra), Earth IR and "
                         "albedo fluxes, gravity-gradient torque")
    default_experiment = (0.0, 5900.0, 1.0)

    def declare_ports(self) -> Iterable[Port]:
        return [
            parameter("altitude", 685e3, "m", "altitude of the circular orbit above a spherical Earth "
                      f"(R_E = {R_EARTH:g} m)",
                      check=Predicate(lambda v: math.isfinite(v) and v >= MIN_ALTITUDE,
                                      f"an altitude >= {MIN_ALTITUDE:g} m (drag below it is not modelled)")),
            parameter("orbit_spec", "beta", "", "'beta' (orbit frame, sun at beta_deg above the orbit "
                      "plane) or 'elements' (inclination, RAAN, sun_inertial)", type="String",
                      check=Choice(("beta", "elements"))),
            parameter("beta_deg", 0.0, "deg", "'beta': angle of the sun above the orbit plane",
                      check=Range(-90.0, 90.0)),
            parameter("inclination_deg", 98.0, "deg", "'elements': inclination",
                      check=Range(0.0, 180.0)),
            parameter("raan_deg", 0.0, "deg", "'elements': right ascension of the ascending node",
                      check=Range()),
            parameter("u0_deg", 0.0, "deg", "argument of latitude at the start time ('beta': from orbit noon)",
                      check=Range()),
            parameter("sun_inertial", [1.0, 0.0, 0.0], "", "'elements': fixed sun direction, inertial "
                      "frame (normalised)", size=3,
                      check=Predicate(_nonzero_finite, "a non-zero finite direction")),
            parameter("shadow_model", "conical", "", "Earth shadow: 'conical' (umbra and penumbra), "
                      "'cylindrical' or 'none'", type="String", check=Choice(SHADOW_MODELS)),
            parameter("S0", SURFACE.S0, "W/m2", "solar flux at 1 AU (for the albedo and SRP)",
                      check=Range(0.0, None)),
            parameter("earth_ir", EARTH_IR, "W/m2", "Earth outgoing long-wave flux at the top of the atmosphere",
                      check=Range(0.0, None)),
            parameter("albedo", EARTH_ALBEDO, "1", "Earth Bond albedo", check=Range(0.0, 1.0)),
            parameter("gravity_gradient", True, "", "compute the gravity-gradient torque (else T_gg = 0)",
                      type="Boolean"),
            parameter("J", list(_default_inertia_tuple()), "kg.m2",
                      "spacecraft inertia about its mass centre, body axes, row-major (default hub + antenna, "
                      "components.attitude.coupling_data)", size=9,
                      check=Predicate(_inertia_ok, "9 finite values of a symmetric positive definite matrix")),
            parameter("sun_model", "fixed", "", "'fixed' (inertial sun) or 'ephemeris' (Meeus ch. 25 at "
                      "epoch_jd + t/86400; orbit_spec 'elements', J2000 axes)", type="String",
                      check=Choice(("fixed", "ephemeris"))),
            parameter("epoch_jd", J2000_JD, "", "'ephemeris': Julian date (TT, days) at simulation time 0 "
                      "(2451545.0 = J2000.0)", check=Range(J2000_JD - 36525.0 * 30, J2000_JD + 36525.0 * 30)),
            parameter("srp", False, "", "compute the solar radiation pressure torque (else T_srp = 0)",
                      type="Boolean"),
            parameter("srp_tube_optics", list(SRP_OPTICS), "1", "SRP: the truss tubes' specular and diffuse "
                      "reflection coefficients (absorbed: the rest)", size=2,
                      check=Predicate(_optics_ok, "two coefficients >= 0 with a sum <= 1")),
            parameter("srp_hub_optics", list(SRP_OPTICS), "1", "SRP: the hub faces' specular and diffuse "
                      "reflection coefficients (absorbed: the rest)", size=2,
                      check=Predicate(_optics_ok, "two coefficients >= 0 with a sum <= 1")),
            input_port("q", "", "attitude quaternion, scalar first, body -> inertial", size=4,
                       start=[1.0, 0.0, 0.0, 0.0]),
            output_port("sun_dir", "", "unit sun direction in body axes", size=3, start=[1.0, 0.0, 0.0]),
            output_port("shadow", "1", "lit fraction of the solar disc (0 umbra, 1 full sun)", start=1.0),
            output_port("nadir", "", "unit direction to the Earth's centre in body axes", size=3),
            output_port("r_body", "m", "position from the Earth's centre in body axes", size=3),
            output_port("r_inertial", "m", "position from the Earth's centre, inertial axes", size=3),
            output_port("u", "rad", "argument of latitude in [0, 2 pi) ('beta': from orbit noon)"),
            output_port("q_ir", "W/m2", "Earth infrared flux on a nadir-facing plate"),
            output_port("q_albedo", "W/m2", "Earth albedo flux on a nadir-facing plate"),
            output_port("T_gg", "N.m", "gravity-gradient torque, body axes", size=3),
            output_port("T_srp", "N.m", "solar radiation pressure torque about the mass centre, body axes", size=3),
            output_port("T_env", "N.m", "environmental torque T_gg + T_srp, body axes", size=3),
            output_port("earth_radius_angle", "rad", "angular radius of the Earth seen from the orbit, "
                        "asin(R_E / r)"),
        ]

    # ---------------------------------------------------------------- derived data
    def radius(self) -> float:
        """Orbit radius ``R_E + altitude`` (m)."""
        return R_EARTH + float(self["altitude"])

    def mean_motion(self) -> float:
        """``n = sqrt(mu / a^3)`` (rad/s)."""
        return math.sqrt(MU_EARTH / self.radius() ** 3)

    def period(self) -> float:
        """Orbital period ``2 pi / n`` (s)."""
        return 2.0 * math.pi / self.mean_motion()

    def sun_inertial(self) -> np.ndarray:
        """The unit sun direction in the inertial frame of ``orbit_spec``."""
        if self["orbit_spec"] == "beta":
            return beta_frame_sun(math.radians(self["beta_deg"]))
        s = np.asarray(self["sun_inertial"], dtype=float)
        return s / np.linalg.norm(s)

    def sun_at(self, t: float) -> tuple[np.ndarray, float]:
        """Unit sun direction (inertial) and Earth-sun distance (m) at time ``t`` (``sun_model``)."""
        st = self.state
        if not st["eph"]:
            return st["sun"], AU
        s, d_au = sun_direction(st["epoch"] + t / DAY_S)
        return s, d_au * AU

    def srp_torque(self, sun_body: np.ndarray, shadow: float, distance: float = AU) -> np.ndarray:
        """SRP torque (N m, body axes, about the mass centre) for the body sun direction and lit fraction."""
        if not self["srp"]:
            return np.zeros(3)
        P = shadow * float(self["S0"]) / SPEED_OF_LIGHT * (AU / distance) ** 2
        return srp_force_torque(sun_body, spacecraft_geometry(), tuple(self["srp_tube_optics"]),
                                tuple(self["srp_hub_optics"]), P)[1]

    def argument_of_latitude(self, t: float) -> float:
        """``u(t) = u0 + n (t - t0)`` reduced to [0, 2 pi) (rad)."""
        st = self.state
        u = st["u0"] + st["n"] * (t - st["t0"])
        return math.fmod(u, 2.0 * math.pi) % (2.0 * math.pi)

    def position(self, t: float) -> np.ndarray:
        """Inertial position (m) at time ``t``, closed form."""
        st = self.state
        return orbit_position(self.argument_of_latitude(t), st["a"], st["inc"], st["raan"])

    # ---------------------------------------------------------------- life cycle
    def on_initialize(self, t0: float) -> None:
        self.state = self._derive(float(t0))
        self._outputs(float(t0))

    def _derive(self, t0: float) -> dict[str, Any]:
        spec = self["orbit_spec"]
        if self["sun_model"] == "ephemeris" and spec == "beta":
            raise ParameterError(f"{self.instance_name}.sun_model = 'ephemeris': expected orbit_spec = 'elements' "
                                 "(the 'beta' frame is defined by a fixed sun)")
        return {
            "t0": t0,
            "a": self.radius(),
            "n": self.mean_motion(),
            "u0": math.radians(self["u0_deg"]),
            "inc": 0.0 if spec == "beta" else math.radians(self["inclination_deg"]),
            "raan": 0.0 if spec == "beta" else math.radians(self["raan_deg"]),
            "sun": self.sun_inertial(),
            "eph": self["sun_model"] == "ephemeris",
            "epoch": float(self["epoch_jd"]),
            "J": np.asarray(self["J"], dtype=float).reshape(3, 3),
        }

    def on_parameter(self, name: str, value: Any) -> None:
        # a parameter changed after initialisation: same start time t0, new orbit data
        if self.initialized:
            self.state = self._derive(self.state["t0"])

    def on_step(self, t: float, h: float) -> None:
        self._outputs(t + h)

    def _outputs(self, t: float) -> None:
        st = self.state
        u = self.argument_of_latitude(t)
        r = orbit_position(u, st["a"], st["inc"], st["raan"])
        q = np.asarray(self["q"], dtype=float)
        Rt = quat_to_dcm(q).T
        r_b = Rt @ r
        s, dist = self.sun_at(t)
        self["u"] = u
        self["r_inertial"] = r
        self["r_body"] = r_b
        self["nadir"] = -r_b / np.linalg.norm(r_b)
        self["sun_dir"] = sun_b = Rt @ s
        self["shadow"] = lit = shadow_factor(r, s, self["shadow_model"], dist)
        q_ir, q_alb = earth_fluxes(r, s, self["earth_ir"], self["albedo"], self["S0"] * (AU / dist) ** 2)
        self["q_ir"] = q_ir
        self["q_albedo"] = q_alb
        self["T_gg"] = T_gg = gravity_gradient_torque(r_b, st["J"]) if self["gravity_gradient"] else np.zeros(3)
        self["T_srp"] = T_srp = self.srp_torque(sun_b, lit, dist)
        self["T_env"] = T_gg + T_srp if self["srp"] else T_gg
        self["earth_radius_angle"] = math.asin(min(1.0, R_EARTH / st["a"]))
