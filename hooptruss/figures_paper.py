"""The figures drawn from :func:`hooptruss.figures.compute_series`, numbered as the paper numbers them.

One function per figure group; :func:`plot_series` draws them all. The paper's values are
drawn where its text gives them, as marked points
(:data:`hooptruss.figure_registry.PAPER_STYLE`) with a legend entry starting "paper":
Table 5 on Figure 16, Table 6 on Figure 17 and on the body rate beside it, the 0.03 N m
torque bound on Figure 18. The steady deformations the text gives for nodes 5 and 9 are
centimetres, four decades above ours at Table 4's ``alpha_T``: they are printed in the
titles of Figures 10-11 and drawn on log axes in the vibration section's own figure
(:func:`hooptruss.figures.plot_steady_deformation`). Axes carry units; small quantities
are scaled (µm, mdeg, µN m) rather than given an offset.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from components.structure.geometry import BEAM_CLASSES

from .figure_registry import FIGURES, PAPER_STYLE, new_figure, rgb, save_figure
from .reproduce.attitude import PAPER as ATTITUDE_PAPER
from .reproduce.vibration import PAPER as VIBRATION_PAPER
from .truss_view import AXIS_COLORS, CLASS_COLORS

__all__ = ["plot_series", "NODE_FIGURES"]

#: Figures 10-12: file name by node (our numbering; docs/reproduction.md compares it with the paper's).
NODE_FIGURES = {5: "fig10_node5_response.png", 9: "fig11_node9_response.png", 25: "fig12_node25_response.png"}
_AX = ("roll", "pitch", "yaw")
_OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}


def _plain(a: Any) -> None:
    a.ticklabel_format(axis="y", useOffset=False, style="plain")


def _temperatures(th: dict[str, Any], out: Path) -> dict[str, Path]:
    paths = {}
    for name, key, ylabel in (("fig08_mean_temperature.png", "mean", "average temperature (K)"),
                              ("fig09_perturbation_temperature.png", "pert", "perturbation temperature (K)")):
        plt, fig, ax = new_figure(width=9.0)
        a = ax[0, 0]
        for k, cname in enumerate(BEAM_CLASSES):
            a.plot(th["t"], th[key][:, k], color=rgb(CLASS_COLORS[k]), lw=1.6,
                   label=f"{cname} (beta {th['betas'][k]:g} deg)")
            if key == "mean":
                a.axhline(th["steady_mean"][k], color=rgb(CLASS_COLORS[k]), lw=0.8, ls="--")
        if key == "pert":
            a.set_xscale("symlog", linthresh=100.0)
        a.set_xlabel("time after eclipse exit (s)")
        a.set_ylabel(ylabel)
        a.set_title(FIGURES[name][1] + ("; dashed: closed-form steady state" if key == "mean" else "")
                    + "\n(the paper gives no temperature values)", fontsize=10)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, **_OUTSIDE)
        paths[name] = save_figure(plt, fig, out / name)
    return paths


def _paper_steady(node: int) -> str:
    p = VIBRATION_PAPER.get(str(node))
    if not p:
        return "the paper's text gives no values for this node"
    d = ", ".join(f"{x:g}" for x in p["displacement_m"])
    r = ", ".join(f"{x:g}" for x in p["rotation_deg"])
    return f"paper's steady values (text): {d} m; {r} deg (centimetres: off these axes)"


def _node_panels(a_u: Any, a_r: Any, t: np.ndarray, node: dict[str, np.ndarray], style: str = "-",
                 label: str = "", lw: float = 1.4) -> None:
    for j in range(3):
        a_u.plot(t, node["u_um"][:, j], style, color=rgb(AXIS_COLORS[j]), lw=lw, label=f"{'xyz'[j]}{label}")
        a_r.plot(t, node["rot_mdeg"][:, j], style, color=rgb(AXIS_COLORS[j]), lw=lw,
                 label=f"theta {'xyz'[j]}{label}")


def _nodes(th: dict[str, Any], out: Path) -> dict[str, Path]:
    paths = {}
    for n, name in NODE_FIGURES.items():
        plt, fig, ax = new_figure(2, 1, 2.5)
        _node_panels(ax[0, 0], ax[1, 0], th["t"], th["nodes"][n])
        ax[0, 0].set_ylabel("displacement (µm)")
        ax[1, 0].set_ylabel("rotation (mdeg)")
        for a in ax[:, 0]:
            a.grid(True, alpha=0.3)
            _plain(a)
            a.legend(fontsize=8, **_OUTSIDE)
        ax[0, 0].set_title(f"{FIGURES[name][1]}, antenna frame, alpha_T = 1e-8 1/K, hub held\n"
                           f"{_paper_steady(n)}", fontsize=9)
        ax[1, 0].set_xlabel("time after eclipse exit (s)")
        paths[name] = save_figure(plt, fig, out / name)
    return paths


def _modal(th: dict[str, Any], out: Path) -> dict[str, Path]:
    name = "modal_coordinates.png"
    plt, fig, ax = new_figure()
    a = ax[0, 0]
    for j in range(th["eta"].shape[1]):
        a.plot(th["t"], 1e6 * th["eta"][:, j], lw=1.2, label=f"eta {j + 1}")
    a.set_xlabel("time after eclipse exit (s)")
    a.set_ylabel("modal coordinate (1e-6 kg^0.5 m)")
    a.set_title(FIGURES[name][1], fontsize=10)
    a.grid(True, alpha=0.3)
    _plain(a)
    a.legend(fontsize=8, **_OUTSIDE)
    return {name: save_figure(plt, fig, out / name)}


def _figure14(unc: dict[str, Any], out: Path) -> dict[str, Path]:
    # |attitude| on a log scale, 600 s, the physical model (bounded: momentum conserved)
    # beside the external_torque reading (the thermal modal force as an external torque: t^2)
    name = "fig14_uncontrolled_attitude.png"
    plt, fig, ax = new_figure(3, 1, 1.9, width=10.5)
    for j in range(3):
        a = ax[j, 0]
        for key, style, label in (("physical", "-", "physical (momentum conserved)"),
                                  ("external_torque", "--", "external_torque (D = -delta^T Phi^T P)")):
            d = unc[key]
            a.semilogy(d["t"][1:], np.abs(d["euler_deg"][1:, j]) + 1e-30, style, color=rgb(AXIS_COLORS[j]),
                       lw=1.3, label=label)
        a.set_ylabel(f"|{_AX[j]}| (deg)")
        a.grid(True, alpha=0.3, which="both")
    ax[0, 0].plot([], [], " ", label="rigid body (delta = 0): 0 throughout")
    ax[0, 0].legend(fontsize=8, **_OUTSIDE)
    ax[0, 0].set_title(FIGURES[name][1] + f"\n{unc['physical']['t'][-1]:g} s; the paper gives no values: "
                       "its coupled curve diverges, its rigid body stays at 0", fontsize=9)
    ax[-1, 0].set_xlabel("time (s)")
    return {name: save_figure(plt, fig, out / name)}


def _figure15(unc: dict[str, Any], th: dict[str, Any], out: Path) -> dict[str, Path]:
    # node 25, coupled (the attitude free, both readings) against uncoupled (hub held)
    name = "fig15_node25_coupled.png"
    n = unc["node_number"]
    t_end = min(unc["physical"]["t"][-1], th["t"][-1])
    keep = th["t"] <= t_end + 1e-9
    uncoupled = {k: v[keep] for k, v in th["nodes"][n].items()}
    plt, fig, ax = new_figure(2, 2, 2.6, width=11.0)
    _node_panels(ax[0, 0], ax[0, 1], th["t"][keep], uncoupled, "-", ", uncoupled", lw=2.2)
    for key, style, tag in (("physical", "--", ", coupled"), ("external_torque", ":", ", coupled as written")):
        d = unc[key]
        m = d["t"] <= t_end + 1e-9
        _node_panels(ax[0, 0], ax[0, 1], d["t"][m], {k: v[m] for k, v in d["node"].items()}, style, tag, lw=1.3)
    d = unc["physical"]
    m = d["t"] <= t_end + 1e-9
    for col, (field, unit) in enumerate((("u_um", "nm"), ("rot_mdeg", "µdeg"))):
        a = ax[1, col]
        for j in range(3):
            base = np.interp(d["t"][m], th["t"][keep], uncoupled[field][:, j])
            a.plot(d["t"][m], 1e3 * (d["node"][field][m, j] - base), "--", color=rgb(AXIS_COLORS[j]), lw=1.2,
                   label=f"{'theta ' if col else ''}{'xyz'[j]}")
        a.set_ylabel(f"coupled (physical) - uncoupled\n({unit})")
        a.set_xlabel("time (s)")
        a.legend(fontsize=7, **_OUTSIDE)
    ax[0, 0].set_ylabel("displacement (µm)")
    ax[0, 1].set_ylabel("rotation (mdeg)")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
        _plain(a)
    for a in ax[0, :]:
        a.legend(fontsize=7, **_OUTSIDE)
    fig.suptitle(f"{FIGURES[name][1]}\nsolid: uncoupled (hub held, co-simulation); dashed: coupled, physical; "
                 "dotted: coupled, external_torque (monolithic reference, no control)", fontsize=9)
    return {name: save_figure(plt, fig, out / name)}


def _paper_points(a: Any, table: dict[str, list[float]], j: int, label: str) -> None:
    ts = np.array([float(t) for t in table])
    vs = np.array([v[j] for v in table.values()])
    a.plot(ts, vs, label=label, **PAPER_STYLE)


def _log_limits(a: Any, ours: np.ndarray, table: dict[str, list[float]] | None, j: int) -> None:
    # decades from a tenth of our smallest value after the start-up to ten times the largest point
    vals = [x for x in ours if x > 0] + ([v[j] for v in table.values()] if table else [])
    if vals:
        a.set_ylim(10.0 ** np.floor(np.log10(min(vals)) - 0.5), 10.0 ** np.ceil(np.log10(max(vals)) + 0.5))


def _log_axes(t: np.ndarray, values: np.ndarray, unit: str, table: dict[str, list[float]], table_label: str,
              title: str, name: str, out: Path) -> Path:
    plt, fig, ax = new_figure(3, 1, 1.9, width=9.5)
    for j in range(3):
        a = ax[j, 0]
        v = np.abs(values[:, j])
        a.semilogy(t[v > 0], v[v > 0], color=rgb(AXIS_COLORS[j]), lw=1.3, label=f"ours, |{_AX[j]}|")
        _paper_points(a, table, j, table_label)
        _log_limits(a, v[t >= 0.05 * t[-1]], table, j)
        a.set_ylabel(f"|{_AX[j]}| ({unit})")
        a.grid(True, alpha=0.3, which="both")
        a.legend(fontsize=7, **_OUTSIDE)
    ax[0, 0].set_title(title, fontsize=9)
    ax[-1, 0].set_xlabel("time (s)")
    return save_figure(plt, fig, out / name)


def _controlled(d: dict[str, Any], out: Path) -> dict[str, Path]:
    law = f"double-loop SMC, boundary layer sat(s_n/1e-4) ('{d['switching']}'), 1 kHz; theta_c = 0"
    t5 = ATTITUDE_PAPER["angle_bias_deg"]
    t6 = ATTITUDE_PAPER["rate_bias_deg_s"]
    paths = {}
    name = "fig16_controlled_attitude.png"
    paths[name] = _log_axes(d["t"], d["euler_deg"], "deg", t5, "paper, Table 5 (1 s row = the text's biases)",
                            f"{FIGURES[name][1]}\n{law}: the attitude is the error", name, out)
    name = "fig17_rate_command.png"
    paths[name] = _log_axes(d["t"], d["w_cmd_deg_s"], "deg/s", t6, "paper, Table 6 (angular-velocity biases)",
                            f"{FIGURES[name][1]}\n{law}; controller.w_cmd, eq. (31)", name, out)
    name = "body_rate.png"
    paths[name] = _log_axes(d["t"], d["w_deg_s"], "deg/s", t6, "paper, Table 6 (angular-velocity biases)",
                            f"{FIGURES[name][1]}\n{law}; attitude.w", name, out)

    # Figure 18: control torque per axis (µN m), and all axes on a log scale against the wheel limit
    name = "fig18_control_torque.png"
    plt, fig, ax = new_figure(4, 1, 1.7)
    for j in range(3):
        a = ax[j, 0]
        a.plot(d["t"], 1e6 * d["Tc"][:, j], color=rgb(AXIS_COLORS[j]), lw=1.3)
        a.set_ylabel(f"Tc {'xyz'[j]} (µN m)")
        a.grid(True, alpha=0.3)
        _plain(a)
    a = ax[3, 0]
    late = d["t"] >= 0.05 * d["t"][-1]
    for j in range(3):
        v = np.abs(d["Tc"][:, j])
        a.semilogy(d["t"][v > 0], v[v > 0], color=rgb(AXIS_COLORS[j]), lw=1.0, label=f"|Tc {'xyz'[j]}|")
    a.axhline(d["limit"], color="black", ls="--", lw=1.0)
    a.plot([0.5 * d["t"][-1]], [d["limit"]], label=f"paper: |Tc| within {d['limit']:g} N m", **PAPER_STYLE)
    _log_limits(a, np.abs(d["Tc"][late]).ravel(), {"limit": [d["limit"]] * 3}, 0)
    a.set_ylabel("|Tc| (N m)")
    a.grid(True, alpha=0.3, which="both")
    a.legend(fontsize=7, loc="upper right", bbox_to_anchor=(1.0, 0.9), ncol=2)
    ax[0, 0].set_title(f"{FIGURES[name][1]}\n{law}", fontsize=9)
    ax[-1, 0].set_xlabel("time (s)")
    paths[name] = save_figure(plt, fig, out / name)
    return paths


def plot_series(series: dict[str, Any], out: Path) -> dict[str, Path]:
    """Draw every series figure into ``out``; returns ``{file name: path}``."""
    th = series["thermal"]
    paths: dict[str, Path] = {}
    paths.update(_temperatures(th, out))
    paths.update(_nodes(th, out))
    paths.update(_modal(th, out))
    paths.update(_figure14(series["uncontrolled"], out))
    paths.update(_figure15(series["uncontrolled"], th, out))
    paths.update(_controlled(series["controlled"], out))
    return paths
