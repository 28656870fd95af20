"""Rerun content for systems with a hoop-truss structure: a 3D view and per-class temperatures.

:class:`TrussView` draws the spacecraft in a ``/world`` 3D view: the hub (a box),
the boom, and the truss (its beams as line strips, its nodes as points) with the
nodal displacements of the structure scaled by a stated factor, the whole body
rotating with the attitude quaternion. :class:`ClassTemperatures` logs the
thermal component's temperatures averaged over each beam class
(``/thermal_classes``), the paper's Figures 8-9 signals.

Both are ``extras`` of :class:`cosim.rerun_observer.RerunRecorder`;
:func:`extras_for` picks them for a system from its components' models.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from components.attitude import Attitude
from components.spacecraft import SpacecraftConfig
from components.structure.component import StructureModal
from components.structure.geometry import BEAM_CLASSES, hoop_truss
from components.thermal import Thermal
from cosim.registry import registry

__all__ = ["TrussView", "ClassTemperatures", "extras_for", "DEFAULT_SCALE"]

#: Default deformation magnification of the 3D view. With the paper's Table 4
#: expansion coefficient (1e-8 1/K) the truss moves by micrometres, so the
#: drawn displacement is 1e6 times the computed one (stated in the view's name).
DEFAULT_SCALE = 1e6


def _params(system: Any, name: str) -> dict[str, Any]:
    spec = system.components[name]
    cls = registry.component_class(spec.model)
    structural, _ = cls.split_structural(spec.parameters)
    vals = cls(**structural).parameters()
    vals.update(spec.parameters)
    return vals


def _find(system: Any, cls: type) -> str | None:
    """The first member whose registered model is ``cls`` (or a subclass)."""
    for name, spec in system.components.items():
        if spec.model is not None and registry.has_model(spec.model) \
                and issubclass(registry.component_class(spec.model), cls):
            return name
    return None


class TrussView:
    """3D view of the deforming truss on the rotating spacecraft.

    Parameters
    ----------
    structure, attitude : str
        Component names in the system (``attitude`` may be ``None``: no rotation).
    params : dict
        The structure's parameter values (geometry, boom).
    scale : float
        Deformation magnification.
    frame_dt : float
        Sim-time spacing of the 3D frames (s).
    """

    def __init__(self, structure: str, attitude: str | None, params: dict[str, Any],
                 scale: float = DEFAULT_SCALE, frame_dt: float = 0.05) -> None:
        self.structure = structure
        self.attitude = attitude
        self.scale = float(scale)
        self.frame_ns = int(round(frame_dt * 1e9))
        self.truss = hoop_truss(int(params.get("n_bays", 16)), float(params.get("bay_width", 2.0)),
                                float(params.get("height", 2.0)))
        cfg = SpacecraftConfig(boom_length=float(params.get("boom_length", 2.5)))
        self.hub = cfg.hub_position(self.truss.radius, self.truss.height)
        self.base = self.truss.nodes - self.hub  # node positions in the body frame (origin: hub CM)

    def setup(self, rec: Any, ex: Any) -> None:
        """Log the static geometry (hub, boom, undeformed truss) and the first frame."""
        import rerun as rr

        self.rr = rr
        self.rec = rec.rec
        cols = ex.columns
        n = self.truss.n_nodes
        u_names = [f"{self.structure}.u_nodes[{i + 1}]" for i in range(3 * n)]
        self.u_idx = np.array([cols.index(c) for c in u_names]) if all(c in cols for c in u_names) else None
        q_names = [f"{self.attitude}.q[{i + 1}]" for i in range(4)] if self.attitude else []
        self.q_idx = np.array([cols.index(c) for c in q_names]) if q_names and all(c in cols for c in q_names) else None
        r = self.rec
        r.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        r.log("world/spacecraft/hub", rr.Boxes3D(half_sizes=[[0.5, 0.5, 0.6]], colors=[[180, 180, 190]],
                                                 fill_mode="solid"), static=True)
        post = 0.5 * (self.base[self.truss.clamped[0]] + self.base[self.truss.clamped[-1]])
        r.log("world/spacecraft/boom", rr.LineStrips3D([[[0.0, 0.0, 0.0], post]], colors=[[120, 120, 120]],
                                                       radii=0.03), static=True)
        r.log("world/spacecraft/truss/undeformed", rr.LineStrips3D(self._strips(self.base), colors=[[90, 90, 90]],
                                                                   radii=0.005), static=True)
        self._last_frame = -1
        self._frame(0, np.zeros(3 * n), np.array([1.0, 0.0, 0.0, 0.0]))

    def _strips(self, pos: np.ndarray) -> np.ndarray:
        return pos[self.truss.beams]

    def _frame(self, t_ns: int, u: np.ndarray, q: np.ndarray) -> None:
        rr = self.rr
        self.rec.set_time("sim_time", duration=np.timedelta64(int(t_ns), "ns"))
        pos = self.base + self.scale * u.reshape(-1, 3)
        cls_colors = np.array([[220, 120, 40], [60, 140, 220], [80, 180, 90], [200, 70, 160]], dtype=np.uint8)
        self.rec.log("world/spacecraft/truss/beams",
                     rr.LineStrips3D(self._strips(pos), colors=cls_colors[self.truss.beam_class], radii=0.02))
        self.rec.log("world/spacecraft/truss/nodes", rr.Points3D(pos, radii=0.06, colors=[[240, 240, 240]],
                                                                 labels=[str(i + 1) for i in range(len(pos))]))
        # body -> world rotation; rerun wants xyzw, our quaternions are scalar first
        self.rec.log("world/spacecraft", rr.Transform3D(quaternion=rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]])))
        self._last_frame = t_ns

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        """Log a 3D frame for every ``frame_dt`` of sim time in a block of recorded rows."""
        if self.u_idx is None and self.q_idx is None:
            return
        t = times_ns.astype(np.int64)
        for k in range(len(t)):
            if self._last_frame >= 0 and t[k] - self._last_frame < self.frame_ns:
                continue
            u = block[k, self.u_idx] if self.u_idx is not None else np.zeros(3 * self.truss.n_nodes)
            q = block[k, self.q_idx] if self.q_idx is not None else np.array([1.0, 0.0, 0.0, 0.0])
            self._frame(int(t[k]), u, q)

    def views(self) -> list:
        """The blueprint views this extra adds."""
        import rerun.blueprint as rrb

        return [rrb.Spatial3DView(origin="/world", name=f"spacecraft (deformation x{self.scale:g})")]


class ClassTemperatures:
    """Thermal outputs averaged per beam class (``/thermal_classes/T_mean``, ``/T_pert``)."""

    def __init__(self, thermal: str, params: dict[str, Any]) -> None:
        self.thermal = thermal
        self.truss = hoop_truss(int(params.get("n_bays", 16)), float(params.get("bay_width", 2.0)),
                                float(params.get("height", 2.0)))

    def setup(self, rec: Any, ex: Any) -> None:
        """Find the thermal columns and name the per-class series."""
        import rerun as rr

        self.rr = rr
        self.rec = rec.rec
        nb = self.truss.n_beams
        cols = ex.columns

        def idx(port: str):
            names = [f"{self.thermal}.{port}[{i + 1}]" for i in range(nb)]
            return np.array([cols.index(c) for c in names]) if all(c in cols for c in names) else None

        self.i_mean, self.i_y, self.i_z = idx("T_mean"), idx("T_y"), idx("T_z")
        self.present = [c for c in range(len(BEAM_CLASSES)) if np.any(self.truss.beam_class == c)]
        names = [BEAM_CLASSES[c] for c in self.present]
        for ent in ("thermal_classes/T_mean", "thermal_classes/T_pert"):
            self.rec.log(ent, rr.SeriesLines(names=names), static=True)

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        """Send the class averages of a block of recorded rows."""
        if self.i_mean is None:
            return
        rr = self.rr
        cls = self.truss.beam_class
        mean = np.column_stack([block[:, self.i_mean][:, cls == c].mean(axis=1) for c in self.present])
        index = [rr.TimeColumn("sim_time", duration=times_ns)]
        self.rec.send_columns("thermal_classes/T_mean", indexes=index, columns=rr.Scalars.columns(scalars=mean))
        if self.i_y is not None and self.i_z is not None:
            amp = np.hypot(block[:, self.i_y], block[:, self.i_z])
            pert = np.column_stack([amp[:, cls == c].mean(axis=1) for c in self.present])
            self.rec.send_columns("thermal_classes/T_pert", indexes=index, columns=rr.Scalars.columns(scalars=pert))

    def views(self) -> list:
        """The blueprint views this extra adds."""
        import rerun.blueprint as rrb

        return [rrb.TimeSeriesView(origin="/thermal_classes", name="temperature per beam class")]


def extras_for(system: Any, scale: float = DEFAULT_SCALE) -> list:
    """The Rerun extras that fit ``system`` (3D truss view, class temperatures)."""
    out: list = []
    st = _find(system, StructureModal)
    if st is not None:
        out.append(TrussView(st, _find(system, Attitude), _params(system, st), scale=scale))
    th = _find(system, Thermal)
    if th is not None:
        out.append(ClassTemperatures(th, _params(system, th)))
    return out
