"""PNG equivalents of the paper's Figures 8-18 (matplotlib, Agg, deterministic bytes).

:func:`compute_series` runs what the pictures need, cheaply, with the in-process
master: the long thermal scenario (``examples/paper/thermal_transient.toml``,
4000 s: beam temperatures, nodal displacements, modal coordinates; Figures
8-13), the paper's controlled 10 s run (``examples/paper/paper.toml``: attitude
error, rates, control torque; Figures 15-18) and the same system without the
controller (Figure 14). :func:`plot_all` draws them; :func:`write_figures`
does both and returns the files by reproduce section, which
``cosim reproduce --figures DIR`` embeds in the markdown report beside each
section. Figures drawn from a section's own results (the coupling study's
error against cost, :func:`plot_coupling_pareto`) are written by that section's
``figures`` function from its JSON.

Figures are written at a fixed size and dpi with no ``Software`` metadata, so
the same data give the same bytes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from components.structure.geometry import BEAM_CLASSES
from components.thermal import Thermal, paper_class_betas

from .truss_view import AXIS_COLORS, CLASS_COLORS, NAMED_NODES

__all__ = ["compute_series", "plot_all", "write_figures", "plot_coupling_pareto", "FIGURES", "SERIES_FIGURES", "DEFAULT_DIR"]

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DIR = ROOT / "docs" / "figures"
THERMAL_TRANSIENT = ROOT / "examples" / "paper" / "thermal_transient.toml"

#: file name -> (reproduce section, caption: the paper's figure it stands for)
FIGURES: dict[str, tuple[str, str]] = {
    "fig08_mean_temperature.png": ("thermal", "Figure 8: mean temperature of each beam class (K)"),
    "fig09_perturbation_temperature.png": ("thermal", "Figure 9: perturbation temperature of each beam class (K)"),
    "fig10_12_node_displacement.png": ("vibration", "Figures 10-12: displacement of nodes 5, 9, 25 (mm)"),
    "fig13_modal_coordinates.png": ("vibration", "Figure 13: modal coordinates (vibration)"),
    "fig14_uncontrolled_attitude.png": ("uncontrolled", "Figure 14: attitude of the uncontrolled spacecraft (deg)"),
    "fig15_16_controlled_attitude.png": ("controlled", "Figures 15-16: attitude error under control (deg)"),
    "fig17_angular_rate.png": ("controlled", "Figure 17: angular rate under control (deg/s)"),
    "fig18_control_torque.png": ("controlled", "Figure 18: control torque (N m)"),
    "coupling_pareto.png": ("coupling", "Coupling: error against the monolithic reference and cost, every "
                                        "algorithm and macro step (slew)"),
}
#: The figures :func:`plot_all` draws from :func:`compute_series` (the others come from a section's JSON).
SERIES_FIGURES = [name for name in FIGURES if not name.startswith("coupling_")]

_AX = ("roll", "pitch", "yaw")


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
        Stop time of the monolithic-reference runs of Figure 14, physical and
        ``paper_as_written`` (s).
    """
    from cosim.system.system import System

    from .paper import paper_system

    th = System.from_toml(THERMAL_TRANSIENT)
    if thermal_stop is not None:
        th.stop_time = thermal_stop
    nodes = [n for n in NAMED_NODES]
    th.record = ["thermal.T_mean", "thermal.T_y", "thermal.T_z", "structure.eta", "structure.u_nodes"]
    r = _run(th)
    comp = Thermal()
    comp.initialize(0.0)
    cls = comp.truss().beam_class
    tm = _vec(r, "thermal.T_mean", cls.size)
    tp = np.hypot(_vec(r, "thermal.T_y", cls.size), _vec(r, "thermal.T_z", cls.size))
    u = _vec(r, "structure.u_nodes", 3 * comp.truss().n_nodes)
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
            "nodes": {n: 1e3 * u[:, 3 * (n - 1):3 * n] for n in nodes},
            "eta": _vec(r, "structure.eta", k_eta),
        }
    }
    for key, ctrl in (("controlled", "SlidingModeController"), ("uncontrolled", None)):
        s = paper_system(stop_time=attitude_stop, controller=ctrl, record_every=10)
        rec = ["attitude.euler", "attitude.w"] + (["controller.Tc"] if ctrl else [])
        s.record = rec
        r = _run(s)
        d = {"t": r.time, "euler_deg": np.degrees(_vec(r, "attitude.euler", 3)),
             "w_deg_s": np.degrees(_vec(r, "attitude.w", 3))}
        if ctrl:
            d["Tc"] = _vec(r, "controller.Tc", 3)
            d["limit"] = 0.03
        out[key] = d
    # Figure 14 over the paper's 600 s: the physical model beside the paper_as_written reading
    from .reference import run_reference

    for key, tm in (("physical", "physical"), ("paper_as_written", "paper_as_written")):
        ref = run_reference(figure14_stop, None, attitude={"torque_model": tm}, structure={"torque_model": tm},
                            t_segment=figure14_stop / 600.0)
        out["uncontrolled"][key] = {"t": ref.t, "euler_deg": np.degrees(ref.euler)}
    return out


def _fig(nrows: int = 1, ncols: int = 1, height: float = 4.0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "cosim"
    fig, axes = plt.subplots(nrows, ncols, figsize=(8.0, height * nrows), dpi=110, squeeze=False)
    return plt, fig, axes


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return path


def _c(rgb) -> tuple:
    return tuple(float(x) / 255.0 for x in rgb)


def plot_all(series: dict[str, Any], out_dir: str | Path) -> dict[str, list[Path]]:
    """Draw every figure of :data:`FIGURES` from ``series``; returns ``{section: [paths]}``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    th = series["thermal"]
    paths: dict[str, Path] = {}

    # Figures 8-9: class temperatures
    for name, key, ylabel in (("fig08_mean_temperature.png", "mean", "mean temperature (K)"),
                              ("fig09_perturbation_temperature.png", "pert", "perturbation temperature (K)")):
        plt, fig, ax = _fig()
        a = ax[0, 0]
        for k, cname in enumerate(BEAM_CLASSES):
            a.plot(th["t"], th[key][:, k], color=_c(CLASS_COLORS[k]), lw=1.6,
                   label=f"{cname} (beta {th['betas'][k]:g} deg)")
            if key == "mean":
                a.axhline(th["steady_mean"][k], color=_c(CLASS_COLORS[k]), lw=0.8, ls="--")
        if key == "pert":
            a.set_xscale("symlog", linthresh=100.0)
        a.set_xlabel("time after eclipse exit (s)")
        a.set_ylabel(ylabel)
        a.set_title(FIGURES[name][1] + ("; dashed: closed-form steady state" if key == "mean" else ""), fontsize=10)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
        paths[name] = _save(plt, fig, out / name)

    # Figures 10-12: nodal displacement
    nodes = th["nodes"]
    plt, fig, ax = _fig(len(nodes), 1, 2.4)
    for i, (n, u) in enumerate(nodes.items()):
        a = ax[i, 0]
        for j in range(3):
            a.plot(th["t"], u[:, j], color=_c(AXIS_COLORS[j]), lw=1.3, label="xyz"[j])
        a.set_ylabel(f"node {n} (mm)")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="right")
    ax[0, 0].set_title(FIGURES["fig10_12_node_displacement.png"][1] + ", alpha_T = 1e-8 1/K", fontsize=10)
    ax[-1, 0].set_xlabel("time (s)")
    paths["fig10_12_node_displacement.png"] = _save(plt, fig, out / "fig10_12_node_displacement.png")

    # Figure 13: modal coordinates
    plt, fig, ax = _fig()
    a = ax[0, 0]
    for j in range(th["eta"].shape[1]):
        a.plot(th["t"], th["eta"][:, j], lw=1.2, label=f"eta {j + 1}")
    a.set_xlabel("time (s)")
    a.set_ylabel("modal coordinate (kg^0.5 m)")
    a.set_title(FIGURES["fig13_modal_coordinates.png"][1], fontsize=10)
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    paths["fig13_modal_coordinates.png"] = _save(plt, fig, out / "fig13_modal_coordinates.png")

    # Figures 14-17: attitude and rates, one panel per axis (their scales differ by decades)
    # Figure 14: |attitude| on a log scale, 600 s, the physical model (bounded: momentum conserved)
    # beside the paper_as_written reading (the thermal modal force as an external torque: t^2)
    name = "fig14_uncontrolled_attitude.png"
    plt, fig, ax = _fig(3, 1, 1.9)
    for j in range(3):
        a = ax[j, 0]
        for key, style, label in (("physical", "-", "physical (momentum conserved)"),
                                  ("paper_as_written", "--", "paper_as_written (D = -delta^T Phi^T P)")):
            d = series["uncontrolled"][key]
            a.semilogy(d["t"][1:], np.abs(d["euler_deg"][1:, j]) + 1e-30, style, color=_c(AXIS_COLORS[j]),
                       lw=1.3, label=label)
        a.set_ylabel(f"|{_AX[j]}| (deg)")
        a.grid(True, alpha=0.3, which="both")
    ax[0, 0].legend(fontsize=8, loc="lower right")
    ax[0, 0].set_title(FIGURES[name][1] + f", {series['uncontrolled']['physical']['t'][-1]:g} s: bounded, "
                       "and the paper's divergence", fontsize=10)
    ax[-1, 0].set_xlabel("time (s)")
    paths[name] = _save(plt, fig, out / name)

    for name, key, field, unit in (("fig15_16_controlled_attitude.png", "controlled", "euler_deg", "deg"),
                                   ("fig17_angular_rate.png", "controlled", "w_deg_s", "deg/s")):
        d = series[key]
        plt, fig, ax = _fig(3, 1, 1.9)
        for j in range(3):
            a = ax[j, 0]
            a.plot(d["t"], d[field][:, j], color=_c(AXIS_COLORS[j]), lw=1.3)
            a.set_ylabel(f"{_AX[j]} ({unit})")
            a.grid(True, alpha=0.3)
        ax[0, 0].set_title(FIGURES[name][1], fontsize=10)
        ax[-1, 0].set_xlabel("time (s)")
        paths[name] = _save(plt, fig, out / name)

    # Figure 18: control torque per axis, and all axes against the wheel limit
    d = series["controlled"]
    plt, fig, ax = _fig(4, 1, 1.7)
    for j in range(3):
        a = ax[j, 0]
        a.plot(d["t"], d["Tc"][:, j], color=_c(AXIS_COLORS[j]), lw=1.3)
        a.set_ylabel(f"Tc {'xyz'[j]} (N m)")
        a.grid(True, alpha=0.3)
    a = ax[3, 0]
    for j in range(3):
        a.plot(d["t"], d["Tc"][:, j], color=_c(AXIS_COLORS[j]), lw=1.0)
    a.axhline(d["limit"], color="0.5", ls="--", lw=1.0)
    a.axhline(-d["limit"], color="0.5", ls="--", lw=1.0)
    a.set_ylabel("vs limit (N m)")
    a.grid(True, alpha=0.3)
    ax[0, 0].set_title(FIGURES["fig18_control_torque.png"][1] + f"; dashed: wheel limit +-{d['limit']:g} N m",
                       fontsize=10)
    ax[-1, 0].set_xlabel("time (s)")
    paths["fig18_control_torque.png"] = _save(plt, fig, out / "fig18_control_torque.png")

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


def caption(path: str | Path) -> str:
    """The caption of a figure file (its paper figure)."""
    return FIGURES.get(Path(path).name, ("", Path(path).stem))[1]
