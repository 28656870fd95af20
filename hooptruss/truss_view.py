"""Rerun content for systems with a hoop-truss structure: a 3D view and per-class temperatures.

:class:`TrussView` draws the spacecraft in a ``/world`` 3D view: the hub (a box),
the boom, and the truss (its beams as line strips, its nodes as points) with the
nodal displacements of the structure magnified by a factor chosen from the run
(:func:`nice_scale`) or given (``cosim run --deformation-scale``) and stated in
the view's title, the whole body rotating with the attitude quaternion.
:class:`ClassTemperatures` logs the thermal component's temperatures averaged
over each beam class (``/thermal_classes``), the paper's Figures 8-9 signals.

:class:`PaperPanels` lays out the paper's system per quantity, not per
component: attitude (mdeg) and rate (mdeg/s) one view per axis, control torque
(mN m) per axis and against the wheel limit, class mean and perturbation
temperatures (K), modal coordinates, the displacement of nodes 5, 9 and 25
(µm), all converted copies under ``/panels`` (:mod:`hooptruss.panels`; the raw
SI ports stay logged), the 3D view, a legend of the beam class colours
(:data:`CLASS_COLORS`, the same in the 3D view, the plots and the legend) and
the recording's description documents.

All are ``extras`` of :class:`cosim.observers.rerun.RerunRecorder`;
:func:`hooptruss.layouts.extras_for` picks them for a system from its
components' models.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from components.spacecraft import SpacecraftConfig
from components.structure.geometry import BEAM_CLASSES, hoop_truss
from cosim.registry import registry
from .panels import AXIS_COLORS, AXIS_KEY, Panels, columns, member_with

__all__ = ["TrussView", "ClassTemperatures", "PaperPanels", "DRAWN_FRACTION", "MAX_SCALE", "nice_scale", "CLASS_COLORS",
           "AXIS_COLORS", "NAMED_NODES"]

#: One colour per beam class (order of BEAM_CLASSES), used by the 3D view, the class plots and the legend.
CLASS_COLORS = np.array([[230, 120, 30], [40, 130, 230], [60, 175, 80], [200, 60, 170]], dtype=np.uint8)
#: Colour names of CLASS_COLORS for the text legend.
CLASS_COLOR_NAMES = ("orange", "blue", "green", "magenta")
#: Nodes whose displacement the default views show (the paper's numbering, Figures 10-12).
NAMED_NODES = (5, 9, 25)

#: Fraction of the truss's span at which the auto-scaled 3D view draws the largest displacement.
DRAWN_FRACTION = 0.1
#: The largest magnification (draws 1e-14 m at a tenth of a 10 m span).
MAX_SCALE = 1e15
#: Frames kept for the final re-drawing at the auto scale (older ones are thinned beyond this).
MAX_KEPT_FRAMES = 20000


def nice_scale(largest: float, span: float, fraction: float = DRAWN_FRACTION) -> float | None:
    """The magnification (1, 2 or 5 times a power of ten) that draws ``largest`` at most at
    ``fraction`` of ``span`` and at least at two fifths of that; None for no displacement."""
    if not (math.isfinite(largest) and largest > 0.0):
        return None
    want = fraction * span / largest
    e = math.floor(math.log10(want))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0 ** e <= want:
            return m * 10.0 ** e
    return 10.0 ** e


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

    The nodal displacements are drawn magnified. With ``scale=None`` (the default)
    the magnification is chosen from the displacements themselves
    (:func:`nice_scale`: the largest displacement of the run drawn at about
    :data:`DRAWN_FRACTION` of the truss's span): while the run goes on, the
    largest so far; at its end every frame is drawn again at the final factor,
    which the view's title states.

    Parameters
    ----------
    structure, attitude : str
        Component names in the system (``attitude`` may be ``None``: no rotation).
    params : dict
        The structure's parameter values (geometry, boom).
    scale : float, optional
        Deformation magnification; None: automatic.
    frame_dt : float
        Sim-time spacing of the 3D frames (s).
    """

    #: a 3D view (the layouts put these on the left)
    spatial = True

    def __init__(self, structure: str, attitude: str | None, params: dict[str, Any],
                 scale: float | None = None, frame_dt: float = 0.05) -> None:
        self.structure = structure
        self.attitude = attitude
        self.fixed = scale is not None
        if self.fixed and not (0.0 < float(scale) <= MAX_SCALE):  # type: ignore[arg-type]
            raise ValueError(f"deformation scale: expected a finite number > 0 and at most {MAX_SCALE:g}, "
                             f"got {scale!r}")
        self.scale: float | None = float(scale) if scale is not None else None
        self.frame_ns = int(round(frame_dt * 1e9))
        self.truss = hoop_truss(int(params.get("n_bays", 16)), float(params.get("bay_width", 2.0)),
                                float(params.get("height", 2.0)))
        cfg = SpacecraftConfig(boom_length=float(params.get("boom_length", 2.5)))
        self.hub = cfg.hub_position(self.truss.radius, self.truss.height)
        self.base = self.truss.nodes - self.hub  # node positions in the body frame (origin: hub CM)
        self.span = 2.0 * self.truss.radius
        self.largest = 0.0
        self.frames: list[tuple[int, np.ndarray, np.ndarray, float | None]] = []
        self.redrawn = False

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
        self.largest, self.frames, self.redrawn = 0.0, [], False
        # the undeformed truss until the first row comes; that row (at t = 0 too) replaces it
        self._frame(0, np.zeros(3 * n), np.array([1.0, 0.0, 0.0, 0.0]), keep=False)
        self._last_frame = -1

    def _strips(self, pos: np.ndarray) -> np.ndarray:
        return pos[self.truss.beams]

    def _frame(self, t_ns: int, u: np.ndarray, q: np.ndarray, keep: bool = True) -> None:
        rr = self.rr
        self.rec.set_time("sim_time", duration=np.timedelta64(int(t_ns), "ns"))
        # a diverging run's displacements stay drawable (rerun keeps float32 positions)
        pos = np.clip(self.base + (self.scale or 0.0) * u.reshape(-1, 3), -1e30, 1e30)
        self.rec.log("world/spacecraft/truss/beams",
                     rr.LineStrips3D(self._strips(pos), colors=CLASS_COLORS[self.truss.beam_class],
                                     class_ids=self.truss.beam_class, radii=0.02))
        self.rec.log("world/spacecraft/truss/nodes", rr.Points3D(pos, radii=0.06, colors=[[240, 240, 240]],
                                                                 labels=[str(i + 1) for i in range(len(pos))]))
        # body -> world rotation; rerun wants xyzw, our quaternions are scalar first
        self.rec.log("world/spacecraft", rr.Transform3D(quaternion=rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]])))
        self._last_frame = t_ns
        if keep and not self.fixed:
            self.frames.append((int(t_ns), u, q, self.scale))
            if len(self.frames) > MAX_KEPT_FRAMES:
                self.frames = self.frames[::2]

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        """Log a 3D frame for every ``frame_dt`` of sim time in a block of recorded rows."""
        if self.u_idx is None and self.q_idx is None:
            return
        t = times_ns.astype(np.int64)
        if self.u_idx is not None and not self.fixed:
            d = np.linalg.norm(block[:, self.u_idx].reshape(len(t), -1, 3), axis=2)
            big = float(np.max(d[np.isfinite(d)], initial=0.0))
            if big > self.largest:
                self.largest = big
                s = nice_scale(big, self.span)
                s = None if s is None else min(s, MAX_SCALE)
                if self.scale is None or (s is not None and s < self.scale):
                    self.scale = s  # the largest so far; the end draws every frame at the final one
        for k in range(len(t)):
            if self._last_frame >= 0 and t[k] - self._last_frame < self.frame_ns:
                continue
            u = block[k, self.u_idx] if self.u_idx is not None else np.zeros(3 * self.truss.n_nodes)
            q = block[k, self.q_idx] if self.q_idx is not None else np.array([1.0, 0.0, 0.0, 0.0])
            self._frame(int(t[k]), u, q)

    def finish(self) -> bool:
        """Draw every kept frame again at the final automatic scale; True when the title changes."""
        if self.fixed:
            return False
        for t, u, q, drawn in self.frames:
            if drawn != self.scale:  # drawn while the largest displacement was not yet known
                self._frame(t, u, q, keep=False)
        self.redrawn = True
        return True

    def title(self) -> str:
        """The 3D view's name, with the magnification."""
        if self.fixed:
            return f"spacecraft (deformation x{self.scale:g}, as given)"
        if not self.redrawn:
            return "spacecraft (deformation auto-scaled while running)"
        if self.scale is None:
            return "spacecraft (no deformation)"
        return (f"spacecraft, deformation x{self.scale:g} (largest {_length(self.largest)}, drawn at "
                f"{100 * self.scale * self.largest / self.span:.0f} % of the {self.span:.3g} m span)")

    def views(self) -> list:
        """The blueprint views this extra adds."""
        import rerun.blueprint as rrb

        return [rrb.Spatial3DView(origin="/world", name=self.title())]


def _length(x: float) -> str:
    for f, u in ((1.0, "m"), (1e3, "mm"), (1e6, "µm"), (1e9, "nm")):
        if f * x >= 1.0:
            return f"{f * x:.3g} {u}"
    return f"{x:.3g} m"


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

        return [Panels.view("/thermal_classes/T_mean", "class mean temperature (K)"),
                Panels.view("/thermal_classes/T_pert", "class perturbation temperature (K)")]


class PaperPanels(Panels):
    """The blueprint of the paper's system, per quantity (see the module docstring).

    Logs converted copies under ``/panels``: the attitude per axis (mdeg) and
    its rate (mdeg/s), the control torque (mN m) with the wheel limit, the modal
    coordinates and the displacement of :data:`NAMED_NODES` (µm), and sends a
    ``/legend`` text document. Its :meth:`layout` replaces the recorder's
    per-component default.
    """

    def __init__(self, structure: str | None, attitude: str | None, params: dict[str, Any] | None = None) -> None:
        super().__init__()
        self.structure = structure
        self.attitude = attitude
        p = params or {}
        self.truss = hoop_truss(int(p.get("n_bays", 16)), float(p.get("bay_width", 2.0)), float(p.get("height", 2.0)))

    def setup(self, rec: Any, run: Any) -> None:
        """Declare the converted copies from the run's columns and log the legend."""
        self.start(rec)
        rr = self.rr
        cols = run.columns
        a, st = self.attitude, self.structure
        self.ctrl = member_with(run, "Tc", "torque_limit") or member_with(run, "Tc")
        self.limit = None
        if self.ctrl is not None and "torque_limit" in run.members[self.ctrl].ports:
            self.limit = float(run.members[self.ctrl].start_of("torque_limit"))
        deg = 180.0 / np.pi
        axes = ("roll", "pitch", "yaw")
        self.add_axes("panels/attitude", columns(cols, [f"{a}.euler[{i}]" for i in (1, 2, 3)]) if a else None,
                      "", "deg", deg, axes=axes)
        self.add_axes("panels/rate", columns(cols, [f"{a}.w[{i}]" for i in (1, 2, 3)]) if a else None,
                      "rate", "deg/s", deg, axes=axes)
        i_tc = columns(cols, [f"{self.ctrl}.Tc[{i}]" for i in (1, 2, 3)]) if self.ctrl else None
        if self.add_axes("panels/torque", i_tc, "Tc", "N m") and self.limit:
            lim, g = self.limit, "panels/torque_limit"
            self.add(f"{g}/limit", ["+limit ({u})", "-limit ({u})"],
                     lambda b: np.tile([lim, -lim], (len(b), 1)), [[120, 120, 120]] * 2, unit="N m", group=g)
            self.add(f"{g}/Tc", [f"Tc {c} ({{u}})" for c in "xyz"], lambda b, i=i_tc: b[:, i], AXIS_COLORS,
                     unit="N m", group=g)
        if st and f"{st}.eta[1]" in cols:
            k = sum(1 for c in cols if c.startswith(f"{st}.eta["))
            i_eta = columns(cols, [f"{st}.eta[{i + 1}]" for i in range(k)])
            self.add("panels/eta", [f"eta {i + 1} ({{u}})" for i in range(k)], lambda b, i=i_eta: b[:, i],
                     unit="kg^0.5 m")
        self.nodes = []
        for n in (n for n in NAMED_NODES if n <= self.truss.n_nodes and st):
            idx = columns(cols, [f"{st}.u_nodes[{3 * (n - 1) + j + 1}]" for j in range(3)])
            if idx is not None:
                self.nodes.append(n)
                self.add(f"panels/node{n}", [f"node {n} {c} ({{u}})" for c in "xyz"], lambda b, i=idx: b[:, i],
                         AXIS_COLORS, unit="m")
        betas = {}
        th = member_with(run, "T_mean", "beta0_deg")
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
        lines += ["", f"Per-axis colours: {AXIS_KEY} (roll, pitch, yaw likewise).",
                  "", "Plotted values are converted copies under /panels, in the unit each title names, "
                  "chosen from the run's values. Raw ports (rad, m, per-beam and per-node vectors) are in the entity tree."]
        if self.limit:
            lines.append(f"Wheel torque limit: +-{self.limit:g} N m (grey, in 'torque against the wheel limit').")
        self.rec.log("legend", rr.TextDocument("\n".join(lines), media_type="text/markdown"), static=True)

    def layout(self, recorder: Any, run: Any) -> Any:
        """The whole blueprint: 3D view and legend on the left, the per-quantity plots on the right."""
        import rerun.blueprint as rrb

        rows: list = []
        axes = ("roll", "pitch", "yaw")
        if self.has("panels/attitude"):
            rows.append(rrb.Horizontal(*self.per_axis("panels/attitude", "attitude ({u}):", axes)))
        if self.has("panels/rate"):
            rows.append(rrb.Horizontal(*self.per_axis("panels/rate", "rate ({u}):", axes)))
        if self.has("panels/torque"):
            tv = self.per_axis("panels/torque", "control torque ({u}):")
            if self.has("panels/torque_limit"):
                tv.append(self.view_of("panels/torque_limit", "Tc against the wheel limit ({u})"))
            rows.append(rrb.Horizontal(*tv))
        bottom = [w for e in recorder.extras if isinstance(e, ClassTemperatures) for w in e.views()]
        if self.has("panels/eta"):
            bottom.append(self.view_of("panels/eta", "modal coordinates ({u})"))
        if bottom:
            rows.append(rrb.Horizontal(*bottom))
        if self.nodes:
            rows.append(rrb.Horizontal(*[self.view_of(f"panels/node{n}", f"node {n} displacement ({{u}})")
                                         for n in self.nodes]))
        left = [w for e in recorder.extras if isinstance(e, TrussView) for w in e.views()]
        docs = rrb.Tabs(rrb.TextDocumentView(origin="/legend", name="legend"), *recorder.description_views(),
                        name="legend and description")
        left_col = rrb.Vertical(*left, docs, row_shares=[3, 2] if left else None)
        return rrb.Horizontal(left_col, rrb.Vertical(*rows), column_shares=[1, 3])
