"""``cosim plot RESULTS.csv COLUMN ...``: recorded columns against time, one axis per unit.

The units are the ports' units: from the system file when ``--system`` is given (its
members resolved in process, as ``cosim inspect`` does: exact, also for FMU files), else
from the registered models whose ports hold every variable a component of the table
records (the catalogue's systems need no ``--system``). Each unit gets its own axis, in a
prefixed unit chosen from the size of the values (:func:`cosim.util.display.display_scale`:
µrad, µm, mN.m); a column whose unit is not known gets an axis of its own. A port of a
few elements gets a legend entry per element; a larger one (64 beams, 96 node
coordinates) is drawn in a colour map with a colour bar of its element numbers.
"""

from __future__ import annotations

import csv
import difflib
from pathlib import Path
from typing import Any, Sequence

from components.base import split_element
from components.errors import CosimError

__all__ = ["plot_csv", "csv_figure", "axes_plan", "select_columns", "units_from_catalogue", "units_from_system", "LEGEND_MAX"]

#: Ports of at most this many elements get one legend entry per element; larger ones a colour bar.
LEGEND_MAX = 8


def _port_of(column: str) -> str:
    comp, _, var = column.partition(".")
    return f"{comp}.{split_element(var)[0]}"


def select_columns(header: Sequence[str], wanted: Sequence[str], source: str = "the table") -> list[str]:
    """The columns of ``header`` that ``wanted`` names: a column (``attitude.euler[2]``) or a whole port.

    Raises
    ------
    CosimError
        One line naming the columns that are not in the table, the closest port names
        and the ports it has.
    """
    ports = list(dict.fromkeys(_port_of(c) for c in header))
    picked: list[str] = []
    unknown = []
    for want in wanted:
        if want in header:
            picked.append(want)
            continue
        elems = [c for c in header if _port_of(c) == want and c != want]
        if elems:
            picked += elems
        else:
            unknown.append(want)
    if unknown:
        close = [p for u in unknown for p in difflib.get_close_matches(u.split("[")[0], ports, n=2, cutoff=0.6)]
        hint = f" (did you mean {' or '.join(dict.fromkeys(close))}?)" if close else ""
        shown = ", ".join(ports[:30]) + (" ..." if len(ports) > 30 else "")
        raise CosimError(f"plot: no column {', '.join(unknown)} in {source}{hint}; its ports are: {shown}")
    return list(dict.fromkeys(picked))


def units_from_system(system_file: str | Path, fmu_dir: str | Path | None = None) -> dict[str, str]:
    """``comp.port`` -> unit of every port of a system's members (``""``: none declared).

    The members are resolved in process (FMU files read, not loaded), as ``cosim inspect`` does.
    """
    from cosim.system.system import System

    ex = System.from_toml(system_file).build(master="inprocess", fmu_dir=fmu_dir)
    try:
        return {f"{name}.{p.name}": p.unit or "" for name, s in ex.slaves.items() for p in s.ports.values()}
    finally:
        ex.terminate()


def units_from_catalogue(header: Sequence[str]) -> dict[str, str]:
    """``comp.port`` -> unit, for the components of a table whose ports a registered model holds.

    For each component of the table, the registered models that have every port it
    records are its candidates; a port's unit is known when they all agree on it.
    """
    from cosim.registry import registry

    models = []
    for name in registry.model_names():
        try:
            models.append({p.name: p.unit or "" for p in registry.model(name).load()().ports.values()})
        except Exception:  # a model that needs parameters to be made (a table file): not a candidate
            continue
    recorded: dict[str, set[str]] = {}
    for c in header:
        comp, _, port = _port_of(c).partition(".")
        recorded.setdefault(comp, set()).add(port)
    units: dict[str, str] = {}
    for comp, ports in recorded.items():
        candidates = [m for m in models if ports <= m.keys()]
        for port in ports:
            found = {m[port] for m in candidates}
            if len(found) == 1:
                units[f"{comp}.{port}"] = found.pop()
    return units


def _read(path: Path) -> tuple[list[str], Any]:
    import numpy as np

    if not path.exists():
        raise CosimError(f"plot: no such file: {path}")
    if path.is_dir():
        raise CosimError(f"plot: {path} is a directory; give a results CSV (cosim run ... --csv FILE)")
    try:
        with path.open(newline="") as f:
            header = next(csv.reader(f), [])
    except (OSError, UnicodeDecodeError) as exc:
        raise CosimError(f"plot: cannot read {path}: {exc}") from None
    if not header or header[0] != "time":
        raise CosimError(f"plot: {path} is not a results CSV (its first column is not 'time')")
    return header, np


def axes_plan(columns: Sequence[str], units: dict[str, str]) -> dict[str, list[int]]:
    """Which columns share an axis: one axis per unit, in the order the columns come.

    Parameters
    ----------
    columns : sequence of str
        The plotted columns (``comp.port[i]`` or ``comp.var``).
    units : dict
        ``comp.port`` -> unit (``""``: declared without a unit).

    Returns
    -------
    dict
        Unit -> indices into ``columns``; a port whose unit is not known gets an axis of
        its own, keyed ``"?comp.port"``.
    """
    groups: dict[str, list[int]] = {}
    for j, c in enumerate(columns):
        port = _port_of(c)
        groups.setdefault(units[port] if port in units else f"?{port}", []).append(j)
    return groups


def csv_figure(path: str | Path, columns: Sequence[str], system: str | Path | None = None,
               fmu_dir: str | Path | None = None) -> Any:
    """The figure of :func:`plot_csv`, not saved (a matplotlib ``Figure``; close it when done)."""
    path = Path(path)
    header, np = _read(path)
    picked = select_columns(header[1:], columns, str(path))
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, usecols=[0] + [header.index(c) for c in picked])
    except ValueError as exc:
        raise CosimError(f"plot: {path}: not a numeric results table: {exc}") from None
    if data.shape[0] == 0:
        raise CosimError(f"plot: {path} has no rows")
    units = units_from_system(system, fmu_dir) if system is not None else units_from_catalogue(header[1:])
    return _draw(path.name, data, picked, axes_plan(picked, units))


def plot_csv(path: str | Path, columns: Sequence[str], out: str | Path | None = None,
             system: str | Path | None = None, fmu_dir: str | Path | None = None) -> Path:
    """Plot columns of a results CSV against time into a PNG, one axis per unit.

    Parameters
    ----------
    path : str or Path
        A table written by ``cosim run --csv``.
    columns : sequence of str
        Columns (``attitude.euler[2]``) or whole ports (``attitude.euler``).
    out : str or Path, optional
        The PNG (default: the CSV's name with ``.png``).
    system : str or Path, optional
        The system file that wrote the table: the units from its members' ports
        (default: from the registered models, see the module docstring).
    fmu_dir : str or Path, optional
        With ``system``: prebuilt FMUs, as for ``cosim run``.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    CosimError
        A missing or malformed table, or a column it does not have (one line each).
    """
    import matplotlib.pyplot as plt

    fig = csv_figure(path, columns, system, fmu_dir)
    out = Path(out) if out else Path(path).with_suffix(".png")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, metadata={"Software": None})
    plt.close(fig)
    return out


def _draw(title: str, data: Any, picked: list[str], groups: dict[str, list[int]]) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from cosim.util.display import display_scale

    n = len(groups)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.2 + 2.6 * n), dpi=100, sharex=True, squeeze=False,
                             layout="constrained")
    t = data[:, 0]
    for ax, (key, cols) in zip(axes[:, 0], groups.items()):
        unit = "" if key.startswith("?") else key
        y = data[:, [1 + j for j in cols]]
        finite = np.abs(y[np.isfinite(y)])
        factor, shown = display_scale(float(finite.max()) if finite.size else 0.0, unit)
        by_port: dict[str, list[int]] = {}
        for k, j in enumerate(cols):
            by_port.setdefault(_port_of(picked[j]), []).append(k)
        legend = False
        for port, ks in by_port.items():
            if len(ks) > LEGEND_MAX:
                cmap = plt.get_cmap("viridis")
                elems = [split_element(picked[cols[k]].partition(".")[2])[1] or 0 for k in ks]
                lo, hi = min(elems), max(elems)
                for k, e in zip(ks, elems):
                    ax.plot(t, y[:, k] * factor, lw=0.8, color=cmap((e - lo) / max(1, hi - lo)))
                sm = matplotlib.cm.ScalarMappable(cmap=cmap, norm=matplotlib.colors.Normalize(lo, hi))
                bar = fig.colorbar(sm, ax=ax, pad=0.01, fraction=0.04)
                bar.set_label(f"{port} element", fontsize=8)
            else:
                for k in ks:
                    ax.plot(t, y[:, k] * factor, lw=1.2, label=picked[cols[k]])
                legend = True
        ports = list(by_port)
        what = ", ".join(ports) if len(ports) <= 2 else f"{len(ports)} ports"
        ax.set_ylabel(f"{what}\n({shown or 'unit unknown'})", fontsize=9)
        ax.grid(True, alpha=0.3)
        if legend:  # beside the axis, never over the curves
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axes[-1, 0].set_xlabel("time (s)")
    if t[-1] > t[0]:  # the time axis ends where the run ends
        axes[-1, 0].set_xlim(t[0], t[-1])
    axes[0, 0].set_title(title)
    return fig
