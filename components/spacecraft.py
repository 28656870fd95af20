"""The one source of every default of the spacecraft: truss, tube, materials, surface, hub, boom.

Every component (thermal, structure, attitude, controller), the monolithic
reference, the analyses and the benchmarks read their defaults from here, so
a value is written once. Paper values are cited (Liu et al. 2022, Tables 1 and
4); the values the paper does not give are marked and chosen SMAP-like:

* truss (Section 3.1): 16 bays, chord L = 2 m, height 2 m, alternating
  diagonals; one frame element per beam is converged (docs/structure.md);
* tube (Table 4): R = 9.733 mm, r = 9.53 mm; steel (Table 1): E = 210 GPa,
  nu = 0.3, rho = 7860 kg/m3; alpha_T = 1e-8 1/K (Table 4, see
  docs/reproduction.md for what steel's 1.2e-5 gives);
* surface and heat (Table 4): alpha_s 0.6, eps 0.13, k_phi 16.6 W/(m K),
  c 502 J/(kg K), S0 1350 W/m2; initial temperature 330 K (not in the paper:
  the paper, Section 3.2 bounds it between 308 K and 364 K);
* hub (not in the paper but its mass Mb = 100 kg): a box of 1.0 x 1.0 x 1.2 m,
  principal axes along the body axes. Its inertia is a fixed default, not
  scaled with ``hub_mass``: a component's port default cannot depend on
  another parameter, and one rule everywhere is what keeps the structure's and
  the attitude's coupling data equal;
* boom (not in the paper): massless and rigid, radially outward from the
  clamped post (paper nodes 1 and 17); the hub's mass centre sits
  ``boom_length`` beyond the post at mid-height, i.e. at
  ``(R + boom_length, 0, H/2)`` in the antenna frame;
* body frame: origin at the hub's mass centre, axes parallel to the antenna
  frame (x radial through the post, z along the ring axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SpacecraftConfig", "box_inertia", "TRUSS", "TUBE", "STEEL", "SURFACE", "HUB", "T_INITIAL", "T_STRESS_FREE",
           "TrussDefaults", "TubeDefaults", "MaterialDefaults", "SurfaceDefaults"]


def box_inertia(mass: float, a: float, b: float, c: float) -> np.ndarray:
    """Inertia (kg m^2) of a homogeneous box of sides a, b, c about its centre."""
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


@dataclass(frozen=True)
class TrussDefaults:
    """Hoop-truss geometry (paper Section 3.1)."""

    n_bays: int = 16
    bay_width: float = 2.0
    height: float = 2.0
    elements_per_beam: int = 1


@dataclass(frozen=True)
class TubeDefaults:
    """Thin-walled tube section (paper Table 4), radii in m."""

    r_outer: float = 9.733e-3
    r_inner: float = 9.53e-3


@dataclass(frozen=True)
class MaterialDefaults:
    """Tube material (paper Table 1; ``alpha_T`` from Table 4)."""

    E: float = 210e9
    nu: float = 0.3
    rho: float = 7860.0
    alpha_T: float = 1e-8


@dataclass(frozen=True)
class SurfaceDefaults:
    """Thermal surface and heat data (paper Table 4)."""

    alpha_s: float = 0.6
    eps: float = 0.13
    k_phi: float = 16.6
    c: float = 502.0
    S0: float = 1350.0


@dataclass(frozen=True)
class SpacecraftConfig:
    """Hub and boom of the spacecraft (SMAP-like choices, see module docstring).

    Attributes
    ----------
    hub_mass : float
        kg (paper: 100).
    hub_inertia : ndarray (3, 3)
        About the hub's mass centre, body axes (kg m^2). Not in the paper.
    boom_length : float
        Distance from the clamped post to the hub mass centre along x (m).
        Not in the paper.
    """

    hub_mass: float = 100.0
    hub_inertia: np.ndarray = field(default_factory=lambda: box_inertia(100.0, 1.0, 1.0, 1.2))
    boom_length: float = 2.5

    def hub_position(self, ring_radius: float, height: float) -> np.ndarray:
        """Hub mass centre in the antenna frame (m)."""
        return np.array([ring_radius + self.boom_length, 0.0, 0.5 * height])


TRUSS = TrussDefaults()
TUBE = TubeDefaults()
STEEL = MaterialDefaults()
SURFACE = SurfaceDefaults()
HUB = SpacecraftConfig()
#: Initial (uniform) beam temperature (K); not in the paper.
T_INITIAL = 330.0
#: Stress-free (assembly) temperature of the thermal loads, eq. (19) (K). A different
#: physical quantity from the initial temperature; the paper uses one T0 for both, so
#: the default is equal to it.
T_STRESS_FREE = T_INITIAL
