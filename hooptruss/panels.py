"""Converted copies of recorded signals in display units, and time-series views that show them.

A *panel series* is a quantity the layouts of :mod:`hooptruss.truss_view` and
:mod:`hooptruss.orbit_view` show in the unit a reader wants for it (µm, mdeg,
µrad/s, mN m ...), logged beside the raw ports (which stay in SI units). Each
series is a function of a block of recorded rows, so derived quantities (an
attitude error against its command, the extremes of 64 beam temperatures, a
limit drawn as a line) are series too. The unit is in every series name and in
the view's title.

Views carry no legend over the data: the title names the colours instead
(``x red, y green, z blue``), and each layout's ``/legend`` document explains
the rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from cosim.observers.rerun import whole_run_axis

__all__ = ["AXIS_COLORS", "AXIS_KEY", "GREY", "PanelSeries", "Panels", "columns", "member_with", "wrap_angle"]

#: Per-axis colours (x/roll, y/pitch, z/yaw).
AXIS_COLORS = np.array([[220, 60, 60], [60, 170, 60], [60, 110, 230]], dtype=np.uint8)
#: The colour key of per-axis series, for view titles.
AXIS_KEY = "x red, y green, z blue"
#: Colour of limits, capacities and commands.
GREY = np.array([150, 150, 150], dtype=np.uint8)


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
    """One logged converted copy: entity, series names and colours, and how to compute it.

    Parameters
    ----------
    entity : str
        Entity path (no leading slash).
    names : list of str
        Series names, each ending in its unit in parentheses.
    values : callable
        ``values(block) -> array (rows, len(names))`` from a block of recorded rows.
    colors : array, optional
        One RGB colour per series.
    """

    entity: str
    names: list[str]
    values: Callable[[np.ndarray], np.ndarray]
    colors: Any = None


class Panels:
    """A recording extra that logs :class:`PanelSeries` and builds views of them.

    Subclasses fill :attr:`series` in :meth:`setup` (after calling :meth:`start`)
    and build their blueprint in ``layout(recorder, run)``.
    """

    def __init__(self) -> None:
        self.series: list[PanelSeries] = []

    def start(self, rec: Any) -> None:
        """Keep the recording stream (call first in ``setup``)."""
        import rerun as rr

        self.rr = rr
        self.rec = rec.rec
        self.series = []

    def add(self, entity: str, names: Sequence[str], values: Callable[[np.ndarray], np.ndarray],
            colors: Any = None) -> None:
        """Declare a series (its names are logged once, static)."""
        s = PanelSeries(entity, list(names), values, colors)
        self.series.append(s)
        kw: dict[str, Any] = {"names": s.names, "widths": 2.0}
        if colors is not None:
            kw["colors"] = np.asarray(colors, dtype=np.uint8)
        self.rec.log(entity, self.rr.SeriesLines(**kw), static=True)

    def add_axes(self, entity: str, idx: np.ndarray | None, label: str, unit: str, factor: float,
                 transform: Callable[[np.ndarray], np.ndarray] | None = None,
                 axes: Sequence[str] = ("x", "y", "z")) -> bool:
        """A 3-vector, one entity per axis (``entity/x`` ...), times ``factor``; False when absent."""
        if idx is None:
            return False
        for j, ax in enumerate(axes):
            def vals(block: np.ndarray, j: int = j) -> np.ndarray:
                v = block[:, idx]
                if transform is not None:
                    v = transform(v)
                return factor * v[:, j]
            self.add(f"{entity}/{ax}", [f"{label} {ax} ({unit})".strip()], vals, [AXIS_COLORS[j]])
        return True

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        """Send every series for a block of recorded rows."""
        rr = self.rr
        index = [rr.TimeColumn("sim_time", duration=times_ns)]
        for s in self.series:
            v = np.asarray(s.values(block), float).reshape(len(times_ns), -1)
            self.rec.send_columns(s.entity, indexes=index, columns=rr.Scalars.columns(scalars=v))

    def has(self, entity: str) -> bool:
        """Whether a series (or a group ``entity/...``) was declared."""
        return any(s.entity == entity or s.entity.startswith(entity + "/") for s in self.series)

    @staticmethod
    def view(origin: str, name: str) -> Any:
        """A time-series view over the whole run, no legend over the data."""
        import rerun.blueprint as rrb

        return rrb.TimeSeriesView(origin=origin, name=name, axis_x=whole_run_axis(),
                                  plot_legend=rrb.PlotLegend(visible=False))

    def per_axis(self, entity: str, title: str, axes: Sequence[str] = ("x", "y", "z")) -> list:
        """One view per axis of :meth:`add_axes`'s entities."""
        return [self.view(f"/{entity}/{ax}", f"{title} {ax}") for ax in axes if self.has(f"{entity}/{ax}")]

    def views(self) -> list:
        """No views of their own beside :meth:`layout`'s."""
        return []
