"""Rerun content for systems with a hoop-truss structure: a 3D view and per-class temperatures.

:class:`TrussView` draws the spacecraft in a ``/world`` 3D view: the hub (a box),
the boom, and the truss (its beams as line strips, its nodes as points) with the
nodal displacements of the structure scaled by a stated factor, the whole body
rotating with the attitude quaternion. :class:`ClassTemperatures` logs the
thermal component's temperatures averaged over each beam class
(``/thermal_classes``), the paper's Figures 8-9 signals.

:class:`PaperPanels` lays out the blueprint per quantity, not per component:
attitude angles (deg) and rates (deg/s) one view per axis (converted copies
under ``/attitude_deg``; the raw rad ports stay logged), control torque (N m)
per axis and against the wheel limit (``/torque``), modal coordinates, class
mean and perturbation temperatures (K) in separate views, the displacement of
nodes 5, 9 and 25 in mm (``/nodes_mm``), the 3D view, a legend of the beam
class colours (:data:`CLASS_COLORS`, the same in the 3D view, the plots and the
legend) and the recording's description documents. Per-beam and per-node
vectors stay logged but are not in the default views.

All are ``extras`` of :class:`cosim.observers.rerun.RerunRecorder`;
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
from cosim.observers.rerun import whole_run_axis

__all__ = ["TrussView", "ClassTemperatures", "PaperPanels", "extras_for", "DEFAULT_SCALE", "CLASS_COLORS",
           "AXIS_COLORS", "NAMED_NODES"]

#: One colour per beam class (order of BEAM_CLASSES), used by the 3D view, the class plots and the legend.
CLASS_COLORS = np.array([[230, 120, 30], [40, 130, 230], [60, 175, 80], [200, 60, 170]], dtype=np.uint8)
#: Colour names of CLASS_COLORS for the text legend.
CLASS_COLOR_NAMES = ("orange", "blue", "green", "magenta")
#: Per-axis colours (x/roll, y/pitch, z/yaw).
AXIS_COLORS = np.array([[220, 60, 60], [60, 170, 60], [60, 110, 230]], dtype=np.uint8)
#: Nodes whose displacement the default views show (the paper's numbering, Figures 10-12).
NAMED_NODES = (5, 9, 25)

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

    def setup(self, rec: Any, run: Any) -> None:
        """Log the static geometry (hub, boom, undeformed truss) and the first frame."""
        import rerun as rr

        self.rr = rr
        self.rec = rec.rec
        cols = run.columns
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
        r.log("world/spacecraft/truss", rr.AnnotationContext([
            rr.AnnotationInfo(id=c, label=BEAM_CLASSES[c], color=CLASS_COLORS[c]) for c in range(len(BEAM_CLASSES))]),
            static=True)
        self._last_frame = -1
        self._frame(0, np.zeros(3 * n), np.array([1.0, 0.0, 0.0, 0.0]))

    def _strips(self, pos: np.ndarray) -> np.ndarray:
        return pos[self.truss.beams]

    def _frame(self, t_ns: int, u: np.ndarray, q: np.ndarray) -> None:
        rr = self.rr
        self.rec.set_time("sim_time", duration=np.timedelta64(int(t_ns), "ns"))
        pos = self.base + self.scale * u.reshape(-1, 3)
        self.rec.log("world/spacecraft/truss/beams",
                     rr.LineStrips3D(self._strips(pos), colors=CLASS_COLORS[self.truss.beam_class],
                                     class_ids=self.truss.beam_class, radii=0.02))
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

    def setup(self, rec: Any, run: Any) -> None:
        """Find the thermal columns and name the per-class series."""
        import rerun as rr

        self.rr = rr
        self.rec = rec.rec
        nb = self.truss.n_beams
        cols = run.columns

        def idx(port: str):
            names = [f"{self.thermal}.{port}[{i + 1}]" for i in range(nb)]
            return np.array([cols.index(c) for c in names]) if all(c in cols for c in names) else None

        self.i_mean, self.i_y, self.i_z = idx("T_mean"), idx("T_y"), idx("T_z")
        self.present = [c for c in range(len(BEAM_CLASSES)) if np.any(self.truss.beam_class == c)]
        colors = CLASS_COLORS[self.present]
        for ent, what in (("thermal_classes/T_mean", "mean"), ("thermal_classes/T_pert", "pert")):
            names = [f"{BEAM_CLASSES[c]} {what} (K)" for c in self.present]
            self.rec.log(ent, rr.SeriesLines(names=names, colors=colors, widths=2.0), static=True)
            self.rec.log(ent, rr.AnyValues(unit="K"), static=True)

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

        return [rrb.TimeSeriesView(origin="/thermal_classes/T_mean", name="class mean temperature (K)"),
                rrb.TimeSeriesView(origin="/thermal_classes/T_pert", name="class perturbation temperature (K)")]


def _cols(cols: list[str], names: list[str]) -> np.ndarray | None:
    return np.array([cols.index(c) for c in names]) if names and all(c in cols for c in names) else None


def _member_with(run: Any, output: str, parameter: str | None = None) -> str | None:
    """The first member of a run (:class:`cosim.core.description.RunDescription`) with output port ``output``
    (and parameter ``parameter``)."""
    for n, s in run.members.items():
        p = s.ports.get(output)
        if p is not None and p.causality == "output" and (parameter is None or parameter in s.ports):
            return n
    return None


class PaperPanels:
    """The blueprint of the paper's system, per quantity (see the module docstring).

    Logs converted copies of the attitude (deg, deg/s, per axis), the control
    torque per axis with the wheel limit and the displacement of
    :data:`NAMED_NODES` (mm), and sends a ``/legend`` text document. Its
    :meth:`layout` replaces the recorder's per-component default.
    """

    def __init__(self, structure: str | None, attitude: str | None, params: dict[str, Any] | None = None) -> None:
        self.structure = structure
        self.attitude = attitude
        p = params or {}
        self.truss = hoop_truss(int(p.get("n_bays", 16)), float(p.get("bay_width", 2.0)), float(p.get("height", 2.0)))

    def setup(self, rec: Any, run: Any) -> None:
        import rerun as rr

        self.rr = rr
        self.rec = rec.rec
        cols = run.columns
        a, st = self.attitude, self.structure
        self.ctrl = _member_with(run, "Tc", "torque_limit") or _member_with(run, "Tc")
        self.limit = None
        if self.ctrl is not None and "torque_limit" in run.members[self.ctrl].ports:
            self.limit = float(run.members[self.ctrl].start_of("torque_limit"))
        self.i_euler = _cols(cols, [f"{a}.euler[{i}]" for i in (1, 2, 3)]) if a else None
        self.i_w = _cols(cols, [f"{a}.w[{i}]" for i in (1, 2, 3)]) if a else None
        self.i_tc = _cols(cols, [f"{self.ctrl}.Tc[{i}]" for i in (1, 2, 3)]) if self.ctrl else None
        self.i_eta = None
        if st and f"{st}.eta[1]" in cols:
            k = sum(1 for c in cols if c.startswith(f"{st}.eta[") )
            self.i_eta = _cols(cols, [f"{st}.eta[{i + 1}]" for i in range(k)])
        self.nodes = [n for n in NAMED_NODES if n <= self.truss.n_nodes]
        self.i_nodes = {n: _cols(cols, [f"{st}.u_nodes[{3 * (n - 1) + j + 1}]" for j in range(3)])
                        for n in self.nodes} if st else {}
        self.i_nodes = {n: i for n, i in self.i_nodes.items() if i is not None}
        r = self.rec
        for j, ax in enumerate(("roll", "pitch", "yaw")):
            r.log(f"attitude_deg/{ax}", rr.SeriesLines(names=[f"{ax} (deg)"], colors=[AXIS_COLORS[j]], widths=2.0),
                  static=True)
            r.log(f"attitude_deg/{ax}_rate", rr.SeriesLines(names=[f"{ax} rate (deg/s)"], colors=[AXIS_COLORS[j]],
                                                            widths=2.0), static=True)
            r.log(f"torque/{'xyz'[j]}", rr.SeriesLines(names=[f"Tc {'xyz'[j]} (N m)"], colors=[AXIS_COLORS[j]],
                                                       widths=2.0), static=True)
        r.log("torque/limit", rr.SeriesLines(names=[f"+limit {self.limit:g} N m" if self.limit else "+limit",
                                                    "-limit"], colors=[[120, 120, 120], [120, 120, 120]],
                                             widths=1.5), static=True)
        for n in self.i_nodes:
            r.log(f"nodes_mm/node{n}", rr.SeriesLines(names=[f"node {n} {c} (mm)" for c in "xyz"], colors=AXIS_COLORS,
                                                      widths=2.0), static=True)
        if self.i_eta is not None:
            r.log("modal/eta", rr.SeriesLines(names=[f"eta {i + 1} (kg^0.5 m)" for i in range(len(self.i_eta))],
                                              widths=2.0), static=True)
        betas = {}
        th = _member_with(run, "T_mean", "beta0_deg")
        if th is not None:
            from components.thermal import paper_class_betas

            b0 = run.members[th].start_of("beta0_deg")
            betas = paper_class_betas(float(b0))
        lines = ["# legend", "", "Beam classes (3D view, class temperature plots; hover a beam for its class):", "",
                 "| colour | class | beta (paper mode) |", "|---|---|---|"]
        for c, name in enumerate(BEAM_CLASSES):
            rgb = "#%02x%02x%02x" % tuple(int(x) for x in CLASS_COLORS[c])
            beta = f"{betas[name]:g} deg" if name in betas else ""
            lines.append(f"| {CLASS_COLOR_NAMES[c]} ({rgb}) | {name} | {beta} |")
        lines += ["", "Axes: red = x / roll, green = y / pitch, blue = z / yaw.",
                  "", "Converted copies: /attitude_deg (deg, deg/s), /torque (N m, per axis), /nodes_mm (mm). "
                  "Raw ports (rad, m, per-beam and per-node vectors) are in the entity tree."]
        if self.limit:
            lines.append(f"Wheel torque limit: +-{self.limit:g} N m (grey, in 'torque vs wheel limit').")
        r.log("legend", rr.TextDocument("\n".join(lines), media_type="text/markdown"), static=True)

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        rr = self.rr
        index = [rr.TimeColumn("sim_time", duration=times_ns)]

        def send(entity: str, values: np.ndarray) -> None:
            self.rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(
                scalars=np.asarray(values, float).reshape(len(times_ns), -1)))

        if self.i_euler is not None:
            deg = np.degrees(block[:, self.i_euler])
            for j, ax in enumerate(("roll", "pitch", "yaw")):
                send(f"attitude_deg/{ax}", deg[:, j])
        if self.i_w is not None:
            deg = np.degrees(block[:, self.i_w])
            for j, ax in enumerate(("roll", "pitch", "yaw")):
                send(f"attitude_deg/{ax}_rate", deg[:, j])
        if self.i_tc is not None:
            tc = block[:, self.i_tc]
            for j in range(3):
                send(f"torque/{'xyz'[j]}", tc[:, j])
            if self.limit:
                send("torque/limit", np.tile([self.limit, -self.limit], (len(times_ns), 1)))
        for n, idx in self.i_nodes.items():
            send(f"nodes_mm/node{n}", 1e3 * block[:, idx])
        if self.i_eta is not None:
            send("modal/eta", block[:, self.i_eta])

    def views(self) -> list:
        return []

    def layout(self, recorder: Any, run: Any) -> Any:
        """The whole blueprint: 3D view and legend on the left, the per-quantity plots on the right."""
        import rerun.blueprint as rrb

        def TS(origin: str, name: str, legend: bool = True) -> Any:
            return rrb.TimeSeriesView(origin=origin, name=name, axis_x=whole_run_axis(),
                                      plot_legend=rrb.PlotLegend(corner="LeftTop", visible=legend))
        rows = []
        if self.i_euler is not None:
            rows.append(rrb.Horizontal(*[TS(f"/attitude_deg/{ax}", f"{ax} (deg)", False)
                                         for ax in ("roll", "pitch", "yaw")], name="attitude (deg)"))
        if self.i_w is not None:
            rows.append(rrb.Horizontal(*[TS(f"/attitude_deg/{ax}_rate", f"{ax} rate (deg/s)", False)
                                         for ax in ("roll", "pitch", "yaw")], name="rate (deg/s)"))
        if self.i_tc is not None:
            tv = [TS(f"/torque/{c}", f"control torque {c} (N m)", False) for c in "xyz"]
            if self.limit:
                tv.append(TS(origin="/torque", name=f"torque vs wheel limit +-{self.limit:g} N m"))
            rows.append(rrb.Horizontal(*tv, name="control torque (N m)"))
        bottom = []
        if any(isinstance(e, ClassTemperatures) for e in recorder.extras):
            bottom += [TS(origin="/thermal_classes/T_mean", name="class mean temperature (K)"),
                       TS(origin="/thermal_classes/T_pert", name="class perturbation temperature (K)")]
        if self.i_eta is not None:
            bottom.append(TS(origin="/modal/eta", name="modal coordinates eta (kg^0.5 m)"))
        if bottom:
            rows.append(rrb.Horizontal(*bottom, name="thermal and modal"))
        if self.i_nodes:
            rows.append(rrb.Horizontal(*[TS(f"/nodes_mm/node{n}", f"displacement of node {n} (mm)")
                                         for n in self.i_nodes], name="nodal displacement (mm)"))
        left = [v for e in recorder.extras if isinstance(e, TrussView) for v in e.views()]
        docs = rrb.Tabs(rrb.TextDocumentView(origin="/legend", name="legend"), *recorder.description_views(),
                        name="legend and description")
        left_col = rrb.Vertical(*left, docs, row_shares=[3, 2] if left else None)
        return rrb.Horizontal(left_col, rrb.Vertical(*rows), column_shares=[1, 3])


def extras_for(system: Any, scale: float = DEFAULT_SCALE) -> list:
    """The Rerun extras that fit ``system`` (3D truss view, class temperatures)."""
    out: list = []
    st = _find(system, StructureModal)
    if st is not None:
        out.append(TrussView(st, _find(system, Attitude), _params(system, st), scale=scale))
    th = _find(system, Thermal)
    if th is not None:
        out.append(ClassTemperatures(th, _params(system, th)))
    at = _find(system, Attitude)
    if st is not None or at is not None:
        out.append(PaperPanels(st, at, _params(system, st) if st is not None else None))
    return out
