"""Hoop-truss antenna: geometry, 3D frame finite elements, modes, thermal loads."""

from .geometry import HoopTruss, hoop_truss

__all__ = ["HoopTruss", "hoop_truss"]
