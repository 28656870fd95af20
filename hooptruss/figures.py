"""PNG equivalents of the paper's Figures 8-18 (matplotlib, Agg, deterministic bytes).

:func:`compute_series` runs what the pictures need, cheaply, with the in-process
master: the long thermal scenario (``examples/paper/thermal_transient.toml``,
4000 s, hub held: beam temperatures, nodal displacements and rotations, modal
coordinates; Figures 8-12 and the uncoupled curve of Figure 15), the paper's
controlled 10 s run (``examples/paper/paper.toml``: attitude, body rate, the outer
loop's rate command ``controller.w_cmd``, control torque; Figures 16-18) and the
monolithic reference without control over 600 s, physical and ``external_torque``
(Figure 14 and the coupled curves of Figure 15). :func:`plot_all` draws them
(:mod:`hooptruss.figures_paper`); :func:`write_figures` does both and returns the
files by reproduce section, which ``cosim reproduce --figures DIR`` embeds in the
markdown report beside each section. Figures drawn from a section's own results
(Table 2's frequencies, the steady deformation against the paper's text, the
coupling study's error against cost) are written by that section's ``figures``
function from its JSON. :data:`FIGURES` names every file with its caption.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from components.structure.geometry import BEAM_CLASSES
from components.thermal import Thermal, paper_class_betas

from .figure_registry import (FIGURES, JSON_FIGURES, PAPER_FIGURES, SERIES_FIGURES, caption, new_figure,
                              save_figure)
from .figures_json import plot_frequencies, plot_steady_deformation
from .truss_view import NAMED_NODES

__all__ = ["compute_series", "plot_all", "write_figures", "plot_coupling_pareto", "plot_frequencies",
           "plot_steady_deformation", "FIGURES", "SERIES_FIGURES", "JSON_FIGURES", "PAPER_FIGURES", "caption",
           "DEFAULT_DIR"]

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DIR = ROOT / "docs" / "figures"
THERMAL_TRANSIENT = ROOT / "examples" / "paper" / "thermal_transient.toml"
#: The node whose coupled and uncoupled responses Figure 15 compares.
FIGURE15_NODE = 25

_fig, _save = new_figure, save_figure


def _run(system: Any) -> Any:
    ex = system.build(master="inprocess")
    ex.start()
    try:
        return ex.run()
    finally:
        ex.terminate()


def _vec(res: Any, port: str, n: int) -> np.ndarray:
    return np.column_stack([res.column(f"{port}[{i + 1}]") for i in range(n)])


def compute_series(thermal_stop: float | None = None, attitude_stop: float = 10.0,
                   figure14_stop: float = 600.0) -> dict[str, Any]:
    """Time series for the figures (plain arrays, a function of the code alone).

    Parameters
    ----------
    thermal_stop : float, optional
        Stop time of the thermal scenario (default: the file's, 4000 s).
    attitude_stop : float
        Stop time of the controlled and uncontrolled runs (s).
    figure14_stop : float
        Stop time of the monolithic-reference runs of Figures 14 and 15, physical and
        ``external_torque`` (s).

    Returns
    -------
    dict
        ``thermal`` (``t``, class ``mean`` and ``pert`` temperatures, ``steady_mean``,
        ``betas``, ``nodes = {node: {"u_um", "rot_mdeg"}}``, ``eta``), ``controlled``
        (``t``, ``euler_deg``, ``w_deg_s``, ``w_cmd_deg_s``, ``Tc``, ``limit``),
        ``uncontrolled`` (the same without control; ``physical`` and
        ``external_torque``: ``t``, ``euler_deg``, ``node`` = Figure 15's node's
        ``u_um``, ``rot_mdeg``).
    """
    from cosim.system.system import System

    from .paper import paper_system

    th = System.from_toml(THERMAL_TRANSIENT)
    if thermal_stop is not None:
        th.stop_time = thermal_stop
    nodes = [n for n in NAMED_NODES]
    th.record = ["thermal.T_mean", "thermal.T_y", "thermal.T_z", "structure.eta", "structure.u_nodes",
                 "structure.rot_nodes"]
    r = _run(th)
    comp = Thermal()
    comp.initialize(0.0)
    cls = comp.truss().beam_class
    tm = _vec(r, "thermal.T_mean", cls.size)
    tp = np.hypot(_vec(r, "thermal.T_y", cls.size), _vec(r, "thermal.T_z", cls.size))
    u = _vec(r, "structure.u_nodes", 3 * comp.truss().n_nodes)
    rot = _vec(r, "structure.rot_nodes", 3 * comp.truss().n_nodes)
    k_eta = sum(1 for c in r.columns if c.startswith("structure.eta["))
    tube = comp.tube()
    betas = paper_class_betas(60.0)
    out: dict[str, Any] = {
        "thermal": {
            "t": r.time,
            "mean": np.column_stack([tm[:, cls == k].mean(axis=1) for k in range(len(BEAM_CLASSES))]),
            "pert": np.column_stack([tp[:, cls == k].mean(axis=1) for k in range(len(BEAM_CLASSES))]),
            "steady_mean": np.array([float(tube.steady_mean(betas[c])) for c in BEAM_CLASSES]),
            "betas": [betas[c] for c in BEAM_CLASSES],
            "nodes": {n: {"u_um": 1e6 * u[:, 3 * (n - 1):3 * n],
                          "rot_mdeg": 1e3 * np.degrees(rot[:, 3 * (n - 1):3 * n])} for n in nodes},
            "eta": _vec(r, "structure.eta", k_eta),
        }
    }
    for key, ctrl in (("controlled", "SlidingModeController"), ("uncontrolled", None)):
        s = paper_system(stop_time=attitude_stop, controller=ctrl, record_every=10)
        rec = ["attitude.euler", "attitude.w"] + (["controller.Tc", "controller.w_cmd"] if ctrl else [])
        s.record = rec
        r = _run(s)
        d = {"t": r.time, "euler_deg": np.degrees(_vec(r, "attitude.euler", 3)),
             "w_deg_s": np.degrees(_vec(r, "attitude.w", 3))}
        if ctrl:
            d["Tc"] = _vec(r, "controller.Tc", 3)
            d["w_cmd_deg_s"] = np.degrees(_vec(r, "controller.w_cmd", 3))
            d["limit"] = 0.03
            d["switching"] = "sat"
        out[key] = d
    # Figures 14-15 over the paper's 600 s: the physical model beside the external_torque reading
    from .reference import run_reference

    for key, tm in (("physical", "physical"), ("external_torque", "external_torque")):
        ref = run_reference(figure14_stop, None, attitude={"torque_model": tm}, structure={"torque_model": tm},
                            t_segment=figure14_stop / 600.0, nodes=(FIGURE15_NODE,))
        un, rn = ref.nodes[FIGURE15_NODE]
        out["uncontrolled"][key] = {"t": ref.t, "euler_deg": np.degrees(ref.euler),
                                    "node": {"u_um": 1e6 * un, "rot_mdeg": 1e3 * np.degrees(rn)}}
    out["uncontrolled"]["node_number"] = FIGURE15_NODE
    return out


def plot_all(series: dict[str, Any], out_dir: str | Path) -> dict[str, list[Path]]:
    """Draw every figure of :data:`SERIES_FIGURES` from ``series``; returns ``{section: [paths]}``."""
    from .figures_paper import plot_series

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = plot_series(series, out)
    by_section: dict[str, list[Path]] = {}
    for name in SERIES_FIGURES:
        by_section.setdefault(FIGURES[name][0], []).append(paths[name])
    return by_section


#: Line colours and markers of the coupling labels (fixed, so a label looks the same in every figure).
_LABEL_STYLE = {
    "gauss-seidel": ("#1f77b4", "o"), "jacobi": ("#ff7f0e", "s"), "gauss-seidel+linear": ("#2ca02c", "^"),
    "implicit+aitken": ("#d62728", "v"), "implicit+iqn-ils": ("#9467bd", "D"),
    "implicit+iqn-ils+waveform": ("#8c564b", "P"), "step-control": ("#e377c2", "*"),
}


def plot_coupling_pareto(result: dict[str, Any], out_dir: str | Path = DEFAULT_DIR) -> Path:
    """Error against cost for every label and macro step of the ``coupling`` section (Pareto style).

    x: do_step calls per simulated second (the cost, the same with FMUs); y: the
    slew's error against the monolithic reference (the largest relative error of
    attitude, rates, modal coordinates and wheel momenta). A run that failed or
    whose error exceeds 1 is drawn at the top edge with an open marker. The top
    axis reads the cost of an explicit scheme (one call per member and step) as its
    macro step.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = "coupling_pareto.png"
    plt, fig, ax = _fig(1, 1, 4.6)
    fig.set_size_inches(9.0, 4.6)
    a = ax[0, 0]
    ceiling = 1.0
    members = None
    for label, rows in result["sweep"].items():
        color, marker = _LABEL_STYLE.get(label, ("0.3", "o"))
        pts = [(r["calls_per_s"], r["error"], r["h"]) for r in rows["slew"]]
        good = [(x, y) for x, y, _ in pts if y is not None and y <= ceiling]
        bad = [x for x, y, _ in pts if y is None or y > ceiling]
        if good:
            xs, ys = zip(*sorted(good))
            a.plot(xs, ys, "-", color=color, marker=marker, ms=5, lw=1.2, label=label)
        else:
            a.plot([], [], "-", color=color, marker=marker, ms=5, lw=1.2, label=label)
        if bad:
            a.plot(bad, [ceiling] * len(bad), linestyle="none", marker=marker, ms=6, mfc="none", color=color)
        if label in ("gauss-seidel", "jacobi") and members is None:
            members = rows["slew"][0]["calls_per_s"] * rows["slew"][0]["h"]
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlabel("cost: do_step calls of all members per simulated second (1/s)")
    a.set_ylabel("largest relative error vs monolithic reference (1)")
    a.axhline(ceiling, color="0.6", lw=0.8, ls="--")
    a.annotate("failed, or error above 1", xy=(0.01, ceiling), xycoords=("axes fraction", "data"),
               xytext=(0, -11), textcoords="offset points", fontsize=7, color="0.4")
    a.grid(True, which="both", alpha=0.25)
    if members:
        top = a.secondary_xaxis("top", functions=(lambda x: members / np.maximum(x, 1e-30),
                                                  lambda h: members / np.maximum(h, 1e-30)))
        top.set_xlabel("macro step of an explicit scheme (s)")
    a.set_title("Slew: error against cost, every algorithm and macro step",
                fontsize=10)
    a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, title="algorithm",
             title_fontsize=8)
    return _save(plt, fig, out / name)


def write_figures(out_dir: str | Path = DEFAULT_DIR, **kw: Any) -> dict[str, list[Path]]:
    """Compute the series (:func:`compute_series`, keywords passed on) and write every figure."""
    return plot_all(compute_series(**kw), out_dir)

