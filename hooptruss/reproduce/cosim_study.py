"""`cosim reproduce --only cosim`: the co-simulation measured against the monolithic reference.

The paper's four components run as FMUs under our master, Jacobi and
Gauss-Seidel, at macro steps from 1e-4 s to 1e-1 s, against
:class:`hooptruss.reference.MonolithicReference` (the same physics as one
tight-tolerance ODE, the controller sampled exactly as in the co-simulation).
The error is then pure coupling error: inputs held over a macro step and, for
Jacobi, the one-step delay of every exchanged signal.

Controller sampling: 1 ms (the paper's flight computer) for macro steps up to
1 ms, the macro step itself above that (it cannot sample faster than it gets
inputs). The controller is stepped every macro step and samples on its own
clock (its ``sample_time``), so with Gauss-Seidel its torque acts from the
sample instant on; had it been a multi-rate slave (step multiple 1 ms / h), FMI
semantics would publish each torque only at the end of its 1 ms step, a
one-sample delay. The reference uses the same sample time and no
computational delay (``delay_samples = 0``), the ideal against which both
algorithms are measured.

Stability and accuracy are reported apart. A run is *stable* when it finishes
with finite values and its angles stay within ten times the reference's
excursion (it does not run away from the sampled closed loop it models). The
sampled controller itself has a limit too: with the paper's gains (inner loop
~300 rad/s) the reference grows once the sample time reaches a few ms, which the
tables show in the reference's own excursion.

Scenarios:

* ``paper``: the paper's initial condition (at rest, on target) and the thermal
  shock. With Table 4's ``alpha_T = 1e-8 1/K`` the controlled hub moves by only
  ~2e-11 rad in the first second: the quasi-static rotation of the static
  correction (``theta_res``, ~3e-10 rad at 1 s) minus what the controller
  removes. The co-simulation holds ``theta_res`` over each 10 ms thermal step,
  which is most of its error (~4e-12 rad at 1 ms, first order in the step;
  none with the thermal component every macro step).
* ``perturbed``: the same plus an initial body rate ``w0`` (a residual rate of
  a few 1e-4 rad/s, as after a slew) that the controller removes; the coupled
  loop (saturated torque, modes excited through ``delta``) then moves by
  ~2e-4 rad, well above round-off.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

__all__ = ["run", "report", "MACRO_STEPS", "W0_PERTURBED"]

MACRO_STEPS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1)
W0_PERTURBED = (3e-4, -2e-4, 1e-4)
T_END = 1.0
CONTROL_TS = 1e-3
DEFAULT_STEP = 1e-3
#: A run is stable when it finishes and its angles stay within this many reference excursions.
STABLE_FACTOR = 10.0
SIGNALS = {"euler": "attitude.euler", "w": "attitude.w", "D": "structure.D", "Tc": "controller.Tc"}


def _sample_time(h: float) -> float:
    """Controller sample time for macro step ``h``: 1 ms, or ``h`` when that is longer."""
    if h < CONTROL_TS:
        return int(round(CONTROL_TS / h)) * h
    return h


def _reference(ts: float, w0: tuple | None, cache: dict) -> Any:
    from hooptruss.reference import run_reference

    key = (round(ts, 12), w0)
    if key not in cache:
        att = {"w0": list(w0)} if w0 else {}
        t = time.perf_counter()
        ref = run_reference(T_END, "smc", attitude=att, controller_params={"sample_time": ts})
        cache[key] = (ref, time.perf_counter() - t)
    return cache[key]


def _cosim(h: float, algorithm: str, master: str, w0: tuple | None):
    from hooptruss.paper import paper_system

    ts = _sample_time(h)
    # every exchange step scales with h (thermal every 10 macro steps, as in paper.toml)
    s = paper_system(macro_step=h, stop_time=T_END, algorithm=algorithm, thermal_multiple=10,
                     attitude={"w0": list(w0)} if w0 else None, control={"sample_time": ts},
                     record=[*SIGNALS.values()])
    t = time.perf_counter()
    with s.build(master) as ex:
        r = ex.run(raise_errors=False)
    return r, time.perf_counter() - t


def _errors(r: Any, ref: Any) -> dict[str, float]:
    """Max abs error per signal at the reference's sample instants (common times)."""
    t_ref = ref.t
    idx = np.searchsorted(r.time, t_ref - 1e-12)
    ok = (idx < len(r.time)) & (np.abs(r.time[np.minimum(idx, len(r.time) - 1)] - t_ref) < 1e-9)
    idx = idx[ok]
    out = {}
    for key, col in SIGNALS.items():
        ours = np.column_stack([r.column(f"{col}[{i}]") for i in (1, 2, 3)])[idx]
        theirs = getattr(ref, key)[ok]  # Tc: the torque acting from t on, as the controller's output at t
        out[key] = float(np.max(np.abs(ours - theirs))) if len(idx) else float("nan")
    return out


def _peak_angle(r: Any) -> float:
    col = SIGNALS["euler"]
    return float(np.max(np.abs(np.column_stack([r.column(f"{col}[{i}]") for i in (1, 2, 3)]))))


def _order(steps: list[float], errs: list[float]) -> float:
    x, y = np.log(np.array(steps)), np.log(np.array(errs))
    good = np.isfinite(y)
    if good.sum() < 2:
        return float("nan")
    return float(np.polyfit(x[good], y[good], 1)[0])


def run(section: str = "cosim", master: str = "fmu", steps: tuple = MACRO_STEPS) -> dict[str, Any]:
    """The coupling-error study; returns the ``cosim`` JSON object.

    Returns
    -------
    dict
        ``fmu_vs_inprocess_max_abs`` (every recorded signal of the paper system,
        default step), ``runs`` (one object per scenario, algorithm and macro
        step: ``scenario``, ``algorithm``, ``macro_step_s``, ``max_abs_error_rad``
        (attitude angles), ``errors`` per signal, ``stable``),
        ``order`` (fitted slope of the angle error over the stable steps up to
        1 ms, one reference, per scenario and algorithm), ``largest_stable_macro_step_s``
        and the settings. No wall times: the result is a function of the code alone
        (timings belong to benchmarks).
    """
    from hooptruss.paper import paper_system

    # FMU against in-process on every recorded signal, default step, 1 s
    res = {}
    for mstr in ("inprocess", "fmu"):
        with paper_system(stop_time=T_END).build(mstr) as ex:
            res[mstr] = ex.run()
    fmu_vs_in = float(np.max(np.abs(res["fmu"].values - res["inprocess"].values)))

    cache: dict = {}
    runs = []
    for scenario, w0 in (("paper", None), ("perturbed", W0_PERTURBED)):
        for algorithm in ("gauss-seidel", "jacobi"):
            for h in steps:
                ts = _sample_time(h)
                # the helpers also return wall times (for benchmarks); the result carries none
                ref, _ = _reference(ts, w0, cache)
                r, _ = _cosim(h, algorithm, master, w0)
                finished = r.error is None
                errs = _errors(r, ref) if finished else {k: float("nan") for k in SIGNALS}
                scale = float(np.abs(ref.euler).max())
                peak = _peak_angle(r) if finished else float("nan")
                stable = bool(finished and np.isfinite(errs["euler"]) and peak <= STABLE_FACTOR * scale)
                runs.append({"scenario": scenario, "algorithm": algorithm, "macro_step_s": h,
                             "controller_sample_s": ts, "max_abs_error_rad": errs["euler"], "errors": errs,
                             "stable": stable,
                             "reference_max_abs_angle_rad": scale, "max_abs_angle_rad": peak,
                             "relative_error": errs["euler"] / scale if scale > 0 else float("nan"),
                             "failure": None if finished else str(r.error)})
    order: dict[str, dict[str, float]] = {}
    largest: dict[str, dict[str, float | None]] = {}
    for scenario in ("paper", "perturbed"):
        order[scenario], largest[scenario] = {}, {}
        for algorithm in ("gauss-seidel", "jacobi"):
            sel = [r for r in runs if r["scenario"] == scenario and r["algorithm"] == algorithm]
            # same reference (controller at 1 ms) for every step up to 1 ms: the pure coupling error
            fit = [r for r in sel if r["stable"] and r["macro_step_s"] <= CONTROL_TS]
            order[scenario][algorithm] = _order([r["macro_step_s"] for r in fit], [r["max_abs_error_rad"] for r in fit])
            stable_steps = []
            for r in sorted(sel, key=lambda r: r["macro_step_s"]):
                if not r["stable"]:
                    break
                stable_steps.append(r["macro_step_s"])
            largest[scenario][algorithm] = stable_steps[-1] if stable_steps else None
    default = {(r["scenario"], r["algorithm"]): r for r in runs if r["macro_step_s"] == DEFAULT_STEP}
    return {
        "t_end_s": T_END,
        "master": master,
        "default_macro_step_s": DEFAULT_STEP,
        "controller_sample_s": CONTROL_TS,
        "w0_perturbed_rad_s": list(W0_PERTURBED),
        "fmu_vs_inprocess_max_abs": fmu_vs_in,
        "runs": runs,
        "order": order,
        "largest_stable_macro_step_s": largest,
        "default_step_error_rad": {f"{s}/{a}": r["max_abs_error_rad"] for (s, a), r in default.items()},
    }


def report(section: str, result: dict[str, Any]) -> list[str]:
    """Markdown lines: the error table, orders, stability limit (no wall times: deterministic)."""
    r = result
    lines = [
        "## Co-simulation against the monolithic reference",
        "",
        f"The four components as FMUs under our master ({r['master']}), {r['t_end_s']:g} s of the controlled run, "
        "against the monolithic reference (one ODE, DOP853 at rtol 1e-12, controller sampled identically: every "
        f"{r['controller_sample_s'] * 1e3:g} ms for macro steps up to that, every macro step above). Error: max over "
        "the run of |angle - reference| (rad), at the controller's sample instants.",
        "",
        f"FMU master against in-process master, every recorded signal at the default step: max |difference| = "
        f"{r['fmu_vs_inprocess_max_abs']:.3g}.",
        "",
    ]
    for scenario, title in (("paper", "paper scenario (at rest, thermal shock only)"),
                            ("perturbed", f"perturbed scenario (plus w0 = {r['w0_perturbed_rad_s']} rad/s)")):
        sel = [x for x in r["runs"] if x["scenario"] == scenario]
        lines += [f"### {title}", "",
                  "| macro step (s) | controller sample (s) | reference max abs angle (rad) | Gauss-Seidel angle error (rad, % of excursion) | Jacobi angle error (rad, % of excursion) |",
                  "|---|---|---|---|---|"]
        for h in sorted({x["macro_step_s"] for x in sel}):
            first = next(x for x in sel if x["macro_step_s"] == h)
            row = [f"{h:g}", f"{first['controller_sample_s']:g}", f"{first['reference_max_abs_angle_rad']:.3g}"]
            for alg in ("gauss-seidel", "jacobi"):
                x = next(x for x in sel if x["algorithm"] == alg and x["macro_step_s"] == h)
                e = f"{x['max_abs_error_rad']:.3g} ({100 * x['relative_error']:.2g}%)"
                if not x["stable"]:
                    e = "failed" if x["failure"] else f"unstable (peak {x['max_abs_angle_rad']:.2g})"
                row.append(e)
            lines.append("| " + " | ".join(row) + " |")
        o = r["order"][scenario]
        lg = r["largest_stable_macro_step_s"][scenario]
        lines += ["",
                  f"Fitted order (slope of log error over log step, stable steps up to 1 ms, one reference): "
                  f"Gauss-Seidel {o['gauss-seidel']:.2f}, Jacobi {o['jacobi']:.2f}. Largest stable macro step: "
                  f"Gauss-Seidel {lg['gauss-seidel']}, Jacobi {lg['jacobi']} s (stable: the run finishes and its "
                  f"angles stay within {STABLE_FACTOR:g} times the reference excursion).", ""]
    return lines
