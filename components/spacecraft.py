"""The spacecraft around the antenna: hub and boom (not given by the paper).

The paper gives the hub mass (Mb = 100 kg) but neither its inertia nor the boom
geometry. We choose SMAP-like values and use them everywhere (structure and
attitude read the same :class:`SpacecraftConfig`):

* hub: a 100 kg box of 1.0 x 1.0 x 1.2 m, principal axes along the body axes;
* boom: massless and rigid, radially outward from the clamped post (paper nodes
  1 and 17); the hub's mass centre sits ``boom_length`` beyond the post at
  mid-height, i.e. at ``(R + boom_length, 0, H/2)`` in the antenna frame;
* body frame: origin at the hub's mass centre, axes parallel to the antenna
  frame (x radial through the post, z along the ring axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SpacecraftConfig", "box_inertia"]


def box_inertia(mass: float, a: float, b: float, c: float) -> np.ndarray:
    """Inertia (kg m^2) of a homogeneous box of sides a, b, c about its centre."""
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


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
