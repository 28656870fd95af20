"""Momentum drift of the free spacecraft under explicit and implicit coupling (cosim/algorithms/implicit.py).

``python benchmarks/bench_implicit.py [--stop-time 120] [--long 200] [--quick]``

The case: examples/orbit/eclipse.toml in process with ``attitude.w0 = [0.001, -0.002,
0.0015]``, ``orbit.gravity_gradient = false``, ``structure.alpha_T = 0`` (no external
torque: the total angular momentum ``attitude.H`` must stay constant), at the scenario's
0.1 s macro step. For each algorithm: ``max_t |H(t) - H(0)| / |H(0)|``, the mean and
largest iterations per macro step, steps not converged, wall time. Then the implicit
run over ``--long`` seconds, the drift's dependence on the macro step (its order), the
linear waveform (with and without the step-mean outputs held), and a diagnostic: the same exchange with the structure's ``D`` and the attitude's ``w_dot``
published as their means over the step (subclasses defined here, not the catalogued
components), which makes the converged momentum exchange conservative.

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

from components.attitude import Attitude  # noqa: E402
from components.structure.component import StructureModal  # noqa: E402
from cosim.algorithms import GaussSeidel, Implicit, Jacobi  # noqa: E402
from cosim.system.system import System  # noqa: E402

ECLIPSE = ROOT / "examples" / "orbit" / "eclipse.toml"
OUT = Path(__file__).resolve().parent / "results" / "bench_implicit.json"
ORDER = ["controller", "wheels", "thermal", "structure", "attitude", "orbit"]  # the scenario's own
SETTINGS = {"attitude.w0": [0.001, -0.002, 0.0015], "orbit.gravity_gradient": False, "structure.alpha_T": 0.0}
GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(5)


class StructureStepMean(StructureModal):
    """Diagnostic: the structure publishing ``D`` as its mean over the step (5-point Gauss-Legendre
    on the exact solution of eq. 23 at the nodes), so the attitude receives the torque impulse the
    modes exert over the step."""

    def on_step(self, t: float, h: float) -> None:
        tt = self._temperature_terms()
        w0, w1, w2 = self["w"].tolist()
        x = np.array([*self.state["eta"].tolist(), *self.state["eta_dot"].tolist(),
                      w0 * w0, w0 * w1, w0 * w2, w1 * w0, w1 * w1, w1 * w2, w2 * w0, w2 * w1, w2 * w2,
                      *self["w_dot"].tolist(), *tt["q"].tolist()])
        n = self._cm.n_modes
        mean = np.zeros(3)
        for xi, wi in zip(GAUSS_X, GAUSS_W):
            mean += 0.5 * wi * (self._step_matrix(0.5 * h * (1.0 + xi)) @ x)[2 * n:2 * n + 3]
        super().on_step(t, h)
        self.put("D", mean)


class AttitudeStepMean(Attitude):
    """Diagnostic: the attitude publishing ``w_dot`` as its mean over the step, ``(w(t+h) - w(t)) / h``."""

    def on_step(self, t: float, h: float) -> None:
        w = self.state["w"].copy()
        super().on_step(t, h)
        self.put("w_dot", (self.state["w"] - w) / h)


def system(stop: float, h: float, algorithm, step_means: bool = False) -> System:
    """The case as a system (examples/orbit/eclipse.toml and :data:`SETTINGS`), recording ``attitude.H``."""
    s = System.from_toml(ECLIPSE)
    for key, value in SETTINGS.items():
        comp, par = key.split(".")
        s.components[comp].parameters[par] = value
    s.stop_time, s.macro_step, s.record_every = stop, h, 1
    s.record = ["attitude.H"]
    if step_means:
        for name, cls in (("structure", StructureStepMean), ("attitude", AttitudeStepMean)):
            spec = s.components.pop(name)
            s.add(name, component=cls(**spec.parameters))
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
    if st:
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
    print("the implicit run the acceptance names (200 s at 0.1 s, default options):")
    rows.append(measure("implicit (default: parallel, iqn-ils)", Implicit(**accept), long))
    show(rows[-1])
    print("order of the drift in the macro step (implicit, serial iqn-ils, constant waveform):")
    short = 20.0
    orders = []
    for h in (0.1, 0.05, 0.025):
        rows.append(measure("implicit+iqn-ils (serial)", Implicit(order=ORDER, scheme="serial", **accept), short, h))
        show(rows[-1])
        orders.append(rows[-1]["momentum_drift_rel"])
    fitted = [math.log2(a / b) for a, b in zip(orders, orders[1:])]
    print(f"  fitted orders: {', '.join(f'{o:.2f}' for o in fitted)}")
    print("linear waveform with today's components (no input derivatives: the ends' mean):")
    held = ["attitude.w_dot", "wheels.T_body", "wheels.h_w", "wheels.h_w_dot", "controller.Tc"]
    for label, opts in (("implicit+iqn-ils (serial), linear", {}),
                        ("implicit+iqn-ils (serial), linear, step means held", {"hold": held})):
        rows.append(measure(label, Implicit(order=ORDER, scheme="serial", waveform="linear", **opts, **accept), stop))
        show(rows[-1])
    print("diagnostic: D and w_dot exchanged as means over the step (subclasses in this script):")
    rows.append(measure("implicit+iqn-ils (serial), step means", Implicit(order=ORDER, scheme="serial", **accept),
                        long, step_means=True))
    show(rows[-1])
    verdict = {"implicit_default_drift_at_0.1s_over_long": rows[6]["momentum_drift_rel"],
               "conserves_to_1e-5": rows[6]["momentum_drift_rel"] <= 1e-5,
               "step_means_drift_at_0.1s_over_long": rows[-1]["momentum_drift_rel"],
               "drift_orders_in_h": fitted}
    print(json.dumps(verdict))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"case": {"system": str(ECLIPSE.relative_to(ROOT)), "settings": SETTINGS,
                                        "master": "inprocess"},
                               "rows": rows, "summary": verdict}, indent=1) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
