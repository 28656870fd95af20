"""Plots of a study's results (``cosim sweep --plot``): PNG files drawn with matplotlib."""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.study.spec import StudyError, is_number

if TYPE_CHECKING:
    from cosim.study.study import Study

__all__ = ["plot_results"]


def plot_results(df: Any, study: Study, folder: str | Path) -> list[Path]:
    """PNG plots: each metric against each varied parameter, and a histogram per metric for Monte Carlo.

    Only ``ok`` rows are drawn; a parameter with non-numeric values gets no plot.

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

    for m in study.metrics:
        for p in study.parameters:
            x = ok[p.name]
            if not all(is_number(v) for v in x):
                continue
            fig, ax = plt.subplots(figsize=(5, 3.5))
            ax.plot(x, ok[m.name], "o" if study.is_monte_carlo else "o-", ms=4)
            vals = [float(v) for v in x]
            if vals and min(vals) > 0 and max(vals) / min(vals) > 100:
                ax.set_xscale("log")
            ys = [float(v) for v in ok[m.name] if is_number(v)]
            if ys and min(ys) > 0 and max(ys) / min(ys) > 100:
                ax.set_yscale("log")
            ax.set_xlabel(p.name)
            ax.set_ylabel(f"{m.name} = {m.describe()}")
            ax.set_title(f"{study.name}: {len(ok)} runs", fontsize=9)
            ax.grid(True, alpha=0.3)
            fig.tight_layout()
            path = folder / f"{safe(m.name)}_vs_{safe(p.name)}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
        if study.is_monte_carlo:
            fig, ax = plt.subplots(figsize=(5, 3.5))
            ax.hist([float(v) for v in ok[m.name] if is_number(v)], bins="auto")
            ax.set_xlabel(f"{m.name} = {m.describe()}")
            ax.set_ylabel("runs")
            ax.set_title(f"{study.name}: {len(ok)} runs", fontsize=9)
            fig.tight_layout()
            path = folder / f"{safe(m.name)}_hist.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written
