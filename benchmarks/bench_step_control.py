"""Step-size control (cosim/algorithms/step_control.py): the oscillator's error against the tolerance, and
the eclipse scenario with FMUs under step control against today's fixed 0.1 s Gauss-Seidel run.

``python benchmarks/bench_step_control.py [--window 300] [--lead 100] [--base-step 0.05]
[--tolerances 1,0.3,0.1,0.03,0.01] [--orbit]``

1. The split two-mass oscillator (exact solution :func:`components.oscillator.two_mass_exact`): the
   largest position error for tolerances 1e-1 .. 1e-3, both error estimates.
2. A window across the eclipse entry (penumbra entry ``--lead`` s after the start, orbit-periodic
   thermal state for that start), FMU master: today's scenario (base step 0.1 s, orbit every 1 s,
   thermal every 10 s, Gauss-Seidel) and, for each tolerance, step control on a variant with every
   step multiple 1 (step control steps every member over the step it chooses) and the base step
   ``--base-step`` (the shortest step it may take; the controller samples once per step). Errors
   against the monolithic reference (:class:`hooptruss.reference_orbit.OrbitReference`) on the 1 s
   grid both runs hit (``output_every`` = 1 s), as :func:`hooptruss.reference_orbit.convergence_errors`
   defines them; wall times of the runs alone, one after the other in this process.
3. One orbit of ``examples/orbit/eclipse.toml`` (with ``--orbit``): the same two runs, step
   control at the loosest tolerance of the window whose three errors were all no worse than
   today's; wall times only. The monolithic reference of a whole orbit is out of reach here: its
   DOP853 at rtol 1e-10 takes 120 right-hand sides per simulated second at the start and 1600
   by t = 400 s (0.4 s of wall per simulated second and growing), over an hour without
   finishing, so the errors are measured on the window.
4. What bounds any step length: the attitude integrates with RK4 sub-steps of at most
   ``max_substep`` = 0.05 s whatever the macro step, so its cost per simulated second does not
   fall with the step; today's run per simulated second over that cost bounds the speed-up.

Prints everything, writes ``benchmarks/results/bench_step_control.json`` and the figures
``benchmarks/results/step_control_*.png``.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _util import machine, save_json, update_section  # noqa: E402

from components.oscillator import two_mass_exact  # noqa: E402
from cosim.algorithms.step_control import StepControl  # noqa: E402
from cosim.system.system import System  # noqa: E402
from hooptruss.orbit_scenario import ORDER, scenario_parameters, scenario_system  # noqa: E402
from hooptruss.reference_orbit import OrbitReference, OrbitReferenceResult, convergence_errors, \
    u0_before_eclipse  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
ECLIPSE = ROOT / "examples" / "orbit" / "eclipse.toml"
OSC = dict(m1=1.0, k1=1.0, c1=0.0, m2=2.0, k2=3.0, c2=0.0, kc=1.5)
OSC_Y0 = np.array([0.1, 0.2, -0.05, 0.1])


# ---------------------------------------------------------------- the oscillator
def oscillator(tol: float, estimate: str) -> dict[str, Any]:
    """Error of the oscillator under step control against its closed form (as tests/test_step_control.py)."""
    s = System(stop_time=2.0, macro_step=1e-4, algorithm=StepControl(tolerance=tol, error_estimate=estimate))
    s.add("a", model="CoupledMass", parameters={"m": OSC["m1"], "k": OSC["k1"], "kc": OSC["kc"], "x0": OSC_Y0[0],
                                                 "v0": OSC_Y0[1]})
    s.add("b", model="CoupledMass", parameters={"m": OSC["m2"], "k": OSC["k2"], "kc": OSC["kc"], "x0": OSC_Y0[2],
                                                 "v0": OSC_Y0[3]})
    s.connect("a.x", "b.x_other")
    s.connect("b.x", "a.x_other")
    with s.build("inprocess") as ex:
        r = ex.run()
    y = two_mass_exact(r.time, *OSC.values(), OSC_Y0)
    err = max(np.abs(r.column("a.x") - y[:, 0]).max(), np.abs(r.column("b.x") - y[:, 2]).max()) / OSC_Y0[0]
    return {"tolerance": tol, "estimate": estimate, "error": float(err), **_stats(r)}


def _stats(r: Any) -> dict[str, Any]:
    keep = ("accepted", "rejected", "below_tolerance_at_min_step", "min_step_s", "max_step_s")
    return {k: r.stats[k] for k in keep if k in r.stats}


# ---------------------------------------------------------------- the orbit scenario
def variant(s: System, base_step: float, tol: float) -> System:
    """``s`` with base step ``base_step``, every step multiple 1 and step control on a 1 s output grid."""
    v = copy.deepcopy(s)
    stop = v.stop_time
    v.macro_step = base_step
    for spec in v.components.values():
        spec.step_multiple = 1
    v.components["controller"].parameters["sample_time"] = base_step
    v.record_every = 1
    v.stop_time = stop
    v.order = None
    v.algorithm = StepControl(order=ORDER, tolerance=tol, output_every=round(1.0 / base_step))
    return v


def timed_run(s: System, master: str = "fmu") -> tuple[Any, float, Any]:
    """``(result, wall seconds of the run alone, the attitude's cost per simulated second)``."""
    ex = s.build(master)
    ex.start()
    t = time.perf_counter()
    r = ex.run()
    wall = time.perf_counter() - t
    att = ex.slaves["attitude"]
    t_end = r.time[-1]
    t = time.perf_counter()
    for i in range(10):  # ten 1 s steps after the end: RK4 over 20 sub-steps of 0.05 s each
        att.do_step(t_end + i, 1.0)
    per_second = (time.perf_counter() - t) / 10.0
    ex.terminate()
    return r, wall, per_second


def histories(r: Any, every_s: float = 1.0) -> dict[str, np.ndarray]:
    """What :func:`convergence_errors` compares, on the rows at whole multiples of ``every_s``."""
    keep = np.isclose(np.mod(r.time + 1e-9, every_s), 0.0, atol=1e-6)

    def cols(base: str) -> np.ndarray:
        names = sorted((c for c in r.columns if c.startswith(base + "[")), key=lambda c: int(c[len(base) + 1:-1]))
        return np.column_stack([r.column(c) for c in names])[keep]
    return {"t": r.time[keep], "euler": cols("attitude.euler"), "h": cols("wheels.h"),
            "T_mean": cols("thermal.T_mean"), "shadow": r.column("orbit.shadow")[keep]}


def reference(params: dict, stop: float) -> OrbitReferenceResult:
    """The monolithic reference over ``[0, stop]`` (1 s records), cached by its parameters."""
    key = hashlib.sha256(json.dumps([params, stop], sort_keys=True, default=str).encode()).hexdigest()[:16]
    path = Path(os.environ.get("TMPDIR", tempfile.gettempdir())) / f"bench_step_control_ref_{key}.npz"
    fields = ("t", "euler", "w", "eta", "eta_dot", "T_mean", "h", "integ", "Tc", "shadow", "H")
    if path.exists():
        d = np.load(path)
        return OrbitReferenceResult(**{f: d[f] for f in fields})
    t = time.perf_counter()
    ref = OrbitReference(params).run(stop)
    print(f"  reference over {stop:g} s: {time.perf_counter() - t:.0f} s (cached in {path})", flush=True)
    np.savez(path, **{f: getattr(ref, f) for f in fields})
    return ref


def errors(ref: OrbitReferenceResult, r: Any) -> dict[str, float]:
    """:func:`convergence_errors` of run ``r`` on the reference's instants it recorded."""
    run = histories(r)
    run.pop("shadow")
    idx = np.searchsorted(ref.t, run["t"] - 1e-9)
    sub = copy.copy(ref)
    for k in ("t", "euler", "h", "T_mean"):
        setattr(sub, k, getattr(ref, k)[idx])
    return convergence_errors(sub, run)


def compare(label: str, gs: System, params: dict | None, base_step: float,
            tolerances: list[float]) -> dict[str, Any]:
    """Today's Gauss-Seidel run and step control at each tolerance, FMU master, against the reference
    (``params`` None: no reference, wall times and steps only)."""
    ref = reference(params, gs.stop_time) if params is not None else None

    def errs(r: Any) -> dict[str, float]:
        return errors(ref, r) if ref is not None else {}
    r, wall, att = timed_run(gs)
    out: dict[str, Any] = {"stop_time_s": gs.stop_time, "base_step_s": base_step,
                           "gauss_seidel_0.1s": {"wall_s": wall, "errors": errs(r),
                                                 "macro_steps": round(gs.stop_time / gs.macro_step)},
                           "attitude_s_per_simulated_s": att, "step_control": []}
    print(f"{label}: Gauss-Seidel 0.1 s  wall {wall:7.2f} s  errors {_fmt(out['gauss_seidel_0.1s']['errors'])}",
          flush=True)
    for tol in tolerances:
        r, wall_sc, _ = timed_run(variant(gs, base_step, tol))
        row = {"tolerance": tol, "wall_s": wall_sc, "speedup_vs_gs_0.1s": wall / wall_sc, "errors": errs(r),
               **_stats(r), "mean_step_s": gs.stop_time / r.stats["accepted"]}
        gs_errors = out["gauss_seidel_0.1s"]["errors"]
        row["no_worse_than_gs"] = all(row["errors"][k] <= gs_errors[k] for k in gs_errors) if ref is not None \
            else None
        row["steps"] = np.diff(np.rint(r.time / base_step)).astype(int).tolist()
        out["step_control"].append(row)
        print(f"{label}: step control tol {tol:<6g} wall {wall_sc:7.2f} s  speed-up {row['speedup_vs_gs_0.1s']:.2f}  "
              f"errors {_fmt(row['errors'])}  no worse: {row['no_worse_than_gs']}  accepted {row['accepted']} "
              f"rejected {row['rejected']} mean step {row['mean_step_s']:.3f} s "
              f"[{row['min_step_s']:g}, {row['max_step_s']:g}] s", flush=True)
    out["shadow"] = (ref.shadow if ref is not None else histories(r)["shadow"]).tolist()
    out["bound_speedup"] = (wall / gs.stop_time) / att
    print(f"{label}: attitude alone {att * 1e3:.2f} ms per simulated s; today's run {wall / gs.stop_time * 1e3:.2f} ms "
          f"per simulated s: no step length can make the run more than {out['bound_speedup']:.2f}x faster", flush=True)
    return out


def snapshot_cost(s: System, steps: int = 50, repeat: int = 30) -> dict[str, float]:
    """Seconds to save and to restore every slave's state of ``s`` with every step multiple 1 (FMUs)."""
    v = copy.deepcopy(s)
    for spec in v.components.values():
        spec.step_multiple = 1
    ex = v.build("fmu")
    ex.start()
    ex.run(until_step=steps)
    slaves = ex.slaves
    t = time.perf_counter()
    for _ in range(repeat):
        states = {n: x.get_state() for n, x in slaves.items()}
    save = (time.perf_counter() - t) / repeat
    t = time.perf_counter()
    for _ in range(repeat):
        for n, x in slaves.items():
            x.set_state(states[n])
    restore = (time.perf_counter() - t) / repeat
    ex.terminate()
    return {"save_s": save, "restore_s": restore}


def fixed_step_stability(params: dict, stop: float, steps: tuple[float, ...] = (0.1, 0.2, 0.3, 0.5, 1.0)
                         ) -> dict[str, str]:
    """Fixed-step Gauss-Seidel with every member at each step (in process): 'finite' or where it failed."""
    out = {}
    for h in steps:
        s = scenario_system(params, macro_step=h, stop_time=stop, step_multiples=(1, 1),
                            record_every=max(1, round(10 / h)))
        try:
            with s.build("inprocess") as ex:
                ex.run()
            out[f"{h:g}"] = "finite"
        except Exception as exc:  # the run's own one-line failure, reported as measured
            out[f"{h:g}"] = str(exc).splitlines()[0][:160]
    return out


def _fmt(e: dict[str, float]) -> str:
    return " ".join(f"{k} {v:.3e}" for k, v in e.items())


def best(rows: list[dict]) -> dict | None:
    """The loosest tolerance whose errors are all no worse than Gauss-Seidel's."""
    ok = [r for r in rows if r["no_worse_than_gs"]]
    return max(ok, key=lambda r: r["tolerance"]) if ok else None


# ---------------------------------------------------------------- figures
def figures(osc: list[dict], window: dict, orbit: dict | None) -> list[str]:
    """Error against tolerance (oscillator), error against wall time and the steps taken (orbit)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    RESULTS.mkdir(exist_ok=True)
    saved = []
    fig, ax = plt.subplots(figsize=(5, 4))
    for est, mark in (("extrapolation", "o-"), ("doubling", "s-")):
        rows = [r for r in osc if r["estimate"] == est]
        ax.loglog([r["tolerance"] for r in rows], [r["error"] for r in rows], mark, label=est)
    tt = np.array([1e-3, 1e-1])
    ax.loglog(tt, tt * osc[0]["error"] / osc[0]["tolerance"], "k:", label="slope 1")
    ax.set(xlabel="tolerance", ylabel="max position error / amplitude", title="two-mass oscillator, step control")
    ax.legend()
    fig.tight_layout()
    saved.append(str(RESULTS / "step_control_oscillator.png"))
    fig.savefig(saved[-1], dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    gs = window["gauss_seidel_0.1s"]
    for ax, q in zip(axes, ("euler", "h", "T_mean")):
        ax.loglog([r["wall_s"] for r in window["step_control"]], [r["errors"][q] for r in window["step_control"]],
                  "o-", label="step control (tolerances)")
        for r in window["step_control"]:
            ax.annotate(f"{r['tolerance']:g}", (r["wall_s"], r["errors"][q]), fontsize=7)
        ax.loglog([gs["wall_s"]], [gs["errors"][q]], "r*", ms=12, label="Gauss-Seidel 0.1 s")
        ax.set(xlabel="wall time (s, FMUs)", ylabel=f"error of {q}", title=q)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"eclipse entry window ({window['stop_time_s']:g} s)")
    fig.tight_layout()
    saved.append(str(RESULTS / "step_control_window.png"))
    fig.savefig(saved[-1], dpi=120)
    plt.close(fig)

    run = orbit if orbit is not None else window
    chosen = best(run["step_control"]) or run["step_control"][-1]
    k = np.array(chosen["steps"]) * run["base_step_s"]
    t = np.cumsum(k)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.semilogy(t, k, ".", ms=2, label=f"step taken (tolerance {chosen['tolerance']:g})")
    m = min(200, len(k))
    ax.semilogy(t[m - 1:], np.convolve(k, np.ones(m) / m, mode="valid"), "r-", lw=1.2, label=f"mean of {m} steps")
    ax.set(xlabel="t (s)", ylabel="step (s)")
    ax2 = ax.twinx()
    ax2.plot(np.arange(len(run["shadow"])), run["shadow"], "k-", lw=0.8, label="shadow factor")
    ax2.set_ylabel("shadow factor")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    saved.append(str(RESULTS / "step_control_steps.png"))
    fig.savefig(saved[-1], dpi=120)
    plt.close(fig)
    return saved


def readme_body(out: dict[str, Any]) -> str:
    """The section of benchmarks/README.md: the command, the oscillator, the window and the orbit."""
    w = out["window"]
    gs = w["gauss_seidel_0.1s"]
    lines = [f"`{out['command']}` ({out['machine']}); JSON in benchmarks/results/bench_step_control.json, figures "
             "benchmarks/results/step_control_*.png.", "",
             f"Two-mass oscillator, extrapolation estimate: error against the closed form over tolerances 1e-1 .. "
             f"1e-3 at log-log slope {out['oscillator_slope']:.3f}.", "",
             f"Window across the eclipse entry ({w['stop_time_s']:g} s, penumbra entry at {w['lead_s']:g} s), FMUs; "
             f"errors against the monolithic reference on the 1 s grid (relative to each quantity's motion); "
             f"step control on the variant with every step multiple 1 and base step {w['base_step_s']:g} s:", "",
             "| run | wall (s) | speed-up | euler | h | T_mean | accepted | rejected | mean step (s) | max step (s) |",
             "|---|---|---|---|---|---|---|---|---|---|",
             f"| Gauss-Seidel 0.1 s (today) | {gs['wall_s']:.2f} | 1 | {gs['errors']['euler']:.3g} | "
             f"{gs['errors']['h']:.3g} | {gs['errors']['T_mean']:.3g} | {gs['macro_steps']} | 0 | 0.1 | 0.1 |"]
    for r in w["step_control"]:
        e = r["errors"]
        lines.append(f"| step control, tol {r['tolerance']:g}{' (no worse)' if r['no_worse_than_gs'] else ''} | "
                     f"{r['wall_s']:.2f} | {r['speedup_vs_gs_0.1s']:.2f} | {e['euler']:.3g} | {e['h']:.3g} | "
                     f"{e['T_mean']:.3g} | {r['accepted']} | {r['rejected']} | {r['mean_step_s']:.3f} | "
                     f"{r['max_step_s']:g} |")
    lines += ["", f"Speed-up at the loosest tolerance no worse than today's run on all three errors: "
              f"**{out['window_speedup_vs_gs_0.1s']:.2f}** (tolerance {out['window_tolerance_no_worse_than_gs']}). "
              f"The attitude alone (RK4 sub-steps of 0.05 s whatever the step) costs "
              f"{w['attitude_s_per_simulated_s'] * 1e3:.2f} ms per simulated second, today's whole run "
              f"{gs['wall_s'] / w['stop_time_s'] * 1e3:.2f} ms: no step length could make it more than "
              f"{w['bound_speedup']:.2f}x faster. A snapshot of the six FMU states costs "
              f"{out['snapshot']['save_s'] * 1e3:.2f} ms, a restore {out['snapshot']['restore_s'] * 1e3:.2f} ms "
              f"(today's 0.1 s step: {gs['wall_s'] / gs['macro_steps'] * 1e3:.2f} ms). Fixed-step Gauss-Seidel with "
              f"every member at the step, over the window (in process): " + "; ".join(
                  f"{h} s: {v}" for h, v in out["fixed_step_gauss_seidel_all_multiples_1"].items()) + "."]
    o = out.get("orbit")
    if o:
        r = o["step_control"][0]
        lines += ["", f"One orbit ({o['stop_time_s']:g} s, examples/orbit/eclipse.toml), FMUs, wall times only (the "
                  f"monolithic reference of a whole orbit does not finish here): Gauss-Seidel 0.1 s "
                  f"{o['gauss_seidel_0.1s']['wall_s']:.1f} s, step control at tolerance {r['tolerance']:g} "
                  f"{r['wall_s']:.1f} s: **orbit_speedup_vs_gs_0.1s = {out['orbit_speedup_vs_gs_0.1s']:.2f}** "
                  f"({r['accepted']} steps accepted, {r['rejected']} rejected, mean {r['mean_step_s']:.3f} s, "
                  f"longest {r['max_step_s']:g} s); bound from the attitude's cost {o['bound_speedup']:.2f}x."]
    return "\n".join(lines)


def main() -> None:
    """Run the measurements, print them, save the JSON and the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--window", type=float, default=300.0, help="window across the eclipse entry (s)")
    ap.add_argument("--lead", type=float, default=100.0, help="penumbra entry this long after the start (s)")
    ap.add_argument("--base-step", type=float, default=0.05, help="base step of the step-controlled variant (s)")
    ap.add_argument("--tolerances", default="1,0.3,0.1,0.03,0.01")
    ap.add_argument("--orbit", action="store_true", help="also one whole orbit (wall times only)")
    args = ap.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)
    tols = [float(x) for x in args.tolerances.split(",")]
    out: dict[str, Any] = {"machine": machine(), "command": " ".join(["python", *sys.argv])}

    out["oscillator"] = [oscillator(t, e) for e in ("extrapolation", "doubling") for t in (1e-1, 1e-2, 1e-3)]
    for row in out["oscillator"]:
        print(f"oscillator: {row['estimate']:13s} tol {row['tolerance']:<6g} error {row['error']:.3e} accepted "
              f"{row['accepted']} rejected {row['rejected']}", flush=True)
    rows = [r for r in out["oscillator"] if r["estimate"] == "extrapolation"]
    out["oscillator_slope"] = float(np.polyfit(np.log10([r["tolerance"] for r in rows]),
                                               np.log10([r["error"] for r in rows]), 1)[0])
    print(f"oscillator: log-log slope of the error against the tolerance {out['oscillator_slope']:.3f}")

    params = scenario_parameters(u0_deg=u0_before_eclipse(args.lead))
    gs = scenario_system(params, stop_time=args.window)
    out["window"] = compare("window", gs, params, args.base_step, tols)
    out["window"]["lead_s"] = args.lead
    out["snapshot"] = snapshot_cost(gs)
    out["fixed_step_gauss_seidel_all_multiples_1"] = fixed_step_stability(params, args.window)
    print(f"window: snapshot of every FMU {out['snapshot']['save_s'] * 1e3:.2f} ms, restore "
          f"{out['snapshot']['restore_s'] * 1e3:.2f} ms; fixed-step Gauss-Seidel, every member at the step: "
          f"{out['fixed_step_gauss_seidel_all_multiples_1']}", flush=True)
    chosen = best(out["window"]["step_control"])
    out["orbit"] = None
    out["window_speedup_vs_gs_0.1s"] = chosen["speedup_vs_gs_0.1s"] if chosen else None
    out["window_tolerance_no_worse_than_gs"] = chosen["tolerance"] if chosen else None
    print(f"window: speed-up at the loosest tolerance no worse than Gauss-Seidel 0.1 s: "
          f"{out['window_speedup_vs_gs_0.1s']}", flush=True)
    if args.orbit:
        tol = [chosen["tolerance"]] if chosen else [min(tols)]
        out["orbit"] = compare("orbit", System.from_toml(ECLIPSE), None, args.base_step, tol)
        out["orbit_speedup_vs_gs_0.1s"] = out["orbit"]["step_control"][0]["speedup_vs_gs_0.1s"]
    out["figures"] = figures(out["oscillator"], out["window"], out["orbit"])
    for k in ("window", "orbit"):
        if out[k] is not None:
            out[k].pop("shadow", None)
            for r in out[k]["step_control"]:
                r.pop("steps", None)
    body = readme_body(out)
    if args.orbit:
        update_section("Step-size control", body)
    print(body)
    print("saved", save_json("bench_step_control", out), *out["figures"])


if __name__ == "__main__":
    main()
