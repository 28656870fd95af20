"""Converted copies of recorded signals in display units, and time-series views that show them.

A *panel series* is a quantity the layouts of :mod:`hooptruss.truss_view` and
:mod:`hooptruss.orbit_view` plot, logged beside the raw ports (which stay in SI
units). Each series is a function of a block of recorded rows, so derived
quantities (an attitude error against its command, the extremes of 64 beam
temperatures, a limit drawn as a line) are series too.

**Display units are chosen from the values.** Series share a *group* (the
three axes of a rate, a torque and its limit); a group is shown in the
prefixed unit that puts its largest magnitude in [1, 1000)
(:func:`cosim.util.display.display_scale`: a pitch of 2e-7 deg in ndeg, a
node displacement of 35e-6 m in µm, a torque of 0.02 N m in mN m). Into a
file the converted copies are held and sent when the run ends, so the unit
fits the whole run (at most :data:`MAX_HELD_ROWS` rows are held; beyond them
the units are fixed from the rows so far); to a live viewer they go out with
each batch, the unit fixed by the first batch with a non-zero value. The unit
is in every series name and in the view's title (the blueprint is sent again
at the end).

Views carry no legend over the data: the title names the quantity and unit,
and each layout's ``/legend`` document gives the colours.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from cosim.observers.rerun import whole_run_axis
from cosim.util.display import display_scale

__all__ = ["AXIS_COLORS", "AXIS_KEY", "GREY", "MAX_HELD_ROWS", "PanelSeries", "Panels", "columns", "member_with",
           "wrap_angle"]

#: Per-axis colours (x/roll, y/pitch, z/yaw).
AXIS_COLORS = np.array([[220, 60, 60], [60, 170, 60], [60, 110, 230]], dtype=np.uint8)
#: The colour key of per-axis series.
AXIS_KEY = "x red, y green, z blue"
#: Colour of limits, capacities and commands.
GREY = np.array([150, 150, 150], dtype=np.uint8)
#: The most rows a file recording holds back to choose the display units from the whole run.
MAX_HELD_ROWS = 200_000


def columns(cols: Sequence[str], names: Sequence[str]) -> np.ndarray | None:
    """Indices of ``names`` in ``cols``, or None when one is missing."""
    if not names or any(n not in cols for n in names):
        return None
    return np.array([cols.index(n) for n in names])


def member_with(run: Any, output: str, parameter: str | None = None) -> str | None:
    """The first member of ``run`` with output ``output`` (and port ``parameter``)."""
    for n, s in run.members.items():
        p = s.ports.get(output)
        if p is not None and p.causality == "output" and (parameter is None or parameter in s.ports):
            return n
    return None


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles folded into [-pi, pi) (an attitude error of 359 deg is -1 deg)."""
    return (np.asarray(a, float) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass
class PanelSeries:
    """One logged converted copy.

    Parameters
    ----------
    entity : str
        Entity path (no leading slash).
    names : list of str
        Series names, with ``{u}`` where the display unit goes.
    values : callable
        ``values(block) -> array (rows, len(names))`` in the group's base unit.
    colors : array, optional
        One RGB colour per series.
    group : str
        Series of one group are shown in one unit.
    """

    entity: str
    names: list[str]
    values: Callable[[np.ndarray], np.ndarray]
    colors: Any = None
    group: str = ""
    held: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)


class Panels:
    """A recording extra that logs :class:`PanelSeries` and builds views of them.

    Subclasses call :meth:`start` first in ``setup``, then :meth:`add` their
    series, and build their blueprint in ``layout(recorder, run)`` with
    :meth:`view` and :meth:`unit`.
    """

    def __init__(self) -> None:
        self.series: list[PanelSeries] = []
        self.base: dict[str, str] = {}
        self.units: dict[str, tuple[float, str]] = {}

    def start(self, rec: Any) -> None:
        """Keep the recording stream; hold rows back when it writes a file."""
        import rerun as rr

        self.rr = rr
        self.rec = rec.rec
        self.hold = getattr(rec, "path", None) is not None
        self.series, self.base, self.units = [], {}, {}
        self._held = 0
        #: set when a live recording's units were fixed: the recorder sends the blueprint again
        self.views_changed = False

    def add(self, entity: str, names: Sequence[str], values: Callable[[np.ndarray], np.ndarray],
            colors: Any = None, unit: str = "", group: str | None = None) -> None:
        """Declare a series whose values are in ``unit`` (names with ``{u}`` for the display unit)."""
        g = group or entity
        self.base.setdefault(g, unit)
        self.series.append(PanelSeries(entity, list(names), values, colors, g))

    def add_axes(self, entity: str, idx: np.ndarray | None, label: str, unit: str, factor: float = 1.0,
                 axes: Sequence[str] = ("x", "y", "z")) -> bool:
        """A 3-vector of columns ``idx`` times ``factor`` (into ``unit``), one entity per axis
        (``entity/x`` ...), all in one unit; False when absent."""
        if idx is None:
            return False
        for j, ax in enumerate(axes):
            self.add(f"{entity}/{ax}", [f"{label} {ax} ({{u}})".strip()],
                     lambda b, j=j: factor * b[:, idx[j]], [AXIS_COLORS[j]], unit=unit, group=entity)
        return True

    def unit(self, group: str) -> str:
        """The display unit of a group (its base unit until the values fix it)."""
        return self.units[group][1] if group in self.units else self.base.get(group, "")

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        """Compute every series for a block of recorded rows; send them unless held."""
        t = np.asarray(times_ns)
        # computed first, then kept: an interruption in between keeps none of the block, so a
        # block sent again (the recorder's resumable batches) is never kept twice
        vals = [np.asarray(s.values(block), float).reshape(len(t), -1) for s in self.series]
        for s, v in zip(self.series, vals):
            s.held.append((t, v))
        self._held += len(t)
        if not self.hold or self._held >= MAX_HELD_ROWS:
            self._flush(final=self.hold)

    def _fix_units(self, final: bool) -> None:
        for g in self.base:
            if g in self.units:
                continue
            vals = [v for s in self.series if s.group == g for _, v in s.held]
            big = max((float(np.max(np.abs(v[np.isfinite(v)]), initial=0.0)) for v in vals), default=0.0)
            if big == 0.0 and not final:
                continue  # live: wait for a value that says how large the quantity is
            self.units[g] = display_scale(big, self.base[g])
            self.views_changed = not final  # live: the titles must say the unit now
            for s in self.series:
                if s.group == g:
                    kw: dict[str, Any] = {"names": [n.format(u=self.units[g][1] or "1") for n in s.names],
                                          "widths": 2.0}
                    if s.colors is not None:
                        kw["colors"] = np.asarray(s.colors, dtype=np.uint8)
                    self.rec.log(s.entity, self.rr.SeriesLines(**kw), static=True)

    def _flush(self, final: bool) -> None:
        self._fix_units(final)
        rr = self.rr
        for s in self.series:
            zero = not final and s.group not in self.units and all(not np.any(v) for _, v in s.held)
            if s.held and (s.group in self.units or zero):  # zeros are zeros in any unit: sent at once
                times = np.concatenate([t for t, _ in s.held])
                factor = self.units[s.group][0] if s.group in self.units else 1.0
                v = factor * np.vstack([v for _, v in s.held])
                self.rec.send_columns(s.entity, indexes=[rr.TimeColumn("sim_time", duration=times)],
                                      columns=rr.Scalars.columns(scalars=v))
                s.held = []
        self._held = max((sum(len(t) for t, _ in s.held) for s in self.series), default=0)

    def finish(self) -> bool:
        """Send what is held, in the units the whole run calls for; True: the titles changed."""
        self._flush(final=True)
        return True

    def has(self, entity: str) -> bool:
        """Whether a series (or a group ``entity/...``) was declared."""
        return any(s.entity == entity or s.entity.startswith(entity + "/") for s in self.series)

    @staticmethod
    def view(origin: str, name: str) -> Any:
        """A time-series view over the whole run, no legend over the data."""
        import rerun.blueprint as rrb

        return rrb.TimeSeriesView(origin=origin, name=name, axis_x=whole_run_axis(),
                                  plot_legend=rrb.PlotLegend(visible=False))

    def view_of(self, group: str, title: str) -> Any:
        """:meth:`view` of a group's entity, ``title`` with ``{u}`` for its display unit."""
        return self.view(f"/{group}", title.format(u=self.unit(group)))

    def views_of(self, *pairs: tuple[str, str]) -> list:
        """:meth:`view_of` of each ``(group, title)`` whose group was declared."""
        return [self.view_of(g, t) for g, t in pairs if self.has(g)]

    def per_axis(self, entity: str, title: str, axes: Sequence[str] = ("x", "y", "z")) -> list:
        """One view per axis of :meth:`add_axes`'s entities, ``title`` with ``{u}`` for the unit."""
        t = title.format(u=self.unit(entity))
        return [self.view(f"/{entity}/{ax}", f"{t} {ax}") for ax in axes if self.has(f"{entity}/{ax}")]

    def views(self) -> list:
        """No views of their own beside :meth:`layout`'s."""
        return []
