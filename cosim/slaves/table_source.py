"""A table source: a CSV file played as outputs (``model = "Table"``).

The first column is the time (s, non-decreasing), every other column an output
named by its header. ``interpolation = "hold"`` keeps the value of the last row
at or before ``t`` (at a repeated time, an event, the later row); ``"linear"``
interpolates between rows (the later row at an event, as fmpy applies its
inputs). Before the first and after the last row the end values are held.
Outputs are Real; connect them to Integer or Boolean inputs with
``convert = "integer"`` / ``"boolean"``.

The table is a master-side signal source: it always runs in process, whichever
master is chosen (an FMU would have to carry the file). At initialisation it
outputs the values at the start time, after a step from ``t`` over ``h`` those
at ``t + h``: with Jacobi a consumer stepping from ``t_n`` gets the table's
value at ``t_n``, as fmpy's ``input=``; with Gauss-Seidel, a consumer stepped
after the table sees the value at the end of the step (as for any slave
stepped before it).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from components.base import Choice, Component, Port, output_port, parameter
from components.errors import ComponentError

__all__ = ["TableSource", "read_table"]


def read_table(path: str | Path, owner: str = "table") -> tuple[list[str], np.ndarray, np.ndarray]:
    """``(column names, times, values)`` of a CSV table; a one-line ComponentError naming the file."""
    path = Path(path)
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r and any(x.strip() for x in r)]
    except OSError as exc:
        raise ComponentError(f"{owner}: cannot read the table {path}: {exc.strerror or exc}") from None
    if len(rows) < 2:
        raise ComponentError(f"{owner}: table {path} needs a header and at least one row")
    head = [h.strip() for h in rows[0]]
    if len(head) < 2:
        raise ComponentError(f"{owner}: table {path} has no column after the time")
    bad = [h for h in head[1:] if not h.isidentifier()]
    if bad:
        raise ComponentError(f"{owner}: table {path}: column name {bad[0]!r} is not an identifier (it names an output)")
    if len(set(head[1:])) != len(head) - 1:
        raise ComponentError(f"{owner}: table {path}: a column name is used twice")
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]], dtype=float)
    except ValueError as exc:
        raise ComponentError(f"{owner}: table {path}: not a number: {exc}") from None
    if data.ndim != 2 or data.shape[1] != len(head):
        raise ComponentError(f"{owner}: table {path}: every row needs {len(head)} values")
    t = data[:, 0]
    if not np.all(np.isfinite(data)) or np.any(np.diff(t) < 0):
        raise ComponentError(f"{owner}: table {path}: times must be finite and non-decreasing, values finite")
    return head[1:], t, data[:, 1:]


class TableSource(Component):
    """Plays a CSV table (see module docstring)."""

    model_name = "Table"
    model_description = "CSV table source: one Real output per column after the time (hold or linear interpolation)"
    structural_defaults = {"file": ""}
    #: parameters that are paths, resolved against the system file's folder
    path_parameters = ("file",)

    def declare_ports(self) -> list[Port]:
        ports = [
            parameter("file", "", "", "CSV file: time, then one column per output (header = output names)",
                      type="String", structural=True),
            parameter("interpolation", "hold", "", "'hold' (last row at or before t) or 'linear'",
                      type="String", check=Choice(("hold", "linear"))),
        ]
        self._names: list[str] = []
        if self.structural["file"]:
            self._names, self._t, self._v = read_table(self.structural["file"], self.instance_name)
        ports += [output_port(n, "", f"column {n!r} of the table") for n in self._names]
        return ports

    def value_at(self, t: float) -> np.ndarray:
        """Every column at time ``t``."""
        ts, vs = self._t, self._v
        i = int(np.searchsorted(ts, t, side="right")) - 1  # last row at or before t (the later at an event)
        if i < 0:
            return vs[0].copy()
        if i >= len(ts) - 1 or self["interpolation"] == "hold" or ts[i + 1] == ts[i]:
            return vs[i].copy()
        w = (t - ts[i]) / (ts[i + 1] - ts[i])
        return vs[i] + w * (vs[i + 1] - vs[i])

    def _outputs(self, t: float) -> None:
        for n, x in zip(self._names, self.value_at(t)):
            self[n] = float(x)

    def on_initialize(self, t0: float) -> None:
        self._outputs(t0)

    def on_step(self, t: float, h: float) -> None:
        self._outputs(t + h)
