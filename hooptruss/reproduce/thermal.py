"""`cosim reproduce --only thermal`: beam temperatures under the solar flux shock (Figures 8-9).

Runs the :class:`~components.thermal.Thermal` component in paper mode with the
Table 4 data (beta0 = 60 deg, so the four beam classes see 60, 30, 75 and 15
deg) from the default initial temperature, long enough for every class to
reach its steady state, and prints per class the final mean and perturbation
temperatures beside their closed-form steady states and the 2 % settling
times, then the paper's qualitative statements about Figures 8-9 beside what
the model gives. A finite-volume solution of eq. (17) around the
circumference (:func:`hooptruss.thermal_fd.circumferential_fd`) checks the
two-harmonic reduction over the first hour.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from components.structure.geometry import BEAM_CLASSES
from components.thermal import Thermal, paper_class_betas
from hooptruss.thermal_fd import circumferential_fd

__all__ = ["run", "report", "settling_time", "reaching_time", "T_END_S", "MACRO_STEP_S"]

#: Simulated time (s): more than 12 mean time constants of the slowest (beta = 75 deg) class.
T_END_S = 12000.0
#: Macro step of the run (s).
MACRO_STEP_S = 0.5
#: Settling band: fraction of the total change from the initial value.
SETTLE_FRACTION = 0.02
#: Horizon of the finite-difference comparison (s).
FD_HORIZON_S = 3600.0


def settling_time(t: np.ndarray, y: np.ndarray, fraction: float = SETTLE_FRACTION) -> float:
    """Time after which ``y`` stays within ``fraction`` of its total change of its final value.

    The band is ``fraction * |y[-1] - y[0]|`` around ``y[-1]``; the crossing is
    interpolated linearly between samples. Returns ``t[0]`` if ``y`` never leaves it.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    band = fraction * abs(y[-1] - y[0])
    err = np.abs(y - y[-1]) - band
    out = np.flatnonzero(err > 0.0)
    if out.size == 0:
        return float(t[0])
    i = int(out[-1])
    if i + 1 >= t.size:
        return float(t[-1])
    # err crosses zero between samples i (> 0) and i + 1 (<= 0)
    w = err[i] / (err[i] - err[i + 1])
    return float(t[i] + w * (t[i + 1] - t[i]))


def reaching_time(t: np.ndarray, y: np.ndarray, fraction: float = SETTLE_FRACTION) -> float:
    """First time ``y`` enters the band ``fraction * |y[-1] - y[0]|`` around ``y[-1]`` (interpolated)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    err = np.abs(y - y[-1]) - fraction * abs(y[-1] - y[0])
    inside = np.flatnonzero(err <= 0.0)
    i = int(inside[0])
    if i == 0:
        return float(t[0])
    w = err[i - 1] / (err[i - 1] - err[i])
    return float(t[i - 1] + w * (t[i] - t[i - 1]))


def run(section: str = "thermal") -> dict[str, Any]:
    """Run the thermal analysis; returns the ``thermal`` JSON object.

    Returns
    -------
    dict
        ``T0_K``, ``beta0_deg``, ``t_end_s``, ``macro_step_s``, ``classes``
        (per class: ``name``, ``beta_deg``, ``T_mean_final_K``,
        ``T_pert_final_K``, ``t_settle_pert_s``, ``t_settle_mean_s``, the
        closed-form steady states and time constants, ``T_y_final_K``,
        ``T_z_final_K`` of the class's first beam, ``warms``), ``checks``
        (the paper's statements, each True or False) and ``fd_reference``
        (largest deviation of the two-harmonic model from the
        finite-volume solution of eq. 17).
    """
    comp = Thermal()
    comp.initialize(0.0)
    tube = comp.tube()
    truss = comp.truss()
    cls = truss.beam_class
    first = np.array([int(np.flatnonzero(cls == k)[0]) for k in range(len(BEAM_CLASSES))])
    n = int(round(T_END_S / MACRO_STEP_S))
    t = MACRO_STEP_S * np.arange(n + 1)
    tm = np.empty((n + 1, first.size))
    ty = np.empty_like(tm)
    tz = np.empty_like(tm)
    tm[0], ty[0], tz[0] = comp["T_mean"][first], comp["T_y"][first], comp["T_z"][first]
    for i in range(n):
        comp.step(t[i], MACRO_STEP_S)  # master time from an integer count, not t += h
        tm[i + 1] = comp["T_mean"][first]
        ty[i + 1] = comp["T_y"][first]
        tz[i + 1] = comp["T_z"][first]
    # paper mode: every beam of a class has the same mean and perturbation amplitude
    T_mean_all = comp["T_mean"]
    T_pert_all = np.hypot(comp["T_y"], comp["T_z"])
    spread = max(float(np.ptp(T_mean_all[cls == k])) + float(np.ptp(T_pert_all[cls == k]))
                 for k in range(len(BEAM_CLASSES)))
    tp = np.hypot(ty, tz)
    betas = paper_class_betas(comp["beta0_deg"])
    T0 = float(comp["T0"])
    classes = []
    for j, name in enumerate(BEAM_CLASSES):
        b = betas[name]
        classes.append({
            "name": name,
            "beta_deg": b,
            "T_mean_final_K": float(tm[-1, j]),
            "T_pert_final_K": float(tp[-1, j]),
            "t_settle_pert_s": settling_time(t, tp[:, j]),
            "t_settle_mean_s": settling_time(t, tm[:, j]),
            "t_reach_pert_s": reaching_time(t, tp[:, j]),
            "pert_overshoot_pct": float(100.0 * (tp[:, j].max() / tp[-1, j] - 1.0)),
            "T_mean_ss_analytic_K": float(tube.steady_mean(b)),
            "T_pert_ss_analytic_K": float(tube.steady_pert(b)),
            "tau_mean_s": float(tube.tau_mean(b)),
            "tau_pert_s": float(tube.tau_pert(b)),
            "T_y_final_K": float(ty[-1, j]),
            "T_z_final_K": float(tz[-1, j]),
            "warms": bool(tm[-1, j] > T0),
        })
    by_beta = sorted(classes, key=lambda c: abs(c["beta_deg"]))
    cool = [c["name"] for c in classes if not c["warms"]]
    checks = {
        # the fast response: every perturbation is within 2% of its final value by 100 s ...
        "pert_reaches_2pct_within_100s": all(c["t_reach_pert_s"] <= 100.0 for c in classes),
        # ... and, strictly, stays there (false: see the report on the slow drift)
        "pert_stays_within_2pct_after_100s": all(c["t_settle_pert_s"] <= 100.0 for c in classes),
        "mean_much_slower_than_pert": all(c["t_settle_mean_s"] > 3.0 * c["t_settle_pert_s"]
                                          and c["tau_mean_s"] > 10.0 * c["tau_pert_s"]
                                          for c in classes),
        "lower_beta_higher_T": all(a["T_mean_final_K"] > b["T_mean_final_K"]
                                   and a["T_pert_final_K"] > b["T_pert_final_K"]
                                   for a, b in zip(by_beta, by_beta[1:])),
        "beta75_cools_others_warm": [betas[c] for c in cool] == [75.0],
    }
    # independent check of the two-harmonic reduction (eq. 18) against eq. (17) itself
    m = int(round(FD_HORIZON_S / MACRO_STEP_S))
    bvals = np.array([betas[nm] for nm in BEAM_CLASSES])
    fd = circumferential_fd(t[:m + 1], tube.S0 * np.abs(np.cos(np.radians(bvals))), tube, T0=T0,
                            n_points=128)
    err_mean = np.max(np.abs(tm[:m + 1].T - fd.mean) / fd.mean)
    err_pert = np.max(np.abs(tp[:m + 1].T - fd.pert) / np.abs(fd.pert[:, -1:]))
    return {
        "T0_K": T0,
        "beta0_deg": float(comp["beta0_deg"]),
        "t_end_s": T_END_S,
        "macro_step_s": MACRO_STEP_S,
        "classes": classes,
        "class_spread_K": spread,
        "checks": checks,
        "fd_reference": {
            "n_points": 128,
            "horizon_s": FD_HORIZON_S,
            "max_rel_err_mean": float(err_mean),
            "max_err_pert_over_final": float(err_pert),
        },
    }


def report(section: str, result: dict[str, Any]) -> list[str]:
    """Markdown lines: our thermal results beside the paper's statements of Figures 8-9."""
    yes = {True: "holds", False: "DOES NOT HOLD"}
    cl = result["classes"]
    ck = result["checks"]
    lines = [
        "## Thermal: beam temperatures after eclipse exit (paper Section 3.2, Figures 8-9)",
        "",
        f"Paper mode, Table 4 data, beta0 = {result['beta0_deg']:g} deg, T0 = {result['T0_K']:g} K "
        f"(the paper gives no T0; Figure 8 needs it between the beta = 75 and 60 deg steady states), "
        f"{result['t_end_s']:g} s at {result['macro_step_s']:g} s steps. The paper gives no "
        "temperature values, only the trends below.",
        "",
        "| class | beta (deg) | T_mean final (K) | closed form (K) | T_pert final (K) | "
        "linearised (K) | tau mean / pert (s) | 2% settling mean / pert (s) | trend |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cl:
        lines.append(
            f"| {c['name']} | {c['beta_deg']:g} | {c['T_mean_final_K']:.2f} | "
            f"{c['T_mean_ss_analytic_K']:.2f} | {c['T_pert_final_K']:.3f} | "
            f"{c['T_pert_ss_analytic_K']:.3f} | {c['tau_mean_s']:.0f} / {c['tau_pert_s']:.1f} | "
            f"{c['t_settle_mean_s']:.0f} / {c['t_settle_pert_s']:.1f} | "
            f"{'warms' if c['warms'] else 'cools'} |"
        )
    reach = max(c["t_reach_pert_s"] for c in cl)
    slow = max(cl, key=lambda c: c["t_settle_pert_s"])
    over = max(c["pert_overshoot_pct"] for c in cl)
    ratio = min(c["t_settle_mean_s"] / c["t_settle_pert_s"] for c in cl)
    tau_ratio = min(c["tau_mean_s"] / c["tau_pert_s"] for c in cl)
    order = " > ".join(f"{c['T_mean_final_K']:.1f} K ({c['beta_deg']:g} deg)"
                       for c in sorted(cl, key=lambda c: abs(c["beta_deg"])))
    cool = ", ".join(f"{c['name']} ({c['beta_deg']:g} deg)" for c in cl if not c["warms"]) or "none"
    fd = result["fd_reference"]
    lines += [
        "",
        "| paper (Figures 8-9) | ours | |",
        "|---|---|---|",
        f"| perturbation temperatures are stable within about 100 s | every class within 2% of "
        f"its final value by {reach:.0f} s; then a slow drift of up to {over:.1f}% as the mean "
        f"warms (strict 2% settling: {slow['t_settle_pert_s']:.0f} s, {slow['name']}) | "
        f"{yes[ck['pert_reaches_2pct_within_100s']]} (fast response) |",
        f"| average temperatures respond much more slowly | mean settles {ratio:.1f}x or more later "
        f"than the perturbation; time constants {tau_ratio:.0f}x or more longer | "
        f"{yes[ck['mean_much_slower_than_pert']]} |",
        f"| the smaller beta, the larger the steady temperature | {order} | "
        f"{yes[ck['lower_beta_higher_T']]} |",
        f"| beta = 75 deg: the mean falls (absorbed < emitted); the others rise | cooling: {cool} | "
        f"{yes[ck['beta75_cools_others_warm']]} |",
        "",
        f"Two-harmonic model against the finite-volume solution of eq. (17) "
        f"({fd['n_points']} cells, first {fd['horizon_s']:g} s): mean within "
        f"{100 * fd['max_rel_err_mean']:.3f}%, perturbation within "
        f"{100 * fd['max_err_pert_over_final']:.3f}% of its steady amplitude.",
    ]
    return lines
