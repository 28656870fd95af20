"""Solar radiation pressure: force and torque on flat plates and cylinders, and on the spacecraft.

Model (docs/orbit.md, "Solar radiation pressure")
-------------------------------------------------
The sun's radiation pressure at the spacecraft is ``P = S / c`` (``S`` the
solar flux, ``S0 = 1350 W/m2`` at 1 AU in this project: ``P = 4.50e-6 N/m2``).
A surface element ``dA`` of outward unit normal ``n``, lit from the unit
direction ``s`` (spacecraft -> sun) at ``cos theta = n.s > 0``, absorbs a
fraction ``Ca``, reflects ``Cs`` specularly and ``Cd`` diffusely
(Lambertian), ``Ca + Cs + Cd = 1``, and feels (Wertz, *Spacecraft Attitude
Determination and Control*, 1978, sec. 17.2; Montenbruck & Gill,
*Satellite Orbits*, 2000, sec. 3.4.2)::

    dF = -P cos(theta) [ (1 - Cs) s + 2 (Cs cos(theta) + Cd / 3) n ] dA.

*Flat plate* (:func:`plate_force`): the integral over a plate of area ``A``
is ``A`` times the element's force, applied at its centroid.

*Cylinder* (:func:`cylinder_force`): the lateral surface of a cylinder of
diameter ``D``, length ``L`` and unit axis ``a``, lit at ``sin(gamma) =
|s_perp|``, ``s_perp = s - (s.a) a``. Integrating the element force over the
lit half (normal ``n = cos(phi) p + sin(phi) (a x p)``, ``p = s_perp /
|s_perp|``, ``cos theta = sin(gamma) cos(phi)``, ``|phi| < pi/2``)::

    F = -P D L [ (1 - Cs) sin(gamma) s + (4/3 Cs sin(gamma) + pi/6 Cd) s_perp ]

(the cylinder result of Wertz sec. 17.2, derived here; projected area ``D L sin(gamma)``). The
absorbed and specular part ``-P (1 - Cs) cos(theta) s dA`` acts on the lit
side, off the axis, so about the cylinder's centre there is also the couple
``tau_c = P (1 - Cs) (pi/8) D^2 L (s.a) (a x s)``; the normal parts pass
through the axis. The
end faces (annuli of the thin tube, 0.3 % of ``D L``) are neglected.

*Spacecraft* (:func:`srp_force_torque`, :func:`spacecraft_geometry`): the
truss tubes (cylinders of the tube's outer diameter between the nodes of
:func:`components.structure.geometry.hoop_truss`) and the hub (the box of
:mod:`components.spacecraft`, six plates, sides 1.0 x 1.0 x 1.2 m along the
body axes), each element's force applied at its centre; the torque is taken
about the **system mass centre** (hub + antenna,
:func:`components.structure.coupling.modal_model`), the point of the attitude
equation (24) and of the gravity-gradient torque. Not modelled: shadowing of
one part by another (the hub and the tubes hide some tubes at some angles;
the truss is sparse), the boom (massless and without area in this model),
the reflector mesh, and the structure's deformation (micrometres against
metres of lever arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import ParameterError
from .spacecraft import HUB, SURFACE, TRUSS, TUBE

__all__ = ["SPEED_OF_LIGHT", "P_SUN", "HUB_BOX", "SrpGeometry", "check_optics", "plate_force", "cylinder_force",
           "srp_force_torque", "spacecraft_geometry"]

#: Speed of light in vacuum (m/s), exact (SI).
SPEED_OF_LIGHT = 299792458.0
#: Solar radiation pressure at 1 AU (N/m2) from the project's solar flux ``S0`` (paper Table 4).
P_SUN = SURFACE.S0 / SPEED_OF_LIGHT
#: Hub box sides along the body x, y, z axes (m): the box of :data:`components.spacecraft.HUB`'s inertia.
HUB_BOX = (1.0, 1.0, 1.2)


def check_optics(Cs: float, Cd: float, owner: str = "srp") -> None:
    """Raise :class:`ParameterError` unless ``Cs, Cd >= 0`` are finite and ``Cs + Cd <= 1`` (``Ca = 1 - Cs - Cd``)."""
    if not (math.isfinite(Cs) and math.isfinite(Cd) and Cs >= 0.0 and Cd >= 0.0 and Cs + Cd <= 1.0 + 1e-12):
        raise ParameterError(f"{owner} = ({Cs!r}, {Cd!r}): expected specular and diffuse reflection coefficients "
                             f">= 0 with a sum <= 1 (the rest is absorbed)")


def plate_force(sun: np.ndarray, normal: np.ndarray, area: float, Cs: float, Cd: float,
                P: float = P_SUN) -> np.ndarray:
    """Radiation-pressure force (N) on a flat plate (one lit side), Wertz sec. 17.2.

    Parameters
    ----------
    sun : array (3,)
        Unit direction from the plate to the sun.
    normal : array (3,)
        Unit outward normal of the plate's face.
    area : float
        m^2.
    Cs, Cd : float
        Specular and diffuse reflection coefficients (absorbed ``1 - Cs - Cd``).
    P : float
        Radiation pressure (N/m2).

    Returns
    -------
    ndarray (3,)
        ``-P A cos(theta) [(1 - Cs) s + 2 (Cs cos(theta) + Cd/3) n]``; zero when
        the face looks away from the sun (``cos theta <= 0``).
    """
    s = np.asarray(sun, dtype=float)
    n = np.asarray(normal, dtype=float)
    c = float(s @ n)
    if c <= 0.0:
        return np.zeros(3)
    return -P * area * c * ((1.0 - Cs) * s + 2.0 * (Cs * c + Cd / 3.0) * n)


def cylinder_force(sun: np.ndarray, axis: np.ndarray, diameter: float, length: float, Cs: float, Cd: float,
                   P: float = P_SUN) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) and couple about the centre (N m) on a cylinder's lateral surface (module docstring).

    Parameters
    ----------
    sun : array (3,)
        Unit direction to the sun.
    axis : array (3,)
        Unit axis of the cylinder.
    diameter, length : float
        m.
    Cs, Cd : float
        Specular and diffuse reflection coefficients.
    P : float
        Radiation pressure (N/m2).

    Returns
    -------
    force, couple : ndarray (3,)
    """
    f, c = _cylinders(np.asarray(sun, dtype=float), np.asarray(axis, dtype=float)[None, :],
                      np.array([float(diameter)]), np.array([float(length)]), Cs, Cd, P)
    return f[0], c[0]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (n, 3) arrays (broadcast), numpy.cross's arithmetic without its
    axis shuffling (this runs in every right-hand side of the orbit reference)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)


def _cylinders(s: np.ndarray, axes: np.ndarray, D: np.ndarray, L: np.ndarray, Cs: float, Cd: float,
               P: float) -> tuple[np.ndarray, np.ndarray]:
    """Forces and couples (n, 3) of ``n`` cylinders (vectorised :func:`cylinder_force`)."""
    sa = axes @ s
    s_perp = s[None, :] - sa[:, None] * axes
    sin_g = np.sqrt(np.maximum(0.0, 1.0 - sa * sa))
    DL = D * L
    F = -P * DL[:, None] * (((1.0 - Cs) * sin_g)[:, None] * s[None, :]
                            + ((4.0 / 3.0) * Cs * sin_g + (math.pi / 6.0) * Cd)[:, None] * s_perp)
    couple = (P * (1.0 - Cs) * math.pi / 8.0) * (D * DL * sa)[:, None] * _cross(axes, s[None, :])
    return F, couple


@dataclass(frozen=True)
class SrpGeometry:
    """The lit surfaces of the spacecraft, body axes, positions from the system mass centre (m).

    Attributes
    ----------
    tube_centres, tube_axes : ndarray (n_tubes, 3)
    tube_diameters, tube_lengths : ndarray (n_tubes,)
    plate_centres, plate_normals : ndarray (n_plates, 3)
    plate_areas : ndarray (n_plates,)
    """

    tube_centres: np.ndarray
    tube_axes: np.ndarray
    tube_diameters: np.ndarray
    tube_lengths: np.ndarray
    plate_centres: np.ndarray
    plate_normals: np.ndarray
    plate_areas: np.ndarray


def srp_force_torque(sun: np.ndarray, geometry: SrpGeometry, tube_optics: tuple[float, float],
                     hub_optics: tuple[float, float], P: float = P_SUN) -> tuple[np.ndarray, np.ndarray]:
    """Net force (N) and torque about the geometry's origin (N m) of the sun's radiation pressure.

    Parameters
    ----------
    sun : array (3,)
        Direction to the sun in the geometry's axes (normalised here).
    geometry : SrpGeometry
    tube_optics, hub_optics : (float, float)
        ``(Cs, Cd)`` of the tubes and of the hub's faces.
    P : float
        Radiation pressure (N/m2); scale it by the lit fraction for a partial eclipse.

    Returns
    -------
    force, torque : ndarray (3,)
        ``sum F_i`` and ``sum (c_i x F_i) + couples`` over the tubes and the lit plates.
    """
    s = np.asarray(sun, dtype=float)
    s = s / math.sqrt(float(s @ s))
    g = geometry
    Ft, ct = _cylinders(s, g.tube_axes, g.tube_diameters, g.tube_lengths, tube_optics[0], tube_optics[1], P)
    cos_t = g.plate_normals @ s
    lit = np.maximum(cos_t, 0.0)
    Cs, Cd = hub_optics
    Fp = -P * (g.plate_areas * lit)[:, None] * ((1.0 - Cs) * s[None, :]
                                                + (2.0 * (Cs * lit + Cd / 3.0))[:, None] * g.plate_normals)
    force = Ft.sum(axis=0) + Fp.sum(axis=0)
    torque = (_cross(g.tube_centres, Ft).sum(axis=0) + ct.sum(axis=0)
              + _cross(g.plate_centres, Fp).sum(axis=0))
    return force, torque


@lru_cache(maxsize=1)
def spacecraft_geometry() -> SrpGeometry:
    """The default spacecraft's tubes and hub faces about its system mass centre (cached; builds the FEM once).

    Tubes: the beams of ``hoop_truss(TRUSS.n_bays, TRUSS.bay_width, TRUSS.height)``,
    diameter ``2 TUBE.r_outer``; hub: the box :data:`HUB_BOX` centred at the
    hub's mass centre; origin: the system mass centre of
    :func:`components.structure.coupling.modal_model` with its defaults (the
    point about which :func:`components.orbit.default_inertia` is taken).
    """
    from .structure.coupling import modal_model  # late: the FEM only when SRP is asked for
    from .structure.geometry import hoop_truss

    mm = modal_model()
    truss = hoop_truss(TRUSS.n_bays, TRUSS.bay_width, TRUSS.height)
    cm = np.asarray(mm.system_cm, dtype=float)
    ends = truss.nodes[truss.beams]                                  # (n, 2, 3), antenna frame
    centres = 0.5 * (ends[:, 0] + ends[:, 1]) - cm                   # body axes = antenna axes
    axes = truss.frames[:, 0, :].copy()
    n = truss.n_beams
    hub = HUB.hub_position(truss.radius, truss.height) - cm
    half = 0.5 * np.asarray(HUB_BOX)
    normals = np.vstack([np.eye(3), -np.eye(3)])
    pc = hub[None, :] + normals * np.concatenate([half, half])[:, None]
    ax, ay, az = HUB_BOX
    areas = np.array([ay * az, ax * az, ax * ay] * 2)
    frozen = [np.ascontiguousarray(a) for a in (centres, axes, np.full(n, 2.0 * TUBE.r_outer),
                                                 truss.lengths.astype(float), pc, normals, areas)]
    for a in frozen:
        a.setflags(write=False)
    return SrpGeometry(*frozen)
