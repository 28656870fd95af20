"""Plots of a study's results (``cosim sweep --plot``): PNG files drawn with matplotlib."""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.study.spec import StudyError, is_number
from cosim.util.display import display_scale

if TYPE_CHECKING:
    from cosim.study.study import Study

__all__ = ["plot_results"]


def plot_results(df: Any, study: Study, folder: str | Path) -> list[Path]:
    """PNG plots: each metric against each varied parameter, and a histogram per metric for Monte Carlo.

    Only ``ok`` rows are drawn; a parameter with non-numeric values gets no plot. Each axis
    carries the unit of its parameter or metric (the ports' units, :attr:`Study.units
    <cosim.study.Study.units>`), values below one unit shown in a prefixed unit
    (:func:`cosim.util.display.display_scale`: µm, nrad); a log axis keeps the unit as it is.

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results (:meth:`Study.run <cosim.study.Study.run>`).
    study : Study
        The study (its parameters and metrics name the axes).
    folder : str or Path
        Where the files go (made if missing).

    Returns
    -------
    list of Path
        The files written: ``<metric>_vs_<parameter>.png`` and, for Monte Carlo, ``<metric>_hist.png``.

    Raises
    ------
    StudyError
        matplotlib is not installed.
    """
    try:
        import matplotlib
    except ImportError:
        raise StudyError("--plot needs matplotlib (pip install matplotlib)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ok = df[df["status"] == "ok"]
    written = []

    def safe(s: str) -> str:
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", s)

    study.check()  # the units (a study checked before its runs: nothing is built again)
    units = study.units

    def scaled(values: list[float], name: str, log: bool) -> tuple[list[float], str]:
        unit = units.get(name, "")
        factor, shown = (1.0, unit) if log else display_scale(max((abs(v) for v in values), default=0.0), unit)
        return [v * factor for v in values], f"{name} ({shown or 'unit unknown'})"

    def wide(vals: list[float]) -> bool:
        return bool(vals) and min(vals) > 0 and max(vals) / min(vals) > 100

    for m in study.metrics:
        ys_all = [float(v) if is_number(v) else float("nan") for v in ok[m.name]]
        for p in study.parameters:
            x = ok[p.name]
            if not all(is_number(v) for v in x):
                continue
            vals = [float(v) for v in x]
            fig, ax = plt.subplots(figsize=(5.5, 3.8))
            xs, xlabel = scaled(vals, p.name, wide(vals))
            ys, ylabel = scaled(ys_all, m.name, wide([y for y in ys_all if y == y]))
            ax.plot(xs, ys, "o" if study.is_monte_carlo else "o-", ms=4)
            if wide(vals):
                ax.set_xscale("log")
            if wide([y for y in ys_all if y == y]):
                ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.set_title(f"{study.name}: {m.name} = {m.describe()}, {len(ok)} runs", fontsize=9)
            ax.grid(True, alpha=0.3)
            fig.tight_layout()
            path = folder / f"{safe(m.name)}_vs_{safe(p.name)}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
        if study.is_monte_carlo:
            fig, ax = plt.subplots(figsize=(5.5, 3.8))
            finite = [y for y in ys_all if y == y]
            hs, label = scaled(finite, m.name, False)
            ax.hist(hs, bins="auto")
            ax.set_xlabel(label)
            ax.set_ylabel("runs")
            ax.set_title(f"{study.name}: {m.name} = {m.describe()}, {len(ok)} runs", fontsize=9)
            fig.tight_layout()
            path = folder / f"{safe(m.name)}_hist.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written
