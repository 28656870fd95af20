"""Solar radiation pressure (components/srp.py) and its hook in the Orbit component.

Independent checks: the flat plate from the momentum budget of absorbed,
specularly and diffusely reflected photons (written per process, not as the
module's closed form); the cylinder against a numerical integration of the
surface-element force over its whole surface (a grid over the angle and the
length, lit elements only); symmetry (a body symmetric about a plane that
contains the sun feels no torque out of that plane); and the change of the
moment point (``tau' = tau - d x F``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.errors import ParameterError
from components.orbit import AU, Orbit, shadow_factor
from components.spacecraft import SURFACE
from components.srp import (P_SUN, SPEED_OF_LIGHT, SrpGeometry, check_optics, cylinder_force, plate_force,
                            spacecraft_geometry, srp_force_torque)

unit = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda v: 0.1 < math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2) <= 1.0).map(
    lambda v: np.array(v) / np.linalg.norm(v))
optics = st.tuples(st.floats(0, 1), st.floats(0, 1)).filter(lambda c: c[0] + c[1] <= 1.0)


def test_pressure_is_flux_over_c() -> None:
    assert P_SUN == SURFACE.S0 / SPEED_OF_LIGHT
    assert P_SUN == pytest.approx(4.503e-6, rel=1e-3)


@settings(max_examples=200, deadline=None)
@given(sun=unit, normal=unit, area=st.floats(1e-3, 10.0), c=optics)
def test_plate_force_momentum_budget(sun: np.ndarray, normal: np.ndarray, area: float,
                                     c: tuple[float, float]) -> None:
    Cs, Cd = c
    Ca = 1.0 - Cs - Cd
    cos_t = float(sun @ normal)
    F = plate_force(sun, normal, area, Cs, Cd)
    if cos_t <= 0.0:
        assert np.all(F == 0.0)
        return
    # photon momentum per process: the beam carries P A cos(theta) along -s; absorbed: all of it; specular:
    # the normal momentum reversed, 2 P A cos^2 along -n; diffuse: absorbed plus a Lambertian re-emission
    # whose recoil is 2/3 of the intercepted flux along -n
    intercepted = P_SUN * area * cos_t
    expected = (-intercepted * Ca * sun - 2.0 * intercepted * cos_t * Cs * normal
                - intercepted * Cd * (sun + (2.0 / 3.0) * normal))
    assert np.allclose(F, expected, rtol=1e-12, atol=1e-12 * intercepted)


def test_plate_at_normal_incidence() -> None:
    n = np.array([0.0, 0.0, 1.0])
    assert np.allclose(plate_force(n, n, 2.0, 0.0, 0.0), -P_SUN * 2.0 * n)          # black: P A
    assert np.allclose(plate_force(n, n, 2.0, 1.0, 0.0), -2.0 * P_SUN * 2.0 * n)    # mirror: 2 P A
    assert np.allclose(plate_force(n, n, 2.0, 0.0, 1.0), -(5.0 / 3.0) * P_SUN * 2.0 * n)  # Lambertian


def _cylinder_numeric(sun: np.ndarray, axis: np.ndarray, D: float, L: float, Cs: float, Cd: float,
                      n_phi: int = 4000, n_z: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Force and torque about the centre by a midpoint grid over the lateral surface (per element)."""
    a = axis / np.linalg.norm(axis)
    e1 = np.cross(a, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 0.5:
        e1 = np.cross(a, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    phi = (np.arange(n_phi) + 0.5) * (2.0 * math.pi / n_phi)
    z = (np.arange(n_z) + 0.5) / n_z * L - 0.5 * L
    n = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2                 # (n_phi, 3)
    dA = 0.5 * D * (2.0 * math.pi / n_phi) * (L / n_z)
    c = n @ sun
    lit = c > 0
    Ca = 1.0 - Cs - Cd
    dF = -(P_SUN * dA) * c[:, None] * (Ca * sun + 2.0 * Cs * c[:, None] * n + Cd * (sun + (2.0 / 3.0) * n))
    dF[~lit] = 0.0
    F = n_z * dF.sum(axis=0)
    tau = np.zeros(3)
    for zk in z:
        pos = 0.5 * D * n + zk * a
        tau += np.cross(pos, dF).sum(axis=0)
    return F, tau


@settings(max_examples=30, deadline=None)
@given(sun=unit, axis=unit, D=st.floats(0.005, 0.5), L=st.floats(0.1, 5.0), c=optics)
def test_cylinder_against_surface_integral(sun: np.ndarray, axis: np.ndarray, D: float, L: float,
                                           c: tuple[float, float]) -> None:
    F, tau = cylinder_force(sun, axis, D, L, *c)
    Fn, taun = _cylinder_numeric(sun, axis, D, L, *c)
    scale = P_SUN * D * L
    assert np.allclose(F, Fn, rtol=0, atol=1e-6 * scale)
    assert np.allclose(tau, taun, rtol=0, atol=1e-6 * scale * D)


def test_cylinder_end_on_and_broadside() -> None:
    a = np.array([0.0, 0.0, 1.0])
    F, tau = cylinder_force(a, a, 0.02, 2.0, 0.3, 0.3)
    assert np.all(F == 0.0) and np.allclose(tau, 0.0)                  # sun along the axis: no lateral lit area
    s = np.array([1.0, 0.0, 0.0])
    F, _ = cylinder_force(s, a, 0.02, 2.0, 0.0, 0.0)
    assert np.allclose(F, -P_SUN * 0.02 * 2.0 * s)                    # black, broadside: P D L


def _symmetric_body() -> SrpGeometry:
    """A box and four tubes, symmetric about the planes x = 0, y = 0 and z = 0."""
    normals = np.vstack([np.eye(3), -np.eye(3)])
    half = np.array([0.5, 0.7, 0.9])
    axes = np.array([[1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [-1.0, 0.0, -1.0]]) / math.sqrt(2)
    centres = np.array([[3.0, 0.0, 2.0], [3.0, 0.0, -2.0], [-3.0, 0.0, 2.0], [-3.0, 0.0, -2.0]])
    axes4 = np.vstack([axes, axes])
    centres4 = np.vstack([centres, centres + [0.0, 1.5, 0.0]])
    centres4 = np.vstack([centres4, centres4 * [1, -1, 1]])
    axes4 = np.vstack([axes4, axes4])
    return SrpGeometry(centres4, axes4, np.full(16, 0.05), np.full(16, 2.0), normals * np.tile(half, 2)[:, None],
                       normals, np.array([1.4 * 1.8, 1.0 * 1.8, 1.0 * 1.4] * 2))


@settings(max_examples=60, deadline=None)
@given(k=st.integers(0, 5), c1=optics, c2=optics)
def test_symmetric_body_sun_on_axis_no_torque(k: int, c1: tuple[float, float], c2: tuple[float, float]) -> None:
    sun = np.vstack([np.eye(3), -np.eye(3)])[k]
    F, tau = srp_force_torque(sun, _symmetric_body(), c1, c2)
    assert np.linalg.norm(F) > 0.0
    assert np.allclose(tau, 0.0, atol=1e-12 * np.linalg.norm(F))


@settings(max_examples=40, deadline=None)
@given(angle=st.floats(0.0, 2.0 * math.pi), c1=optics, c2=optics)
def test_spacecraft_mirror_symmetry(angle: float, c1: tuple[float, float], c2: tuple[float, float]) -> None:
    # the spacecraft is symmetric about its xz plane (the ring, the alternating diagonals, the hub and the
    # mass centre): with the sun in that plane the torque lies along y
    sun = np.array([math.cos(angle), 0.0, math.sin(angle)])
    F, tau = srp_force_torque(sun, spacecraft_geometry(), c1, c2)
    scale = np.linalg.norm(F) * 10.0
    assert abs(F[1]) <= 1e-12 * np.linalg.norm(F)
    assert abs(tau[0]) <= 1e-12 * scale and abs(tau[2]) <= 1e-12 * scale


@settings(max_examples=60, deadline=None)
@given(sun=unit, d=st.tuples(*[st.floats(-20.0, 20.0)] * 3).map(np.array), c1=optics, c2=optics)
def test_torque_shift_of_origin(sun: np.ndarray, d: np.ndarray, c1: tuple[float, float],
                                c2: tuple[float, float]) -> None:
    g = spacecraft_geometry()
    F, tau = srp_force_torque(sun, g, c1, c2)
    moved = SrpGeometry(g.tube_centres - d, g.tube_axes, g.tube_diameters, g.tube_lengths,
                        g.plate_centres - d, g.plate_normals, g.plate_areas)
    F2, tau2 = srp_force_torque(sun, moved, c1, c2)
    assert np.allclose(F2, F, rtol=1e-12, atol=1e-20)
    assert np.allclose(tau2, tau - np.cross(d, F), rtol=0, atol=1e-12 * np.linalg.norm(F) * (10 + np.abs(d).sum()))


def test_spacecraft_geometry_is_the_attitude_mass_centre() -> None:
    from components.structure.coupling import modal_model
    from components.structure.geometry import hoop_truss

    g = spacecraft_geometry()
    mm = modal_model()
    truss = hoop_truss()
    assert g.tube_centres.shape == (truss.n_beams, 3)
    # the hub's faces surround the hub's mass centre, the body origin, at -system_cm_body from the mass centre
    hub = g.plate_centres.mean(axis=0)
    assert np.allclose(hub, -np.asarray(mm.system_cm_body), atol=1e-12)
    # the tubes' length-weighted centre is the antenna's mass centre (uniform tubes)
    c = (g.tube_centres * g.tube_lengths[:, None]).sum(axis=0) / g.tube_lengths.sum()
    assert np.allclose(c, np.asarray(mm.antenna_cm) - np.asarray(mm.system_cm), atol=1e-9)


@pytest.mark.parametrize("bad", [(-0.1, 0.2), (0.7, 0.5), (math.nan, 0.0), (0.0, math.inf)])
def test_check_optics_hostile(bad: tuple[float, float]) -> None:
    with pytest.raises(ParameterError, match="srp = .*expected specular and diffuse"):
        check_optics(*bad)


# --------------------------------------------------------------------------- the Orbit hook
def test_orbit_srp_off_is_zero_and_env_is_gg() -> None:
    o = Orbit(q=[0.8, 0.2, 0.3, 0.4690415759823429])
    o.initialize(0.0)
    for k in range(3):
        o.step(100.0 * k, 100.0)
        assert np.all(o["T_srp"] == 0.0)
        assert np.array_equal(o["T_env"], o["T_gg"])


def test_orbit_srp_on_matches_the_pure_function_and_the_shadow() -> None:
    q = np.array([0.8, 0.2, 0.3, 0.4690415759823429])
    o = Orbit(srp=True, q=q, srp_tube_optics=[0.1, 0.3], srp_hub_optics=[0.5, 0.2])
    o.initialize(0.0)
    seen_dark = seen_lit = False
    for k in range(60):
        o.step(100.0 * k, 100.0)
        F, tau = srp_force_torque(o["sun_dir"], spacecraft_geometry(), (0.1, 0.3), (0.5, 0.2),
                                  P_SUN * o["shadow"])
        assert np.allclose(o["T_srp"], tau, rtol=1e-13, atol=0)
        assert np.allclose(o["T_env"], o["T_gg"] + o["T_srp"], rtol=1e-15, atol=0)
        seen_dark |= o["shadow"] == 0.0 and np.all(o["T_srp"] == 0.0)
        seen_lit |= o["shadow"] == 1.0 and np.linalg.norm(o["T_srp"]) > 1e-6
    assert seen_dark and seen_lit


@pytest.mark.parametrize("name,value", [("srp_tube_optics", [0.6, 0.6]), ("srp_hub_optics", [-1e-3, 0.0]),
                                        ("srp_tube_optics", [math.nan, 0.1]), ("srp_hub_optics", [1e306, 0.0]),
                                        ("srp", "yes")])
def test_orbit_srp_hostile(name: str, value: object) -> None:
    with pytest.raises(ParameterError) as e:
        Orbit(**{name: value})
    msg = str(e.value)
    assert "\n" not in msg and f"Orbit.{name}" in msg


def test_shadow_default_distance_is_au() -> None:
    r = np.array([-7e6, 1e5, 0.0])
    s = np.array([1.0, 0.0, 0.0])
    assert shadow_factor(r, s) == shadow_factor(r, s, "conical", AU)
