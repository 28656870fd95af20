"""The reproduction's figure files, their captions and sections, and the matplotlib helpers they share.

:data:`FIGURES` names every figure file with the reproduce section it belongs to and its
caption. A caption that starts ``Figure NN:`` stands for the paper's Figure NN; the others
say what they are (ours, no paper figure, or a paper table drawn). Figures are written at
a fixed size and dpi with no ``Software`` metadata, so the same data give the same bytes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["FIGURES", "JSON_FIGURES", "SERIES_FIGURES", "PAPER_FIGURES", "caption", "new_figure", "save_figure",
           "rgb", "PAPER_STYLE"]

#: file name -> (reproduce section, caption)
FIGURES: dict[str, tuple[str, str]] = {
    "table2_frequencies.png": ("modal", "Table 2 (no paper figure): natural frequencies, ours against the "
                                        "paper's Equation (15) and FEA rows"),
    "fig08_mean_temperature.png": ("thermal", "Figure 8: average temperature of each beam class (K)"),
    "fig09_perturbation_temperature.png": ("thermal", "Figure 9: perturbation temperature of each beam class (K)"),
    "fig10_node5_response.png": ("vibration", "Figure 10: displacement (µm) and rotation (mdeg) of node 5"),
    "fig11_node9_response.png": ("vibration", "Figure 11: displacement (µm) and rotation (mdeg) of node 9"),
    "fig12_node25_response.png": ("vibration", "Figure 12: displacement (µm) and rotation (mdeg) of node 25"),
    "steady_deformation_vs_paper.png": ("vibration", "Steady deformation of nodes 5 and 9 against the paper's "
                                                     "text (ours, no paper figure)"),
    "modal_coordinates.png": ("vibration", "Modal coordinates of the thermal transient (ours, no paper figure)"),
    "fig14_uncontrolled_attitude.png": ("uncontrolled", "Figure 14: attitude without control (deg), the physical "
                                                        "model and the external_torque reading"),
    "fig15_node25_coupled.png": ("uncontrolled", "Figure 15: node 25, coupled (attitude free: Figure 14's runs) "
                                                 "against uncoupled (hub held: Figure 12's run)"),
    "fig16_controlled_attitude.png": ("controlled", "Figure 16: attitude under control (deg), paper's Table 5 "
                                                    "overlaid"),
    "fig17_rate_command.png": ("controlled", "Figure 17: angular-velocity commands w_c of the outer loop (deg/s), "
                                             "paper's Table 6 overlaid"),
    "body_rate.png": ("controlled", "Body rate under control (ours, companion of Figure 17; deg/s), paper's "
                                    "Table 6 overlaid"),
    "fig18_control_torque.png": ("controlled", "Figure 18: control torque (µN m), the paper's 0.03 N m bound"),
    "coupling_pareto.png": ("coupling", "Coupling: error against the monolithic reference and cost, every "
                                        "algorithm and macro step (slew)"),
}
#: Figures drawn from a section's JSON by that section's ``figures`` function.
JSON_FIGURES = ("table2_frequencies.png", "steady_deformation_vs_paper.png", "coupling_pareto.png")
#: The figures :func:`hooptruss.figures.plot_all` draws from :func:`hooptruss.figures.compute_series`.
SERIES_FIGURES = [name for name in FIGURES if name not in JSON_FIGURES]
#: The paper's figure numbers that have a figure here (Figure 13 is the paper's control block diagram).
PAPER_FIGURES = (8, 9, 10, 11, 12, 14, 15, 16, 17, 18)
#: Marker style of the paper's values in every figure (legend entry "paper ...").
PAPER_STYLE: dict[str, Any] = {"marker": "X", "ms": 8, "mfc": "black", "mec": "white", "mew": 0.8,
                               "linestyle": "none", "zorder": 5}


def caption(path: str | Path) -> str:
    """The caption of a figure file (its paper figure, or what it is)."""
    return FIGURES.get(Path(path).name, ("", Path(path).stem))[1]


def new_figure(nrows: int = 1, ncols: int = 1, height: float = 4.0, width: float = 8.0):
    """``(pyplot, figure, axes)`` on the Agg backend; ``axes`` is always 2-D."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "cosim"
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height * nrows), dpi=110, squeeze=False)
    return plt, fig, axes


def save_figure(plt: Any, fig: Any, path: Path) -> Path:
    """Lay out, write (fixed dpi, no ``Software`` metadata) and close; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return path


def rgb(c: Any) -> tuple:
    """A 0-255 RGB triple as matplotlib's 0-1 floats."""
    return tuple(float(x) / 255.0 for x in c)
