"""Figures drawn from a reproduce section's JSON: Table 2's frequencies, the steady deformation against the text.

Called by the sections' ``figures`` functions (:mod:`hooptruss.reproduce.modal`,
:mod:`hooptruss.reproduce.vibration`); the paper's values are marked points with a
legend entry starting "paper" (:data:`hooptruss.figure_registry.PAPER_STYLE`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .figure_registry import FIGURES, PAPER_STYLE, new_figure, save_figure

__all__ = ["plot_frequencies", "plot_steady_deformation"]

_fig, _save = new_figure, save_figure


def plot_frequencies(result: dict[str, Any], out_dir: str | Path) -> Path:
    """Table 2 drawn: our six frequencies beside the paper's two rows, and the differences (``modal`` JSON)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = "table2_frequencies.png"
    ours = np.array(result["frequencies_hz"])
    eq15 = np.array(result["paper_hz"])
    fea = np.array(result["paper_fea_hz"])
    modes = np.arange(1, ours.size + 1)
    plt, fig, ax = _fig(2, 1, 2.6)
    a = ax[0, 0]
    a.plot(modes, ours, "o-", color="#1f77b4", lw=1.2, ms=6, label="ours (1 element per beam)")
    a.plot(modes, eq15, label="paper, eq. (15) row", **PAPER_STYLE)
    a.plot(modes, fea, **{**PAPER_STYLE, "marker": "P", "mfc": "0.55"}, label="paper, FEA row")
    a.set_ylabel("frequency (Hz)")
    a.set_xticks(modes)
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8, loc="upper left")
    a.set_title(FIGURES[name][1].replace(": ", ":\n", 1), fontsize=10)
    a = ax[1, 0]
    wdt = 0.27
    a.bar(modes - wdt, 100 * (ours / eq15 - 1), wdt, color="#1f77b4", label="ours / paper eq. (15) - 1")
    a.bar(modes, 100 * (ours / fea - 1), wdt, color="#9ecae1", label="ours / paper FEA - 1")
    a.bar(modes + wdt, 100 * (eq15 / fea - 1), wdt, color="0.35", label="paper: eq. (15) / FEA - 1")
    a.axhline(0.0, color="0.3", lw=0.8)
    a.set_xticks(modes)
    a.set_xlabel("mode")
    a.set_ylabel("difference (%)")
    a.grid(True, alpha=0.3, axis="y")
    a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return _save(plt, fig, out / name)


def plot_steady_deformation(result: dict[str, Any], out_dir: str | Path) -> Path:
    """Steady deformation of the nodes the paper's text quantifies, ours against it (``vibration`` JSON).

    Magnitudes on log axes (the paper's centimetres and our micrometres differ by
    decades): ours with Table 4's ``alpha_T``, ours with steel's, and the paper's values
    as marked points; a hollow marker is a negative value.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = "steady_deformation_vs_paper.png"
    nodes = [n for n, p in result["paper"].items() if p]
    plt, fig, ax = _fig(2, 1, 2.7, width=9.0)
    for row, (field, unit, comps) in enumerate((("displacement_m", "m", ("x", "y", "z")),
                                                ("rotation_deg", "deg", ("theta x", "theta y", "theta z")))):
        a = ax[row, 0]
        labels = [f"node {n}\n{c}" for n in nodes for c in comps]
        x = np.arange(len(labels))
        series = ((f"ours, alpha_T = {result['alpha_T_table4']:g} 1/K (Table 4)", result["nodes"], "o", "#1f77b4", {}),
                  (f"ours, alpha_T = {result['alpha_T_steel']:g} 1/K (steel)", result["nodes_steel"], "s", "#ff7f0e", {}),
                  ("paper (text of Figures 10-11)", result["paper"], "X", "black", PAPER_STYLE))
        for k, (label, data, marker, color, style) in enumerate(series):
            v = np.array([data[n][field][j] for n in nodes for j in range(3)])
            xs = x + (k - 1) * 0.18
            kw = dict(style) if style else {"marker": marker, "ms": 7, "linestyle": "none", "color": color}
            a.plot(xs[v >= 0], np.abs(v[v >= 0]), label=label, **kw)
            a.plot(xs[v < 0], np.abs(v[v < 0]), **{**kw, "mfc": "none", "mec": kw.get("color", "black")})
        a.set_yscale("log")
        a.set_xticks(x)
        a.set_xticklabels(labels, fontsize=8)
        a.set_ylabel(f"|steady value| ({unit})")
        a.grid(True, alpha=0.3, which="major", axis="y")
        if row == 0:
            a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
            a.set_title(FIGURES[name][1] + "\nmagnitudes; hollow marker: negative value", fontsize=10)
    return _save(plt, fig, out / name)
