"""Momentum drift of the free spacecraft under explicit and implicit coupling (cosim/algorithms/implicit.py).

``python benchmarks/bench_implicit.py [--stop-time 120] [--long 200] [--quick]``

The case: examples/orbit/eclipse.toml in process with ``attitude.w0 = [0.001, -0.002,
0.0015]``, ``orbit.gravity_gradient = false``, ``structure.alpha_T = 0`` (no external
torque: the total angular momentum ``attitude.H`` must stay constant), at the scenario's
0.1 s macro step. For each algorithm: ``max_t |H(t) - H(0)| / |H(0)|``, the mean and
largest iterations per macro step, steps not converged, wall time; with the structure
and attitude exchanging point values (``exchange = 'end'``, the components' default) and
step means (``'mean'``, docs/cosim.md "Exchanging step means"). Then the implicit run over
``--long`` seconds with step means (the acceptance figure, 1e-5), and the drift's order in
the macro step for both waveforms.

Prints a table and writes ``benchmarks/results/bench_implicit.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.algorithms import GaussSeidel, Implicit, Jacobi  # noqa: E402
from cosim.system.system import System  # noqa: E402

ECLIPSE = ROOT / "examples" / "orbit" / "eclipse.toml"
OUT = Path(__file__).resolve().parent / "results" / "bench_implicit.json"
ORDER = ["controller", "wheels", "thermal", "structure", "attitude", "orbit"]  # the scenario's own
SETTINGS = {"attitude.w0": [0.001, -0.002, 0.0015], "orbit.gravity_gradient": False, "structure.alpha_T": 0.0}


def system(stop: float, h: float, algorithm, step_means: bool = False) -> System:
    """The case as a system (examples/orbit/eclipse.toml and :data:`SETTINGS`), recording ``attitude.H``."""
    s = System.from_toml(ECLIPSE)
    for key, value in SETTINGS.items():
        comp, par = key.split(".")
        s.components[comp].parameters[par] = value
    s.stop_time, s.macro_step, s.record_every = stop, h, 1
    s.record = ["attitude.H"]
    if step_means:
        for name in ("structure", "attitude"):
            s.components[name].parameters["exchange"] = "mean"
    s.algorithm, s.order = algorithm, None
    return s


def measure(label: str, algorithm, stop: float, h: float = 0.1, step_means: bool = False) -> dict:
    """Run one case; the drift, iterations and outcome."""
    s = system(stop, h, algorithm, step_means)
    t = time.perf_counter()
    with s.build("inprocess") as ex:
        r = ex.run(raise_errors=False)
    wall = time.perf_counter() - t
    H = r.values
    ok = np.all(np.isfinite(H), axis=1)
    drift = np.linalg.norm(H[ok] - H[0], axis=1) / np.linalg.norm(H[0])
    st = r.stats
    row = {"label": label, "macro_step_s": h, "stop_time_s": stop, "reached_s": float(r.time[-1]),
           "momentum_drift_rel": float(drift.max()), "error": None if r.error is None else str(r.error),
           "wall_s": round(wall, 2)}
    if st and "iterations" in st:
        row.update(iterations_per_step=st["iterations"] / st["macro_steps"], max_iterations=st["max_iterations_in_a_step"],
                   not_converged=st["not_converged"], worst_residual=st["worst_residual"])
    return row


def show(row: dict) -> None:
    it = f"{row['iterations_per_step']:5.2f} ({row['max_iterations']:2d})" if "iterations_per_step" in row else "    -     "
    nc = row.get("not_converged", "-")
    end = "" if row["error"] is None else f"  stopped at {row['reached_s']:g} s: {row['error'][:90]}"
    print(f"{row['label']:50s} h={row['macro_step_s']:<6g} {row['stop_time_s']:5g} s  drift {row['momentum_drift_rel']:9.3e}"
          f"  it/step {it}  not conv. {nc:>4}  wall {row['wall_s']:6.1f} s{end}", flush=True)


def main() -> None:
    """Measure, print, save."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=120.0, help="the comparison's run (s)")
    ap.add_argument("--long", type=float, default=200.0, help="the implicit run checked against 1e-5 (s)")
    ap.add_argument("--quick", action="store_true", help="20 s and 40 s runs (a smoke test)")
    args = ap.parse_args()
    stop, long = (20.0, 40.0) if args.quick else (args.stop_time, args.long)
    accept = {"on_nonconvergence": "accept"}
    rows = []
    print(f"case: {ECLIPSE.relative_to(ROOT)} in process, {SETTINGS}")
    for label, alg in [
        ("gauss-seidel", GaussSeidel(ORDER)),
        ("jacobi", Jacobi()),
        ("implicit+iqn-ils (parallel)", Implicit(**accept)),
        ("implicit+aitken (parallel)", Implicit(acceleration="aitken", **accept)),
        ("implicit+iqn-ils (serial)", Implicit(order=ORDER, scheme="serial", **accept)),
        ("implicit+aitken (serial)", Implicit(order=ORDER, scheme="serial", acceleration="aitken", **accept)),
    ]:
        rows.append(measure(label, alg, stop))
        show(rows[-1])
    print("the same exchanging step means (exchange = 'mean'):")
    held = ["attitude.w_dot", "structure.D", "wheels.T_body", "wheels.h_w", "wheels.h_w_dot", "controller.Tc"]
    for label, alg in [
        ("gauss-seidel, step means", GaussSeidel(ORDER)),
        ("implicit+iqn-ils (parallel), step means", Implicit(**accept)),
        ("implicit+iqn-ils (serial), step means", Implicit(order=ORDER, scheme="serial", **accept)),
        ("implicit+iqn-ils, linear, means held, step means", Implicit(waveform="linear", hold=held, **accept)),
    ]:
        rows.append(measure(label, alg, stop, step_means=True))
        show(rows[-1])
    print("the implicit run the acceptance names (200 s at 0.1 s, default options, step means):")
    rows.append(measure("implicit (default), step means", Implicit(**accept), long, step_means=True))
    show(rows[-1])
    long_row = rows[-1]
    rows.append(measure("implicit (default), point values", Implicit(**accept), long))
    show(rows[-1])
    point_row = rows[-1]
    fitted = {}
    for key, alg, means in (("point values, constant", Implicit(**accept), False),
                            ("step means, constant", Implicit(**accept), True),
                            ("step means, linear + means held", Implicit(waveform="linear", hold=held, **accept), True)):
        print(f"order of the drift in the macro step ({key}):")
        drifts = []
        for h in (0.1, 0.05, 0.025):
            rows.append(measure(f"implicit, {key}", alg, 20.0, h, step_means=means))
            show(rows[-1])
            drifts.append(rows[-1]["momentum_drift_rel"])
        fitted[key] = [math.log2(a / b) for a, b in zip(drifts, drifts[1:])]
        print(f"  fitted orders: {', '.join(f'{o:.2f}' for o in fitted[key])}")
    verdict = {"implicit_default_step_means_drift_at_0.1s_over_long": long_row["momentum_drift_rel"],
               "conserves_to_1e-5": long_row["momentum_drift_rel"] <= 1e-5,
               "implicit_default_point_values_drift_at_0.1s_over_long": point_row["momentum_drift_rel"],
               "drift_orders_in_h": fitted}
    print(json.dumps(verdict))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"case": {"system": str(ECLIPSE.relative_to(ROOT)), "settings": SETTINGS,
                                        "master": "inprocess"},
                               "rows": rows, "summary": verdict}, indent=1) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
