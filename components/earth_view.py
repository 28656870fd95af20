"""Diffuse Earth infrared and albedo on thin-walled tubes: view factors to a spherical Earth.

The thermal model of eq. (18) takes, per beam, the mean of the absorbed flux
around the tube's circumference and its first harmonics along the beam's local
``ey``, ``ez`` (:mod:`components.thermal`). This module gives both for the
Earth's radiation, seen from the orbit as a Lambertian sphere of angular radius
``rho = asin(R_E / r)`` around the nadir direction ``n``.

**Infrared** (uniform exitance ``M``, the outgoing long-wave flux at the top of
the atmosphere, so ``q_ir = M sin(rho)^2`` on a nadir-facing plate). A surface
element whose outward normal makes the angle ``gamma`` with nadir receives
``M F(gamma)``, with the differential-plane-element-to-sphere view factor
(J. R. Howell, *A Catalog of Radiation Heat Transfer Configuration Factors*,
section B, "differential planar element to sphere", the element's plane
intersecting the sphere or not; the same factor in D. G. Gilmore (ed.),
*Spacecraft Thermal Control Handbook* vol. 1, 2nd ed., ch. 2, the planet
view factor of a tilted plate), written with
``c = cos(gamma)``, ``s = sin(gamma)``::

    c >= sin(rho)       (the whole disc in front):   F = sin(rho)^2 c
    c <= -sin(rho)      (the disc behind the plane): F = 0
    otherwise (partial):  F = 1/2 - asin(cos(rho) / s) / pi
                              + (sin(rho)^2 c acos(-c cot(rho) / s) - cos(rho) sqrt(sin(rho)^2 - c^2)) / pi

:func:`plate_sphere_view_factor`. On a tube's element at angle ``phi``
around the circumference, ``cos(gamma) = |g| cos(phi - phi_g)`` with
``g = (n.ey, n.ez)`` the projection of nadir on the cross-section, so the mean
``(1/pi) int_0^pi F(|g| cos psi) dpsi`` and the first-harmonic amplitude
``(2/pi) int_0^pi F(|g| cos psi) cos psi dpsi`` (along ``g / |g|``) are 1-D
integrals: :func:`tube_ir_factors` splits ``[0, pi]`` at the visibility
boundaries ``|g| cos psi = +-sin(rho)``, integrates the full-view piece in
closed form and the partial piece with Gauss-Legendre (vectorised over the
beams). The first harmonic is exactly ``sin(rho)^2 |g| / 2`` (the net flux
vector of a uniform sphere points at its centre), which the tests use as a
check of the quadrature.

**Albedo** (a Lambertian Earth of Bond albedo ``a``: exitance
``a S0 max(0, s.P)`` at the surface point of unit normal ``P`` for a unit sun
``s``). The flux on an element of normal ``m`` is
``int L max(0, m.d) dOmega`` over the visible cap (``L = exitance / pi``,
``d`` the unit direction from the spacecraft to the point, ``dOmega`` its
solid angle). Its mean around the circumference is
``int L |d_perp| / pi dOmega`` and its first harmonics ``int L d_perp / 2
dOmega`` (``d_perp = (d.ey, d.ez)``; the same kernels as the sun's in eq. 18).
:func:`tube_albedo_factors` evaluates these integrals over the **lit part of
the visible cap** exactly up to quadrature: in the cap's polar angle
``lambda`` (from the sub-satellite point, ``0 <= lambda <= pi/2 - rho``)
Gauss-Legendre, and on each ring over the lit arc only (centred on the sun's
azimuth, half-width ``acos(-cot(lambda) cot(psi))``, ``psi`` the sun's angle
from the local zenith) Gauss-Legendre again, so the terminator is no kink of
the integrand. With the surface element ``R_E^2 sin(lambda) dlambda dchi``,
``dOmega = (H cos(lambda) - 1) sin(lambda) / D^3 dlambda dchi``,
``H = r / R_E = 1 / sin(rho)``, ``D = sqrt(1 + H^2 - 2 H cos(lambda))`` (the
distance in Earth radii). The remaining kink, of ``|d_perp|`` where a beam's
axis points into the Earth's disc, costs less than 0.1 % at the default order
(``tests/test_earth_view.py`` measures it against a brute-force integration).

No shadowing of the Earth by the truss; the albedo is diffuse (no specular
glint) and of one value over the globe.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = ["plate_sphere_view_factor", "tube_ir_factors", "tube_albedo_factors", "diffuse_earth_forcing",
           "N_PARTIAL", "N_LAMBDA", "N_CHI"]

#: Gauss-Legendre nodes on the partial-visibility arc of the infrared mean.
N_PARTIAL = 12
#: Gauss-Legendre nodes in the cap's polar angle and along each ring's lit arc (albedo).
N_LAMBDA = 16
N_CHI = 16


@lru_cache(maxsize=8)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def plate_sphere_view_factor(cos_gamma: np.ndarray | float, rho: float) -> np.ndarray:
    """View factor from a plane element to a sphere of angular radius ``rho`` (module docstring).

    Parameters
    ----------
    cos_gamma : float or ndarray
        Cosine of the angle between the element's normal and the direction to the sphere's centre.
    rho : float
        Angular radius of the sphere seen from the element (rad, in (0, pi/2)).

    Returns
    -------
    ndarray
        ``F`` in [0, sin(rho)^2], the shape of ``cos_gamma``.
    """
    c = np.clip(np.asarray(cos_gamma, dtype=float), -1.0, 1.0)
    sr, cr = math.sin(rho), math.cos(rho)
    s = np.sqrt(np.maximum(1.0 - c * c, 1e-300))
    partial = np.abs(c) < sr
    cp = np.where(partial, c, 0.0)
    sp = np.where(partial, s, 1.0)
    fp = (0.5 - np.arcsin(np.minimum(1.0, cr / sp)) / math.pi
          + (sr * sr * cp * np.arccos(np.clip(-cp * (cr / sr) / sp, -1.0, 1.0))
             - cr * np.sqrt(np.maximum(sr * sr - cp * cp, 0.0))) / math.pi)
    return np.where(c >= sr, sr * sr * c, np.where(partial, np.maximum(fp, 0.0), 0.0))


def _partial(c: np.ndarray, sr: float, cr: float) -> np.ndarray:
    """The partial-view branch of :func:`plate_sphere_view_factor` for ``|c| < sin(rho)`` (no branch tests)."""
    sp = np.sqrt(1.0 - c * c)
    return np.maximum(0.0, 0.5 - np.arcsin(np.minimum(1.0, cr / sp)) / math.pi
                      + (sr * sr * c * np.arccos(np.clip(c * (-cr / sr) / sp, -1.0, 1.0))
                         - cr * np.sqrt(np.maximum(sr * sr - c * c, 0.0))) / math.pi)


def tube_ir_factors(gabs: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean and first-harmonic amplitude of ``F`` around tubes whose nadir projection has length ``gabs``.

    Parameters
    ----------
    gabs : ndarray (n,)
        ``|g| = |(n.ey, n.ez)|`` per beam, in [0, 1].
    rho : float
        The Earth's angular radius (rad).

    Returns
    -------
    mean, first : ndarray (n,)
        ``(1/pi) int_0^pi F(|g| cos psi) dpsi`` and ``(2/pi) int_0^pi F(|g| cos psi) cos psi dpsi``
        (the harmonic points along ``g / |g|``).
    """
    G = np.clip(np.asarray(gabs, dtype=float), 0.0, 1.0)
    sr = math.sin(rho)
    Gs = np.maximum(G, 1e-300)
    p1 = np.arccos(np.minimum(1.0, sr / Gs))     # end of the full view (0 when |g| <= sin rho)
    p2 = np.arccos(np.maximum(-1.0, -sr / Gs))   # start of no view (pi when |g| <= sin rho)
    # full view: F = sin^2 rho |g| cos psi, integrated in closed form
    mean = sr * sr * G * np.sin(p1)
    first = 0.5 * sr * sr * G * (p1 + np.sin(p1) * np.cos(p1))
    x, w = _gauss(N_PARTIAL)
    half = 0.5 * (p2 - p1)
    psi = p1[:, None] + half[:, None] * (x[None, :] + 1.0)
    c = G[:, None] * np.cos(psi)            # inside the partial arc: |c| < sin(rho)
    F = _partial(c, sr, math.cos(rho))
    mean = mean + half * (F @ w)
    first = first + half * ((F * np.cos(psi)) @ w)
    return mean / math.pi, 2.0 * first / math.pi


def _basis(nadir: np.ndarray, sun: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Zenith ``z = -nadir``, ``x`` along the sun's horizontal part, ``y = z x x``, and ``cos(psi) = s.z``."""
    z = -nadir
    cpsi = float(sun @ z)
    h = sun - cpsi * z
    hn = math.sqrt(float(h @ h))
    if hn < 1e-12:  # sun at zenith or nadir: any horizontal axis
        a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        h = a - float(a @ z) * z
        hn = math.sqrt(float(h @ h))
    x = h / hn
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    return x, y, z, cpsi


def tube_albedo_factors(frames: np.ndarray, nadir: np.ndarray, sun: np.ndarray,
                        rho: float) -> tuple[np.ndarray, np.ndarray]:
    """Albedo flux per unit ``a S0`` on every tube: its mean and first harmonics (module docstring).

    Parameters
    ----------
    frames : ndarray (n_beams, 2, 3)
        Rows ``ey``, ``ez`` of every beam.
    nadir, sun : array (3,)
        Unit directions to the Earth's centre and to the sun (same frame as ``frames``).
    rho : float
        The Earth's angular radius (rad).

    Returns
    -------
    mean : ndarray (n_beams,)
        Mean absorbed-flux factor around the circumference (times ``a S0`` gives W/m2).
    first : ndarray (n_beams, 2)
        First-harmonic coefficients along ``ey``, ``ez`` (the flux ``~ first . (cos phi, sin phi)``).
    """
    nb = frames.shape[0]
    x, y, z, cpsi = _basis(nadir, sun)
    spsi = math.sqrt(max(0.0, 1.0 - cpsi * cpsi))
    lam0 = 0.5 * math.pi - rho
    if math.acos(max(-1.0, min(1.0, cpsi))) >= 0.5 * math.pi + lam0:
        return np.zeros(nb), np.zeros((nb, 2))    # the whole visible cap is dark
    H = 1.0 / math.sin(rho)
    xl, wl = _gauss(N_LAMBDA)
    xc, wc = _gauss(N_CHI)
    lam = 0.5 * lam0 * (xl + 1.0)
    sl, cl = np.sin(lam), np.cos(lam)
    # half-width of the lit arc on each ring: cos(l) cos(psi) + sin(l) sin(psi) cos(chi) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(sl * spsi > 0.0, -cl * cpsi / np.maximum(sl * spsi, 1e-300), np.where(cpsi > 0.0, -2.0, 2.0))
    chim = np.arccos(np.clip(k, -1.0, 1.0))                      # (NL,)
    chi = chim[:, None] * xc[None, :]                             # (NL, NC), centred on the sun's azimuth
    D = np.sqrt(1.0 + H * H - 2.0 * H * cl)
    dom = (H * cl - 1.0) * sl / D ** 3                            # dOmega / (dlambda dchi)
    w = (0.5 * lam0 * wl * dom)[:, None] * (chim[:, None] * wc[None, :])   # (NL, NC)
    Px = sl[:, None] * np.cos(chi)
    Py = sl[:, None] * np.sin(chi)
    Pz = np.broadcast_to(cl[:, None], chi.shape)
    L = np.maximum(0.0, Pz * cpsi + Px * spsi) / math.pi         # exitance / (pi a S0)
    wL = (w * L).ravel()
    # unit direction spacecraft -> point, (P - H z) / D, in the frame of `frames`
    dx, dy, dz = Px / D[:, None], Py / D[:, None], (Pz - H) / D[:, None]
    d = (np.outer(x, dx.ravel()) + np.outer(y, dy.ravel()) + np.outer(z, dz.ravel()))   # (3, NP)
    p = frames @ d                                                # (nb, 2, NP)
    mean = np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2) @ wL / math.pi
    first = 0.5 * (frames @ (d @ wL))                             # (nb, 2)
    return mean, first


def diffuse_earth_forcing(frames: np.ndarray, nadir: np.ndarray, sun: np.ndarray, rho: float, q_ir: float,
                          albedo_S0: float, eps: float, alpha_s: float, C: float) -> np.ndarray:
    """Earth forcing rows (mean, T_y, T_z) per beam (K/s) of the diffuse model (module docstring).

    Parameters
    ----------
    frames : ndarray (n_beams, 2, 3)
        Rows ``ey``, ``ez`` of every beam.
    nadir, sun : array (3,)
        Directions to the Earth's centre and to the sun (normalised here).
    rho : float
        The Earth's angular radius ``asin(R_E / r)`` (rad).
    q_ir : float
        Earth infrared flux on a nadir-facing plate (W/m2): the exitance is ``q_ir / sin(rho)^2``.
    albedo_S0 : float
        Bond albedo times the solar flux (W/m2); 0: no albedo.
    eps, alpha_s : float
        Infrared emissivity (= absorptivity) and solar absorptivity.
    C : float
        Heat capacity per unit outer area (J/(m2 K)).
    """
    n = np.asarray(nadir, dtype=float)
    n = n / math.sqrt(float(n @ n))
    E = np.zeros((3, frames.shape[0]))
    if q_ir != 0.0:
        g = frames @ n                                            # (nb, 2)
        gabs = np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2)
        mean, first = tube_ir_factors(gabs, rho)
        M = eps * q_ir / math.sin(rho) ** 2 / C
        E[0] += M * mean
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(gabs[:, None] > 0.0, g / np.maximum(gabs, 1e-300)[:, None], 0.0)
        E[1:] += (M * first)[None, :] * u.T
    if albedo_S0 != 0.0:
        s = np.asarray(sun, dtype=float)
        s = s / math.sqrt(float(s @ s))
        mean, first = tube_albedo_factors(frames, n, s, rho)
        k = alpha_s * albedo_S0 / C
        E[0] += k * mean
        E[1:] += k * first.T
    return E
