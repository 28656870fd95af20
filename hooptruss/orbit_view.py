"""Rerun layouts of the orbit scenarios and of the slew, declared by the spacecraft application.

:class:`OrbitScene` draws the orbit in a 3D view (``/orbit3d``, lengths in Mm):
the Earth, the orbit path coloured by its lit fraction (yellow in sunlight, grey
in the umbra, shades between in the penumbra, from
:func:`components.orbit.shadow_factor`), the sun direction, the umbra cone
behind the Earth and the spacecraft with its body axes (x red, y green, z blue;
arrows 1.2 Mm long, not to scale), moving along the orbit with the attitude.

:class:`OrbitPanels` is the blueprint of the orbit scenarios
(``examples/orbit/eclipse.toml``, ``tumble.toml``): attitude error against
the command per axis, body rate, control torque against the wheel limit, wheel
momentum per wheel against its capacity, the environment torque (gravity
gradient plus solar radiation pressure, ``T_env``; ``T_gg`` where only that was recorded), the lit
fraction, the extremes of the 64 beam temperatures, modal coordinates and the
displacement of nodes 5, 9 and 25. :class:`SlewPanels` is the slew's
(``examples/orbit/slew.toml``): commanded against actual attitude per axis,
tracking error, body rate against the commanded rate, the slew's progress,
modal coordinates, wheel torque against the limit and wheel momentum.

Every plotted value is a converted copy under ``/panels`` in a display unit
chosen from the run's values (mdeg, µrad/s, mN m, µm ...:
:mod:`hooptruss.panels`); the raw SI ports stay logged as they are. The unit is
in each series name and view title.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from components.kinematics import quat_to_dcm
from components.orbit import AU, R_EARTH, R_SUN, Orbit, shadow_factor
from components.structure.geometry import BEAM_CLASSES
from .panels import AXIS_COLORS, GREY, Panels, columns, member_with, wrap_angle

__all__ = ["OrbitScene", "OrbitPanels", "SlewPanels", "MM"]

#: Length unit of the 3D orbit view (m): 1 Mm = 1000 km.
MM = 1e6
#: Length of the drawn body axes (Mm), far larger than the spacecraft, so they are visible.
AXIS_LENGTH = 1.2
#: Node displacements shown (the paper's numbering).
NODES = (5, 9, 25)
_SUN = np.array([250, 200, 40], dtype=np.uint8)
#: the title of the environment-torque panel by the port it shows
_ENV_TITLE = {"T_env": "environment torque ({u})",
              "T_gg": "gravity-gradient torque ({u})"}
_EARTH = np.array([40, 90, 170], dtype=np.uint8)
_WHEELS = np.array([[220, 60, 60], [60, 170, 60], [60, 110, 230], [200, 140, 30]], dtype=np.uint8)


class OrbitScene:
    """3D view of the Earth, the orbit, the sun, the umbra and the spacecraft's axes.

    Parameters
    ----------
    orbit : str
        The orbit member's name (its outputs ``r_inertial`` place the spacecraft).
    attitude : str or None
        The attitude member (its ``q`` turns the body axes; None: axes fixed).
    model : Orbit
        An orbit component with the member's parameters (for the path and the sun).
    frame_dt : float
        Sim-time spacing of the spacecraft's 3D frames (s).
    """

    #: a 3D view (the layouts put these on the left)
    spatial = True

    def __init__(self, orbit: str, attitude: str | None, model: Orbit, frame_dt: float = 10.0) -> None:
        self.orbit, self.attitude, self.frame_ns = orbit, attitude, int(round(frame_dt * 1e9))
        model.initialize(0.0)
        self.a = model.radius()
        self.sun = model.sun_inertial()
        t = np.linspace(0.0, model.period(), 361)
        self.path = np.array([model.position(float(x)) for x in t])
        self.lit = np.array([shadow_factor(r, self.sun, str(model["shadow_model"])) for r in self.path])

    def setup(self, rec: Any, run: Any) -> None:
        """Log the static scene (Earth, path, sun, umbra) and find the spacecraft's columns."""
        import rerun as rr

        self.rr, self.rec = rr, rec.rec
        cols = run.columns
        self.i_r = columns(cols, [f"{self.orbit}.r_inertial[{i}]" for i in (1, 2, 3)])
        self.i_q = columns(cols, [f"{self.attitude}.q[{i}]" for i in (1, 2, 3, 4)]) if self.attitude else None
        r = self.rec
        r.log("orbit3d", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        re = R_EARTH / MM
        r.log("orbit3d/earth", rr.Ellipsoids3D(half_sizes=[[re, re, re]], colors=[_EARTH], fill_mode="solid"),
              static=True)
        p = self.path / MM
        seg = np.stack([p[:-1], p[1:]], axis=1)
        lit = 0.5 * (self.lit[:-1] + self.lit[1:])
        colours = (np.outer(lit, _SUN) + np.outer(1.0 - lit, [70, 70, 70])).astype(np.uint8)
        r.log("orbit3d/path", rr.LineStrips3D(seg, colors=colours, radii=0.03), static=True)
        tip = 1.5 * self.a / MM * self.sun
        r.log("orbit3d/sun", rr.Arrows3D(origins=[[0.0, 0.0, 0.0]], vectors=[tip], colors=[_SUN], radii=0.05),
              static=True)
        r.log("orbit3d/sun_label", rr.Points3D([1.05 * tip], radii=0.01, colors=[_SUN], labels=["to the sun"]),
              static=True)
        r.log("orbit3d/umbra", rr.LineStrips3D(self._umbra(), colors=[[110, 110, 110]], radii=0.015), static=True)
        self._last = -1

    def _umbra(self) -> list[np.ndarray]:
        """Rings and generators of the umbra cone behind the Earth, out to 1.6 orbit radii (Mm)."""
        alpha = math.asin((R_SUN - R_EARTH) / AU)  # the cone's half-angle, 0.26 deg
        s = self.sun
        e1 = np.cross(s, [0.0, 0.0, 1.0] if abs(s[2]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(s, e1)
        phi = np.linspace(0.0, 2.0 * np.pi, 73)
        strips = []
        dists = np.linspace(0.0, 1.6 * self.a, 5)
        for d in dists:
            rad = R_EARTH - d * math.tan(alpha)
            strips.append((-d * s + rad * (np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2))) / MM)
        for f in phi[:-1:9]:
            ends = [-d * s + (R_EARTH - d * math.tan(alpha)) * (math.cos(f) * e1 + math.sin(f) * e2)
                    for d in (dists[0], dists[-1])]
            strips.append(np.array(ends) / MM)
        return strips

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        """Move the spacecraft and its axes every ``frame_dt`` of sim time."""
        if self.i_r is None:
            return
        rr = self.rr
        for k, t in enumerate(times_ns.astype(np.int64)):
            if self._last >= 0 and t - self._last < self.frame_ns:
                continue
            q = block[k, self.i_q] if self.i_q is not None else np.array([1.0, 0.0, 0.0, 0.0])
            axes = AXIS_LENGTH * quat_to_dcm(q).T  # rows: the body axes in inertial components
            self.rec.set_time("sim_time", duration=np.timedelta64(int(t), "ns"))
            self.rec.log("orbit3d/spacecraft", rr.Arrows3D(
                origins=np.tile(block[k, self.i_r] / MM, (3, 1)), vectors=axes, colors=AXIS_COLORS, radii=0.04,
                labels=["x", "y", "z"]))
            self.rec.log("orbit3d/spacecraft_position", rr.Points3D([block[k, self.i_r] / MM], radii=0.12,
                                                                    colors=[[240, 240, 240]], labels=["spacecraft"]))
            self._last = int(t)

    def views(self) -> list:
        """The 3D orbit view."""
        import rerun.blueprint as rrb

        n = np.cross(self.path[0], self.path[90])
        n /= np.linalg.norm(n)  # the orbit's normal
        e = np.cross(n, self.sun)
        if np.linalg.norm(e) < 1e-9:  # the sun along the orbit's normal: any direction in the plane
            e = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e = e / np.linalg.norm(e)
        # seen from 35 deg above the orbit plane, across the sun line: sun to one side, umbra to the other
        eye = 3.0 * self.a / MM * (math.cos(math.radians(35.0)) * -e + math.sin(math.radians(35.0)) * n)
        return [rrb.Spatial3DView(origin="/orbit3d", name="orbit (Mm)", line_grid=rrb.LineGrid3D(visible=False),
                                  eye_controls=rrb.EyeControls3D(position=eye, look_target=[0.0, 0.0, 0.0],
                                                                 eye_up=n))]


def _limit(value: float) -> Any:
    return lambda block: np.tile([value, -value], (len(block), 1))


def _start(run: Any, member: str | None, name: str) -> float | None:
    """A member's scalar start value of ``name`` as a finite float, None when it has none."""
    if member is None:
        return None
    try:
        v = float(run.members[member].start_of(name))
    except (KeyError, TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


class _Scenario(Panels):
    """What the orbit and slew layouts share: columns, the command, wheels, structure."""

    def __init__(self, attitude: str, structure: str | None) -> None:
        super().__init__()
        self.attitude, self.structure = attitude, structure

    def _find(self, run: Any) -> None:
        cols, a = run.columns, self.attitude
        self.cols = cols
        self.i_euler = columns(cols, [f"{a}.euler[{i}]" for i in (1, 2, 3)])
        self.i_w = columns(cols, [f"{a}.w[{i}]" for i in (1, 2, 3)])
        self.ctrl = member_with(run, "Tc", "torque_limit")
        self.limit = _start(run, self.ctrl, "torque_limit")
        self.i_tc = columns(cols, [f"{self.ctrl}.Tc[{i}]" for i in (1, 2, 3)]) if self.ctrl else None
        self.cmd_idx, self.cmd_const = self._command(run, "euler_cmd")
        self.rate_idx, _ = self._command(run, "rate_cmd")
        self.wheels = member_with(run, "h", "h_max")
        self.i_h = self.i_tw = None
        if self.wheels:
            n = sum(1 for c in cols if c.startswith(f"{self.wheels}.h["))
            self.i_h = columns(cols, [f"{self.wheels}.h[{i + 1}]" for i in range(n)])
            self.h_max = _start(run, self.wheels, "h_max")
            self.i_tw = columns(cols, [f"{self.wheels}.T_body[{i}]" for i in (1, 2, 3)])
            self.wheel_limit = _start(run, self.wheels, "torque_max")
        st = self.structure
        self.i_eta = None
        if st:
            k = sum(1 for c in cols if c.startswith(f"{st}.eta["))
            self.i_eta = columns(cols, [f"{st}.eta[{i + 1}]" for i in range(k)])
        self.i_nodes = {n: columns(cols, [f"{st}.u_nodes[{3 * (n - 1) + j + 1}]" for j in range(3)])
                        for n in NODES} if st else {}
        self.i_nodes = {n: i for n, i in self.i_nodes.items() if i is not None}

    def _command(self, run: Any, port: str) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Columns of the signal driving the controller's ``port``, else its start value."""
        if self.ctrl is None:
            return None, None
        names = [f"{port}[{i}]" for i in (1, 2, 3)]
        for link in run.links:
            if link.target == self.ctrl and set(names) <= set(link.target_scalars):
                src = [link.source_scalars[link.target_scalars.index(n)] for n in names]
                return columns(self.cols, [f"{link.source}.{s}" for s in src]), None
        m = run.members[self.ctrl]
        if port in m.parameters:
            return None, np.asarray(m.parameters[port], float).reshape(3)
        if all(n in m.variables for n in names):
            return None, np.array([float(m.variables[n].start) for n in names])
        return None, None

    def _error(self, block: np.ndarray) -> np.ndarray:
        """Attitude minus command (rad), folded into [-pi, pi)."""
        cmd = block[:, self.cmd_idx] if self.cmd_idx is not None else self.cmd_const
        return wrap_angle(block[:, self.i_euler] - cmd)

    def _common(self) -> None:
        """Modal coordinates, wheel momentum and node displacements."""
        if self.i_eta is not None:
            i = self.i_eta
            self.add("panels/eta", [f"eta {k + 1} ({{u}})" for k in range(len(i))], lambda b, i=i: b[:, i],
                     _WHEELS[:len(i)] if len(i) <= len(_WHEELS) else None, unit="kg^0.5 m")
        if self.i_h is not None:
            i, n, g = self.i_h, len(self.i_h), "panels/wheel_h"
            self.add(f"{g}/h", [f"wheel {k + 1} ({{u}})" for k in range(n)], lambda b, i=i: b[:, i], _WHEELS[:n],
                     unit="N m s", group=g)
            if self.h_max is not None:
                self.add(f"{g}/capacity", ["+capacity ({u})", "-capacity ({u})"], _limit(self.h_max),
                         [GREY, GREY], unit="N m s", group=g)
        for n, i in self.i_nodes.items():
            self.add(f"panels/node{n}", [f"node {n} {c} ({{u}})" for c in "xyz"], lambda b, i=i: b[:, i],
                     AXIS_COLORS, unit="m")

    def _legend(self, lines: list[str]) -> None:
        rr = self.rr
        text = ["# legend", "", *lines, "", "| colour | in the plots |", "|---|---|",
                "| red, green, blue | x, y, z (roll, pitch, yaw); wheels 1, 2, 3 (4 orange); modes 1, 2, 3 |",
                "| grey | limits, capacities and commands |",
                "| red, grey, blue | beam temperatures: max, mean, min |", "",
                "3D orbit view (Mm): the Earth (blue), the orbit path (yellow where lit, grey in the umbra), "
                "the sun direction (yellow arrow), the umbra cone (grey wire) and the spacecraft's body axes "
                "(x red, y green, z blue; 1.2 Mm long, not to scale).", "",
                "Plotted values are converted copies under /panels (units in each title); the raw ports, "
                "in SI units, are in the entity tree."]
        self.rec.log("legend", rr.TextDocument("\n".join(text), media_type="text/markdown"), static=True)

    def _assemble(self, recorder: Any, first: list, mid: list, low: list) -> Any:
        """3D views and legend on the left; on the right a first row (when it has views), the
        middle and lower rows and the node displacements."""
        import rerun.blueprint as rrb

        rows = ([rrb.Horizontal(*first)] if first else []) + [rrb.Horizontal(*mid), rrb.Horizontal(*low)]
        if self.i_nodes:
            rows.append(rrb.Horizontal(*self.views_of(*[(f"panels/node{n}", f"node {n} displacement ({{u}})")
                                                        for n in self.i_nodes])))
        return rrb.Horizontal(self._left(recorder), rrb.Vertical(*rows), column_shares=[1, 2])

    def _left(self, recorder: Any) -> Any:
        import rerun.blueprint as rrb

        views = [v for e in recorder.extras if getattr(e, "spatial", False) for v in e.views()]
        docs = rrb.Tabs(rrb.TextDocumentView(origin="/legend", name="legend"), *recorder.description_views(),
                        name="legend and description")
        return rrb.Vertical(*views, docs, row_shares=[3] * len(views) + [2])


class OrbitPanels(_Scenario):
    """The blueprint of the orbit scenarios (see the module docstring)."""

    def setup(self, rec: Any, run: Any) -> None:
        """Declare the series of the orbit layout from the run's columns."""
        self.start(rec)
        self._find(run)
        cols = run.columns
        if self.i_euler is not None and (self.cmd_idx is not None or self.cmd_const is not None):
            deg = 180.0 / np.pi
            for j, ax in enumerate(("roll", "pitch", "yaw")):
                self.add(f"panels/att_err/{ax}", [f"{ax} error ({{u}})"], lambda b, j=j: deg * self._error(b)[:, j],
                         [AXIS_COLORS[j]], unit="deg", group="panels/att_err")
        if self.i_w is not None:
            i = self.i_w
            self.add("panels/rate", [f"w {c} ({{u}})" for c in "xyz"], lambda b, i=i: b[:, i], AXIS_COLORS,
                     unit="rad/s")
        if self.i_tc is not None:
            i, g = self.i_tc, "panels/torque"
            self.add(f"{g}/Tc", [f"Tc {c} ({{u}})" for c in "xyz"], lambda b, i=i: b[:, i], AXIS_COLORS,
                     unit="N m", group=g)
            if self.limit is not None:
                self.add(f"{g}/limit", ["+limit ({u})", "-limit ({u})"], _limit(self.limit), [GREY, GREY],
                         unit="N m", group=g)
        orb = member_with(run, "T_gg")
        # the torque that drives the attitude (T_env: gravity gradient + solar radiation pressure);
        # an orbit recorded without it shows its gravity gradient
        self.env_torque: str | None = None
        for name in ("T_env", "T_gg"):
            i = columns(cols, [f"{orb}.{name}[{k}]" for k in (1, 2, 3)]) if orb else None
            if i is not None:
                self.env_torque = name
                self.add("panels/T_env", [f"{name} {c} ({{u}})" for c in "xyz"], lambda b, i=i: b[:, i],
                         AXIS_COLORS, unit="N m")
                break
        i = columns(cols, [f"{orb}.shadow"]) if orb else None
        if i is not None:
            self.add("panels/lit", ["lit fraction ({u})"], lambda b, i=i: b[:, i], [_SUN], unit="1")
        th = member_with(run, "T_mean")
        nb = sum(1 for c in cols if c.startswith(f"{th}.T_mean[")) if th else 0
        i = columns(cols, [f"{th}.T_mean[{k + 1}]" for k in range(nb)]) if nb else None
        if i is not None:
            self.add("panels/T_beams", ["max ({u})", "mean ({u})", "min ({u})"],
                     lambda b, i=i: np.column_stack([b[:, i].max(1), b[:, i].mean(1), b[:, i].min(1)]),
                     [[220, 60, 60], GREY, [60, 110, 230]], unit="K")
        self._common()
        self._legend(["Orbit scenario. Attitude error: the Euler angles minus the controller's command "
                      "(folded into +-180 deg). Beam temperatures: the extremes and the mean over the "
                      f"{nb} beams ({', '.join(BEAM_CLASSES)})." if nb else "Orbit scenario.",
                      *(["Environment torque: gravity gradient plus solar radiation pressure (the orbit's T_env, "
                         "what drives the attitude)."] if self.env_torque == "T_env" else [])])

    def layout(self, recorder: Any, run: Any) -> Any:
        """3D views and legend on the left, the plots on the right."""

        first = self.per_axis("panels/att_err", "attitude error ({u}):", ("roll", "pitch", "yaw"))
        mid = self.views_of(("panels/rate", "body rate ({u})"),
                            ("panels/torque", "control torque ({u}), grey: limit"),
                            ("panels/wheel_h", "wheel momentum ({u}), grey: capacity"),
                            ("panels/T_env", _ENV_TITLE.get(self.env_torque or "T_env", "")))
        low = self.views_of(("panels/lit", "lit fraction of the sun ({u})"),
                            ("panels/T_beams", "beam temperatures ({u}): max, mean, min"),
                            ("panels/eta", "modal coordinates ({u})"))
        return self._assemble(recorder, first, mid, low)


class SlewPanels(_Scenario):
    """The blueprint of the slew (see the module docstring)."""

    def setup(self, rec: Any, run: Any) -> None:
        """Declare the series of the slew layout from the run's columns."""
        self.start(rec)
        self._find(run)
        deg = 180.0 / np.pi
        if self.i_euler is not None:
            for j, ax in enumerate(("roll", "pitch", "yaw")):
                ie = self.i_euler[j]
                g = f"panels/track_{ax}"
                self.add(f"{g}/spacecraft", [f"{ax} ({{u}})"], lambda b, ie=ie: deg * b[:, ie], [AXIS_COLORS[j]],
                         unit="deg", group=g)
                if self.cmd_idx is not None:
                    ic = self.cmd_idx[j]
                    self.add(f"{g}/command", [f"{ax} command ({{u}})"], lambda b, ic=ic: deg * wrap_angle(b[:, ic]),
                             [GREY], unit="deg", group=g)
            if self.cmd_idx is not None or self.cmd_const is not None:
                self.add("panels/track_err", [f"{ax} error ({{u}})" for ax in ("roll", "pitch", "yaw")],
                         lambda b: deg * self._error(b), AXIS_COLORS, unit="deg")
        if self.i_w is not None:
            i, g = self.i_w, "panels/rate"
            self.add(f"{g}/spacecraft", [f"w {c} ({{u}})" for c in "xyz"], lambda b, i=i: deg * b[:, i], AXIS_COLORS,
                     unit="deg/s", group=g)
            if self.rate_idx is not None:
                ir = self.rate_idx
                self.add(f"{g}/command", [f"Euler-rate command {c} ({{u}})" for c in "123"],
                         lambda b, ir=ir: deg * b[:, ir], [GREY, GREY, GREY], unit="deg/s", group=g)
        prog = member_with(run, "progress")
        if prog is not None and f"{prog}.progress" in self.cols:
            i = self.cols.index(f"{prog}.progress")
            self.add("panels/progress", ["slew progress ({u})"], lambda b, i=i: b[:, [i]], [_SUN], unit="1")
        if self.i_h is not None and self.i_tw is not None:
            i, g = self.i_tw, "panels/wheel_T"
            self.add(f"{g}/T", [f"wheel torque {c} ({{u}})" for c in "xyz"], lambda b, i=i: b[:, i], AXIS_COLORS,
                     unit="N m", group=g)
            if self.wheel_limit is not None:
                self.add(f"{g}/limit", ["+limit ({u})", "-limit ({u})"], _limit(self.wheel_limit),
                         [GREY, GREY], unit="N m", group=g)
        self._common()
        self._legend(["Slew: the guidance's commanded Euler angles (grey, drawn under) against the attitude (colour); "
                      "tracking error = attitude minus command. Rate panel: body rates (colour) and the "
                      "rates of the commanded Euler angles (grey)."])

    def layout(self, recorder: Any, run: Any) -> Any:
        """3D views and legend on the left, the plots on the right."""

        first = self.views_of(*[(f"panels/track_{ax}", f"{ax} ({{u}}), grey: command")
                                for ax in ("roll", "pitch", "yaw")])
        mid = self.views_of(("panels/track_err", "tracking error ({u})"),
                            ("panels/rate", "body rate ({u}), grey: command"),
                            ("panels/progress", "slew progress ({u})"))
        low = self.views_of(("panels/eta", "modal coordinates ({u})"),
                            ("panels/wheel_T", "wheel torque ({u}), grey: limit"),
                            ("panels/wheel_h", "wheel momentum ({u}), grey: capacity"))
        return self._assemble(recorder, first, mid, low)
