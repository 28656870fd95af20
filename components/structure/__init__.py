"""Hoop-truss antenna: geometry, 3D frame finite elements, modes, thermal loads."""

from .geometry import HoopTruss, hoop_truss
from .beam import Material, TubeSection, tube_section
from .fem import FEModel, FrameMesh, ModalResult, build_mesh, build_model, modal_analysis, mode_labels
from .thermal_loads import thermal_load, thermal_load_matrices
from .coupling import ModalModel, modal_model

__all__ = [
    "HoopTruss", "hoop_truss",
    "Material", "TubeSection", "tube_section",
    "FEModel", "FrameMesh", "ModalResult", "build_mesh", "build_model", "modal_analysis", "mode_labels",
    "thermal_load", "thermal_load_matrices",
    "ModalModel", "modal_model",
]
